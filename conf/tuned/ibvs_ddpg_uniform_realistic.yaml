# @package _global_
# The best of the 12 complete trials of study tune_ddpg_realistic (sqlite:///outputs/studies/tune_ddpg_realistic.db): trial 3, maximized objective -70.5699 on the validation episodes.
# The study's overrides: experiment=tune_ddpg preset=realistic progress=false
# Written by: python -m tracking_rl.experiment.studies sqlite:///outputs/studies/tune_ddpg_realistic.db --out <this file>
tuned: tune_ddpg_realistic/trial_3
algo:
  actor_lr: 0.0006297360623126973
  critic_lr: 0.0008681616889493065
  gamma: 0.99
  noise:
    scale: 0.8024762586578099
