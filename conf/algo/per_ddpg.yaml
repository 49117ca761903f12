# PER-DDPG: DDPG with prioritized replay (priorities from |TD error|, importance weights in the loss).
defaults:
  - _ddpg
  - override /buffer: prioritized
  - _self_
name: per_ddpg
