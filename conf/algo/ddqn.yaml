# Double DQN (van Hasselt et al., 2016): online argmax, target-network value.
defaults: [_dqn, _self_]
name: ddqn
double: true
