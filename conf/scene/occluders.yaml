# One target (constant velocity or constant acceleration, 0.5-1.5 m/s) and three table-top discs on its path
# (the discs' defaults: tracking_rl/core/schema.py, OccludersConfig).
defaults: [/schema/scene/occluders@_here_, _self_]
targets:
  motion: mixed
  speed: [0.5, 1.5]
  turn_rate_max: 0.3
  turn_prob: 0.02
