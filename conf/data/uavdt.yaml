# UAVDT (MOT protocol, cars only): <root>/<split>/<seq>_gt_whole.txt, <seq>_gt_ignore.txt, frames in <seq>/  (data=uavdt)
# data.detections is required: a directory of <seq>.txt detections (MOTChallenge detection layout)
defaults: [/schema/data/data@_here_, _self_]   # keys and defaults: tracking_rl/core/schema.py (DataConfig)
format: uavdt
