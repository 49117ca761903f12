# @package _global_
# TD3 with the quadrotor recipe's observation (the laws' found flag and altimeter, 4 steps of history), a
# privileged critic and running observation statistics, in the large-batch form of many-env off-policy learning
# (FastTD3, arXiv 2505.22642: many envs, large batches, n-step returns, a noise scale per env): 256 envs x 8 steps
# a batch, 8 updates of 4,096 per batch (16 samples per frame), 3-step returns, each env's noise std drawn from
# [0.02, 0.3] per episode and not annealed; the learning rates and gamma are conf/tuned/ibvs_td3_uniform_realistic.yaml's (12 Optuna
# trials at 8 envs). The budget is experiment=ibvs_ppo_recipe's wall clock, not its frames: 2.87M frames is about
# 1,000 s on one core here (docs/ibvs.md: the recipe at an equal wall clock). Hand-set once, not tuned.
# python -m tracking_rl.train experiment=ibvs_td3_recipe
defaults:
  - override /algo: td3
  - override /scene: moving
  - override /preset: realistic
env:
  num_envs: 256
task:
  history: 4
algo:
  n_step: 3
  privileged_critic: true
  normalize_obs: true
  noise:
    scale_range: [0.02, 0.3]
    sigma_end: 1.0         # no annealing: the per-env scales are the exploration (FastTD3's fixed range)
buffer:
  size: 1_000_000
collector:
  frames_per_batch: 2_048
  total_frames: 2_867_200
  init_random_frames: 20_480
  learning_starts: 20_480
optim:
  batch_size: 4_096
  updates_per_batch: 8
eval:
  episodes: 50
  train_episodes: 64       # validation episodes: eval.select=best picks among 20 validations of 64 episodes
  every_frames: 143_360
checkpointing:
  every_frames: 143_360
log:
  every_batches: 20
