# One target that turns at random (yaw rate redrawn with probability turn_prob each step).
targets:
  num: 1
  motion: random_turns
  speed: [0.5, 1.5]
  speed_max: 3.0
  acc_max: 0.3
  turn_rate_max: 0.5
  turn_prob: 0.05
  length: [3.5, 4.5]
  width: [1.6, 2.0]
  num_classes: 1
  arena_half: 200.0
