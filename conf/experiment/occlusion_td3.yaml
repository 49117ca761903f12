# @package _global_
# TD3 on the occlusion task: one target, three table-top discs on its path, all occlusion features.
# python -m tracking_rl.train experiment=occlusion_td3 [task.features=[estimate,t_exit,depth]]
defaults:
  - override /task: occlusion
  - override /scene: occluders
  - override /algo: td3
collector:
  total_frames: 200_000
report:
  group_by: [task.name, task.features, algo.name]
  metrics: [visible_fraction, occlusion_events, mean_occlusion_s, lost_rate, convergence_time_median_s, mean_return]
