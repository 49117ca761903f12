# @package _global_
# PPO on gymnasium's Pendulum-v1 (a known-result check of the on-policy family): 8 envs x 256 steps a rollout,
# 10 epochs of 16 minibatches of 128 (held-out mean return -229 at seed 0; 32 minibatches of 64 cost twice the
# updates for the same check, 8 of 256 fell short: -256).
# python -m tracking_rl.train experiment=gym_pendulum_ppo
defaults:
  - override /task: gym
  - override /algo: ppo
task:
  env_id: Pendulum-v1
  max_episode_steps: 200
env:
  num_envs: 8
collector:
  total_frames: 81_920
  frames_per_batch: 2_048
algo:
  gamma: 0.9
  lr: 1.0e-3
  epochs: 10
  minibatches: 16
  init_log_std: -0.5
eval:
  episodes: 10
  every_frames: 20_480
log:
  every_batches: 5
checkpointing:
  every_frames: 20_480
