# DDPG (Lillicrap et al., 2016).
defaults: [/schema/algo/ddpg@_here_, _self_]   # the DDPG family's keys and defaults: tracking_rl/core/schema.py (DDPGAlgo)
name: ddpg
