# DQN (Mnih et al., 2015): target network, no double estimate.
defaults: [_dqn, _self_]
name: dqn
