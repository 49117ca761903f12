# UAVDT (MOT protocol, cars only): <root>/<split>/<seq>_gt_whole.txt, <seq>_gt_ignore.txt, frames in <seq>/  (data=uavdt)
defaults: [/schema/data/data@_here_, _self_]   # keys and defaults: tracking_rl/core/schema.py (DataConfig)
format: uavdt
root: null
train_split: train
eval_split: test
sequences: null
detections: null         # required: a directory of <seq>.txt detections (MOTChallenge detection layout)
image_size: null
