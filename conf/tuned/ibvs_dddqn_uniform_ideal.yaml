# @package _global_
# The best of the 12 complete trials of study tune_dddqn_ideal (sqlite:///outputs/studies/tune_dddqn_ideal.db): trial 11, maximized objective 133.5 on the validation episodes.
# The study's overrides: experiment=tune_dddqn preset=ideal
# Written by: python -m tracking_rl.experiment.studies sqlite:///outputs/studies/tune_dddqn_ideal.db --out <this file>
tuned: tune_dddqn_ideal/trial_11
algo:
  eps_end: 0.1372913510372549
  gamma: 0.95
  lr: 0.00022678105305679342
  target:
    interval: 250
