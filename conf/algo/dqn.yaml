# DQN (Mnih et al., 2015): target network, no double estimate.
defaults: [/schema/algo/dqn@_here_, _self_]    # the DQN family's keys and defaults: tracking_rl/core/schema.py (DQNAlgo)
name: dqn
