# Proportional prioritized replay (Schaul et al., 2016): keys and defaults in tracking_rl/core/schema.py (PrioritizedBuffer).
defaults: [/schema/buffer/prioritized@_here_, _self_]
kind: prioritized
