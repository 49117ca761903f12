# Rendered pixels -> OpenCV detection -> classical masks -> mask-tight boxes.
defaults: [/schema/perception/classical@_here_, _self_]   # keys and defaults (render, fuse): tracking_rl/core/schema.py (ClassicalPerception)
backend: classical
