# @package _global_
# PER-DDPG on the moving target (prioritized replay comes with algo=per_ddpg).
defaults:
  - override /algo: per_ddpg
  - override /scene: moving
collector:
  total_frames: 200_000
