# Dueling Double DQN (seed nisd eq. 4-6): dueling V/A head + double estimate.
defaults: [/schema/algo/dqn@_here_, _self_]    # the DQN family's keys and defaults: tracking_rl/core/schema.py (DQNAlgo)
name: dddqn
double: true
dueling: true
