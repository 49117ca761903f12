# @package _global_
# The best of the 12 complete trials of study tune_td3_realistic (sqlite:///outputs/studies/tune_td3_realistic.db): trial 1, maximized objective -44.5735 on the validation episodes.
# The study's overrides: experiment=tune_td3 preset=realistic progress=false
# Written by: python -m tracking_rl.experiment.studies sqlite:///outputs/studies/tune_td3_realistic.db --out <this file>
tuned: tune_td3_realistic/trial_1
algo:
  actor_lr: 0.0002417917724332947
  critic_lr: 0.0018571470500322541
  gamma: 0.99
  noise:
    scale: 0.5760054277776141
