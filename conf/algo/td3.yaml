# TD3 (Fujimoto et al., 2018): twin critics, target policy smoothing, delayed actor.
defaults: [/schema/algo/ddpg@_here_, _self_]   # the DDPG family's keys and defaults: tracking_rl/core/schema.py (DDPGAlgo)
name: td3
td3: true
