# @package _global_
# PER-DDPG: DDPG with prioritized replay (priorities from |TD error|, importance weights in the loss).
# (global package so that it can pick buffer=prioritized; buffer=uniform on the command line still wins)
defaults:
  - /schema/algo/ddpg@algo        # the DDPG family's keys and defaults: tracking_rl/core/schema.py (DDPGAlgo)
  - override /buffer: prioritized
  - _self_
algo:
  name: per_ddpg
