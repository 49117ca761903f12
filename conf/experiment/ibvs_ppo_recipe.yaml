# @package _global_
# The quadrotor recipe on preset=realistic: PPO at 256 envs (experiment=ibvs_ppo) reading what the laws read
# (the preset's found flag and altimeter) and the last 4 steps (task.history), a critic that also reads the
# simulator's truth (algo.privileged_critic), running observation statistics (algo.normalize_obs), a Huber value
# loss and a small initial policy std (exp(-1.5) = 0.22 before tanh). Chosen by hand over six single-seed runs
# (docs/ibvs.md: the recipe); about 10 minutes a run with two at a time on 2 cores.
# python -m tracking_rl.train experiment=ibvs_ppo_recipe
defaults:
  - ibvs_ppo
  - override /preset: realistic
task:
  history: 4
algo:
  minibatches: 32       # the minibatches and rate it was run with before ibvs_ppo's went to 8 at 1e-3
  lr: 3.0e-4
  loss_function: smooth_l1
  init_log_std: -1.5
  privileged_critic: true
  normalize_obs: true
collector:
  total_frames: 819_200
eval:
  episodes: 50
