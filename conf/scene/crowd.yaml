# The tracked target (class 0) plus three distractors (class 1), each with a random motion model.
targets:
  num: 4
  motion: mixed
  speed: [0.0, 1.0]
  speed_max: 3.0
  acc_max: 0.3
  turn_rate_max: 0.5
  turn_prob: 0.05
  length: [3.5, 4.5]
  width: [1.6, 2.0]
  num_classes: 2     # the distractors are of class 1: the IBVS state follows class 0
  arena_half: 200.0
