# A manoeuvring target (preset=hard): faster than scene=moving, turning often and sharply (yaw rate redrawn with
# probability turn_prob each step, up to turn_rate_max rad/s) and stopping now and then: a moving target stops with
# probability stop_prob each step (0.02: about every 5 s of motion at dt = 0.1 s) for stop_mean_s seconds on
# average (geometric durations), then resumes the velocity it stopped with (envs/world.py's docstring).
defaults: [/schema/scene/targets@_here_, _self_]   # the other keys: tracking_rl/core/schema.py (TargetsConfig)
targets:
  motion: random_turns
  speed: [1.0, 2.5]
  turn_prob: 0.1
  turn_rate_max: 1.0
  stop_prob: 0.02
  stop_mean_s: 1.5
