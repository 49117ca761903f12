# @package _global_
# The best of the 12 complete trials of study tune_per_ddpg_ideal (sqlite:///outputs/studies/tune_per_ddpg_ideal.db): trial 0, maximized objective 136.103 on the validation episodes.
# The study's overrides: experiment=tune_per_ddpg preset=ideal
# Written by: python -m tracking_rl.experiment.studies sqlite:///outputs/studies/tune_per_ddpg_ideal.db --out <this file>
tuned: tune_per_ddpg_ideal/trial_0
algo:
  actor_lr: 0.0003506575410186655
  critic_lr: 0.0007957489130278428
  gamma: 0.95
  noise:
    scale: 0.6813047017599905
buffer:
  alpha: 0.5625523267576156
  beta: 0.9350638004692479
