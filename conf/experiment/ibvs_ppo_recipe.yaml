# @package _global_
# The quadrotor recipe on preset=realistic: PPO at 1024 envs x 32 steps a rollout (experiment=ibvs_ppo's 10 epochs
# of 8 minibatches at 1e-3, here of 4,096 frames each) reading what the laws read (the preset's found flag and
# altimeter) and the last 4 steps (task.history), a critic that also reads the simulator's truth
# (algo.privileged_critic), running observation statistics (algo.normalize_obs), a Huber value loss and a small
# initial policy std (exp(-1.5) = 0.22 before tanh), for 13.1M frames (17 min on one core here; docs/ibvs.md:
# the recipe). experiment=ibvs_ppo_ablation switches each part off in turn.
# python -m tracking_rl.train experiment=ibvs_ppo_recipe
defaults:
  - ibvs_ppo
  - override /preset: realistic
env:
  num_envs: 1024
task:
  history: 4
algo:
  loss_function: smooth_l1
  init_log_std: -1.5
  privileged_critic: true
  normalize_obs: true
collector:
  frames_per_batch: 32_768
  total_frames: 13_107_200
eval:
  episodes: 50
  train_episodes: 64       # validation episodes: eval.select=best picks among 20 validations of 64 episodes
  every_frames: 655_360
checkpointing:
  every_frames: 655_360
