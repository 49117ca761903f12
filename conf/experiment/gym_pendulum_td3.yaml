# @package _global_
# The same loop on gymnasium's Pendulum-v1 (a known-result check of the DDPG family).
defaults:
  - override /task: gym
  - override /algo: td3
task:
  env_id: Pendulum-v1
  max_episode_steps: 200
env:
  num_envs: 1
collector:
  total_frames: 20_000
  frames_per_batch: 10
  init_random_frames: 1_000
  learning_starts: 1_000
optim:
  batch_size: 256
  updates_per_batch: 10
algo:
  noise:
    scale: 0.2
    sigma_end: 0.5
eval:
  episodes: 10
  every_frames: 5_000
log:
  every_batches: 100
checkpointing:
  every_frames: 10_000
