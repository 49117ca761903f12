# Double DQN (van Hasselt et al., 2016): online argmax, target-network value.
defaults: [/schema/algo/dqn@_here_, _self_]    # the DQN family's keys and defaults: tracking_rl/core/schema.py (DQNAlgo)
name: ddqn
double: true
