# Rendered pixels -> the nano detector and its instance masks (weights shipped in the package) -> fusion.
defaults: [/schema/perception/nano@_here_, _self_]   # keys and defaults (weights, thresholds, fuse, render): tracking_rl/core/schema.py (NanoPerception)
backend: nano
