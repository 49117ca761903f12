# @package _global_
# The same loop on gymnasium's CartPole-v1 (a known-result check of the DQN family).
defaults:
  - override /task: gym
  - override /algo: dqn
task:
  env_id: CartPole-v1
  max_episode_steps: 500
env:
  num_envs: 1
collector:
  total_frames: 50_000
  frames_per_batch: 10
  init_random_frames: 1_000
  learning_starts: 1_000
optim:
  batch_size: 128
  updates_per_batch: 1
algo:
  gamma: 0.99
  lr: 2.5e-4
  eps_end: 0.05
  eps_anneal_frames: 25_000
  target:
    kind: hard
    interval: 500
eval:
  episodes: 10
  every_frames: 10_000
log:
  every_batches: 100
checkpointing:
  every_frames: 25_000
