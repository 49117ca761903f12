# Rendered pixels -> the nano detector and its instance masks (weights shipped in the package) -> fusion.
backend: nano
weights: null           # null: tracking_rl/perception/weights/nano.pt; or a file from python -m tracking_rl.perception.train
segment: true
max_det: 16
conf: 0.25              # score threshold, P(object) * P(class)
iou: 0.6                # NMS IoU
mask_size: 28
fuse:
  mode: box             # box | weighted | product (seed 000 sec. 3.1.2; tracking_rl/transforms/fuse.py). On the
  weight: 0.5           # validation frames no fused score beat the detector's own at equal false positives
  mask_threshold: 0.2   # (README, Results), so the chain keeps C; the masks tighten the box

render:
  background: texture
  brightness_jitter: 0.2
  noise_std: 4.0
  target_texture: true
