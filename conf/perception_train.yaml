# python -m tracking_rl.perception_train: the nano detector + masks on rendered, labelled frames.
seed: 0
threads: 2
out: null               # the weights file; null: <run dir>/nano.pt
overwrite: false        # replace the outputs of a finished or started run directory; without it a run refuses to write into one
data:
  train_frames: 10000   # per image size
  val_frames: 256
  sizes: [[128, 128], [128, 96]]   # width x height; the first width is the model's scale (input_width)
  targets: [1, 10]
  occluders: [0, 3]
  altitude: [5.0, 25.0]
  min_visible_px: 20
model:
  num_classes: 1
  width: 16
  num_protos: 8
train:
  epochs: 14
  batch_size: 32
  lr: 0.004
  weight_decay: 0.0005
  warmup_steps: 200
  grad_clip: 10.0
  flip: true
  blur:                  # Gaussian blur of a share of the frames (defocus, motion), which the renderer does not draw
    prob: 0.3
    sigma: [0.5, 1.5]    # std range, pixels
  log_every: 100         # steps between progress lines
  box_gain: 5.0
  mask_gain: 2.0
  radius: 2.5
eval:
  iou: 0.6
  max_det: 32
  score_threshold: 0.5
hydra:
  output_subdir: null   # the app writes .hydra/ once it holds the run directory (tracking_rl/core/rundir.py)
  run:
    dir: outputs/perception_train/${now:%Y-%m-%d_%H-%M-%S}
  job:
    chdir: false
