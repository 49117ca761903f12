# @package _global_
# The best of the 12 complete trials of study tune_dddqn_realistic (sqlite:///outputs/studies/tune_dddqn_realistic.db): trial 10, maximized objective -19.5479 on the validation episodes.
# The study's overrides: experiment=tune_dddqn preset=realistic progress=false
# Written by: python -m tracking_rl.experiment.studies sqlite:///outputs/studies/tune_dddqn_realistic.db --out <this file>
tuned: tune_dddqn_realistic/trial_10
algo:
  eps_end: 0.013946078605717366
  gamma: 0.95
  lr: 0.0009524920963890267
  target:
    interval: 1000
