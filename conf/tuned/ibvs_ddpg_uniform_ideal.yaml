# @package _global_
# The best of the 12 complete trials of study tune_ddpg_ideal (sqlite:///outputs/studies/tune_ddpg_ideal.db): trial 11, maximized objective 134.99 on the validation episodes.
# The study's overrides: experiment=tune_ddpg preset=ideal
# Written by: python -m tracking_rl.experiment.studies sqlite:///outputs/studies/tune_ddpg_ideal.db --out <this file>
tuned: tune_ddpg_ideal/trial_11
algo:
  actor_lr: 0.00020454952968346972
  critic_lr: 0.002208835547561247
  gamma: 0.9
  noise:
    scale: 0.9791190188514419
