# Uniform replay: keys and defaults in tracking_rl/core/schema.py (UniformBuffer).
defaults: [/schema/buffer/uniform@_here_, _self_]
kind: uniform
