# @package _global_
# PPO on gymnasium's Pendulum-v1 (a known-result check of the on-policy family): 8 envs x 256 steps a rollout.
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
  minibatches: 32
  init_log_std: -0.5
eval:
  episodes: 10
  every_frames: 20_480
log:
  every_batches: 5
checkpointing:
  every_frames: 20_480
