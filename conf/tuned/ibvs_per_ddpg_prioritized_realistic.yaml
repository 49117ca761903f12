# @package _global_
# The best of the 12 complete trials of study tune_per_ddpg_realistic (sqlite:///outputs/studies/tune_per_ddpg_realistic.db): trial 7, maximized objective -85.2168 on the validation episodes.
# The study's overrides: experiment=tune_per_ddpg preset=realistic progress=false
# Written by: python -m tracking_rl.experiment.studies sqlite:///outputs/studies/tune_per_ddpg_realistic.db --out <this file>
tuned: tune_per_ddpg_realistic/trial_7
algo:
  actor_lr: 0.0005443548621235013
  critic_lr: 0.0009889120451501657
  gamma: 0.95
  noise:
    scale: 0.6209727402035414
buffer:
  alpha: 0.6872130575373563
  beta: 0.9941345628240499
