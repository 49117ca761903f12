# Rendered pixels -> your own ultralytics YOLOv8 detect / segment weights (optional extra: pip install
# 'tracking-rl[ultralytics]') -> fusion. Nothing is downloaded: perception.weights must name your .pt file.
backend: ultralytics
weights: null           # required: your YOLOv8 .pt checkpoint (e.g. runs/segment/train/weights/best.pt)
segment: true           # use the mask head of a -seg model; a detect model gives no masks either way
max_det: 16
conf: 0.25              # ultralytics confidence threshold (YOLOv8: best class probability; obj_prob = conf, cls_prob = 1)
iou: 0.7                # NMS IoU (ultralytics' default)
imgsz: null             # inference size, int or [h, w]; null: the size the checkpoint was trained at
mask_size: 28
device: cpu             # ultralytics device string: cpu | cuda:0 | 0
fuse:
  mode: weighted        # box | weighted | product (tracking_rl/transforms/fuse.py)
  weight: 0.5
  mask_threshold: 0.5
render:
  background: texture
  brightness_jitter: 0.2
  noise_std: 4.0
  target_texture: true
