# @package _global_
# PPO on the IBVS task (the on-policy family at many envs): 256 envs x 32 steps a rollout, 10 epochs of 8
# minibatches (1024 frames) each at a rate of 1e-3 (four times fewer steps than 32 minibatches at 3e-4, the same
# held-out result on ideal: docs/ibvs.md).
# python -m tracking_rl.train experiment=ibvs_ppo
defaults:
  - override /algo: ppo
  - override /scene: moving
env:
  num_envs: 256
collector:
  total_frames: 409_600
  frames_per_batch: 8_192
algo:
  epochs: 10
  minibatches: 8
  lr: 1.0e-3
  init_log_std: -0.5
eval:
  every_frames: 40_960
log:
  every_batches: 5
checkpointing:
  every_frames: 40_960
