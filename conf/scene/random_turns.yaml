# One target that turns at random (yaw rate redrawn with probability turn_prob each step).
defaults: [/schema/scene/targets@_here_, _self_]   # the other keys: tracking_rl/core/schema.py (TargetsConfig)
targets:
  motion: random_turns
  speed: [0.5, 1.5]
