# A manoeuvring target (preset=hard): faster than scene=moving, turning often and sharply (yaw rate redrawn with
# probability turn_prob each step, up to turn_rate_max rad/s).
defaults: [/schema/scene/targets@_here_, _self_]   # the other keys: tracking_rl/core/schema.py (TargetsConfig)
targets:
  motion: random_turns
  speed: [1.0, 2.5]
  turn_prob: 0.1
  turn_rate_max: 1.0
