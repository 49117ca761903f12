# Detections from the projected ground truth, with a detector's failure modes (no pixels: fast).
backend: oracle
max_det: 8
miss_prob: 0.02
min_visible: 0.3        # a target less in view than this is never detected
box_jitter: 0.01        # std of each box coordinate, as a fraction of the box side
false_positives: 0.1    # mean false boxes per frame (Poisson)
fp_size: [0.05, 0.2]
tp_score: [0.8, 1.0]
fp_score: [0.2, 0.6]
cls_score: [0.9, 1.0]
fuse:
  mode: box             # box | weighted | product (tracking_rl/transforms/fuse.py)
  weight: 0.5
  mask_threshold: 0.2
