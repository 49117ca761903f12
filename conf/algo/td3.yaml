# TD3 (Fujimoto et al., 2018): twin critics, target policy smoothing, delayed actor.
defaults: [_ddpg, _self_]
name: td3
td3: true
