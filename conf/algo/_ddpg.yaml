# Shared settings of the DDPG family (private: pick algo=ddpg|td3|per_ddpg).
family: ddpg
td3: false
gamma: 0.99
actor_lr: 3.0e-4
critic_lr: 1.0e-3
hidden: [128, 128]
loss_function: smooth_l1     # Huber: the -100 of a lost target would dominate a squared loss
grad_clip: 10.0
# actions are normalised to [-1, 1] (NormalizedActionTransform): noise values are fractions of the range
policy_noise: 0.2             # TD3 target-policy smoothing std
noise_clip: 0.5
policy_delay: 2
noise:                        # exploration noise added to the actor's action
  kind: gaussian              # gaussian | ou (Ornstein-Uhlenbeck)
  scale: 0.2                  # std (gaussian) or sigma (ou), annealed by the factor sigma_init -> sigma_end
  sigma_init: 1.0
  sigma_end: 0.25
  anneal_frames: 30_000
  theta: 0.15
target:
  kind: soft
  tau: 0.005
  interval: 1
