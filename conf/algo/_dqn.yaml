# Shared settings of the DQN family (private: pick algo=dqn|ddqn|dddqn).
family: dqn
double: false
dueling: false
gamma: 0.99
lr: 1.0e-4
hidden: [128, 128]
loss_function: smooth_l1
grad_clip: 10.0
eps_init: 1.0
eps_end: 0.05                 # final exploration epsilon
eps_anneal_frames: 20_000
target:
  kind: hard                  # hard: copy every `interval` updates; soft: Polyak with tau
  interval: 500
  tau: 0.005
