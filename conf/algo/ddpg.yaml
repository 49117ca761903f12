# DDPG (Lillicrap et al., 2016).
defaults: [_ddpg, _self_]
name: ddpg
