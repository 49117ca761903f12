# @package _global_
# The best of the 12 complete trials of study tune_td3_ideal (sqlite:///outputs/studies/tune_td3_ideal.db): trial 8, maximized objective 136.071 on the validation episodes.
# The study's overrides: experiment=tune_td3 preset=ideal
# Written by: python -m tracking_rl.experiment.studies sqlite:///outputs/studies/tune_td3_ideal.db --out <this file>
tuned: tune_td3_ideal/trial_8
algo:
  actor_lr: 0.0009777420004124966
  critic_lr: 0.001981433273371771
  gamma: 0.99
  noise:
    scale: 0.47188084133456276
