# Rendered pixels -> OpenCV detection -> classical masks -> mask-tight boxes.
backend: classical
segment: true
max_det: 16
render:
  background: texture
  brightness_jitter: 0.2
  noise_std: 4.0
  target_texture: true
fuse:
  mode: box             # box | weighted | product (tracking_rl/transforms/fuse.py)
  weight: 0.5
  mask_threshold: 0.2
