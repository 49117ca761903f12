# Shared settings of the DDPG family (private: pick algo=ddpg|td3|per_ddpg).
family: ddpg
td3: false
gamma: 0.99
actor_lr: 3.0e-4
critic_lr: 1.0e-3
hidden: [128, 128]
loss_function: l2
grad_clip: 0.0
policy_noise: 0.2             # TD3 target smoothing (action units)
noise_clip: 0.5
policy_delay: 2
noise:                        # exploration noise added to the actor's action
  kind: gaussian              # gaussian | ou (Ornstein-Uhlenbeck)
  scale: 0.6                  # std (gaussian) or sigma (ou) in action units, annealed by sigma_init -> sigma_end
  sigma_init: 1.0
  sigma_end: 0.2
  anneal_frames: 30_000
  theta: 0.15
target:
  kind: soft
  tau: 0.005
  interval: 1
