# Detections from the projected ground truth, with a detector's failure modes (no pixels: fast).
defaults: [/schema/perception/oracle@_here_, _self_]   # keys and defaults (miss rate, jitter, false positives, fuse): tracking_rl/core/schema.py (OraclePerception)
backend: oracle
