# @package _global_
# The IBVS figure run: TD3 on a moving target, about 10 minutes on 2 cores.
# python -m tracking_rl.train experiment=ibvs_td3
defaults:
  - override /algo: td3
  - override /scene: moving
collector:
  total_frames: 200_000
