# PPO (Schulman et al., 2017): clipped surrogate, GAE, a tanh-squashed Gaussian policy; on-policy, many envs.
defaults: [/schema/algo/ppo@_here_, _self_]    # the on-policy family's keys and defaults: tracking_rl/core/schema.py (PPOAlgo)
name: ppo
