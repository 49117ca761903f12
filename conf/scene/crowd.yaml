# The tracked target (class 0) plus three distractors (class 1), each with a random motion model.
defaults: [/schema/scene/targets@_here_, _self_]   # the other keys: tracking_rl/core/schema.py (TargetsConfig)
targets:
  num: 4
  motion: mixed
  num_classes: 2     # the distractors are of class 1: the IBVS state follows class 0
