# @package _global_
# PPO on preset=realistic with experiment=tune_ppo's best trial (12 Optuna trials at 409,600 frames on the validation
# episodes: validation mean_return 102.3; outputs/studies/tune_ppo_realistic.db), trained at the recipe's budget
# (819,200 frames) and scored on the 50 held-out episodes; docs/ibvs.md compares it with the recipe and the laws.
# python -m tracking_rl.train experiment=ibvs_ppo_tuned
defaults:
  - ibvs_ppo
  - override /preset: realistic
task:
  history: 8
algo:
  minibatches: 32       # the minibatches of its study's trials (ibvs_ppo's went to 8 since)
  loss_function: smooth_l1
  lr: 6.885649427795251e-4
  entropy_coef: 0.001
  gae_lambda: 0.95
  init_log_std: -0.5348583677144942
  normalize_obs: true
collector:
  total_frames: 819_200
eval:
  episodes: 50
