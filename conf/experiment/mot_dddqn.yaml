# @package _global_
# Seed nisd: a Dueling Double DQN makes the track life-cycle decisions on simulated Table 4 sequences with noisy
# oracle detections (misses, jitter, false positives, clutter). One frame of the collector = one decision.
# python -m tracking_rl.train experiment=mot_dddqn [algo=dqn|ddqn] [buffer=prioritized] [seed=1]
defaults:
  - override /task: mot
  - override /scene: table4
  - override /algo: dddqn
objective: HOTA               # validation picks the policy with the best HOTA on the validation sequences
env:
  num_envs: 8
collector:
  total_frames: 150_016       # decisions (about 120 sequences of 100 frames; 3-4 min here): 586 batches of 256,
                              # a multiple of frames_per_batch (checked); 150_000 was rounded up to this by TorchRL
  frames_per_batch: 256
  init_random_frames: 2_048
  learning_starts: 2_048
optim:
  batch_size: 128             # Table 4
  updates_per_batch: 16
algo:
  lr: 1.0e-4                  # Table 4: DDDQN learning rate
  hidden: [128, 128, 128]     # Table 4: 3 hidden layers
  gamma: 0.9
  eps_init: 1.0
  eps_end: 0.1                # Table 4: epsilon 0.1
  eps_anneal_frames: 50_000
buffer:
  size: 100_000               # Table 4
eval:
  episodes: 20                # held-out sequences (eval.seed on)
  train_episodes: 8           # validation sequences (eval.val_seed on)
  every_frames: 25_000
checkpointing:
  every_frames: 50_000
report:
  group_by: [task.name, algo.name, algo.gamma, algo.eps_end, buffer.kind]
  metrics: [HOTA, IDF1, MOTA, AssA, IDSW, decision_accuracy, mean_return]
