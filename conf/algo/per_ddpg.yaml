# @package _global_
# PER-DDPG: DDPG with prioritized replay (priorities from |TD error|, importance weights in the loss).
# (global package so that it can pick buffer=prioritized; buffer=uniform on the command line still wins)
defaults:
  - /algo/_ddpg@algo
  - override /buffer: prioritized
  - _self_
algo:
  name: per_ddpg
