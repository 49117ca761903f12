# python -m tracking_rl.perception_evaluate [predictor=nano|classical] [weights=PATH] [key=value ...]
# Held-out evaluation of a perception predictor on rendered frames: COCO box / mask mAP, mask IoU, and the
# TP / FP / FN rates of the raw boxes against the boxes fused with the masks. Writes eval.json, report.md and
# report.png to the run directory (tracking_rl/perception_evaluate.py).
predictor: nano       # nano (learned, tracking_rl/perception/weights/nano.pt) | classical (OpenCV, no learning)
weights: null         # nano weights file; null = the shipped tracking_rl/perception/weights/nano.pt
conf: 0.001           # the predictor's score threshold: low, so mAP sees the whole ranking
iou: 0.7              # the nano predictor's NMS IoU: 0.7 (YOLO's val setting) beat 0.5, 0.6, 0.8 on the validation frames; the chain uses 0.6 (fewer duplicates)
max_det: 16           # detections per frame
mask_size: 28         # classical predictor: box-grid mask side
classical: {}         # classical predictor: ClassicalPredictor keywords: BlobDetector (sat_threshold, sat_full, min_area, open_size), margin
batch: 64             # frames per predictor call
seed: 300_000         # held-out: training renders small seeds; set k renders from seed + sets.<k>.seed_offset
threads: 2            # torch intra-op threads
overwrite: false      # replace the outputs of a finished or started run directory; without it a run refuses to write into one
score_threshold: 0.5  # operating point of the TP / FP / FN rows (confidence >= this)
iou_threshold: 0.5    # a detection is a true positive at box IoU >= this with an unmatched ground truth
fuse:                 # tracking_rl.transforms.fuse.fuse_detections (the chain's perception.fuse)
  mode: weighted      # box | weighted | product: the seed's weighted averaging, with the weight and mask threshold
  weight: 0.75        # that did best on the training run's validation frames (seed 1000; docs/perception.md)
  mask_threshold: 0.2

sets:                 # named held-out sets: render_dataset arguments (seed = seed + seed_offset)
  standard:           # the training distribution's spread: 1-8 targets, up to 3 occluders
    seed_offset: 0
    num_frames: 256
    width: 128
    height: 128
    targets: [1, 8]
    occluders: [0, 3]
    batch: 32
  crowded:            # 8-12 targets and 3-7 occluders: mean occluded share (1 - visible) of the labelled objects
    seed_offset: 1    # ~0.2 (hidden by occluders, by each other and by the image border): 0.21 on this set,
    num_frames: 256   # 0.195 over 5 seeds (0.17 .. 0.23: the per-batch altitude draws dominate)
    width: 128
    height: 128
    targets: [8, 12]
    occluders: [3, 7]
    batch: 8          # 32 scene configurations (target count, occluders, altitude range, renderer variant)
  default_res:        # the default camera's resolution (the nano model resizes to its training width)
    seed_offset: 2
    num_frames: 32
    width: 640
    height: 480
    targets: [1, 8]
    occluders: [0, 3]
    batch: 8

hydra:
  output_subdir: null   # the app writes .hydra/ once it holds the run directory (tracking_rl/core/rundir.py)
  run:
    dir: outputs/perception_eval/${now:%Y-%m-%d_%H-%M-%S}
  job:
    chdir: false
