# One target at constant velocity (0-1 m/s, random heading): the schema's defaults (tracking_rl/core/schema.py, TargetsConfig).
defaults: [/schema/scene/targets@_here_, _self_]
