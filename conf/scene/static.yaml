# One static target (the IBVS seed's own experiment).
defaults: [/schema/scene/targets@_here_, _self_]   # the other keys: tracking_rl/core/schema.py (TargetsConfig)
targets:
  motion: static
