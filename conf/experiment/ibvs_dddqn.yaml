# @package _global_
# Dueling Double DQN on the 5 x 5 x 3 velocity grid.
defaults:
  - override /algo: dddqn
  - override /scene: moving
collector:
  total_frames: 200_000
