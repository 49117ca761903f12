# python -m tracking_rl.perception_train: the nano detector + masks on rendered, labelled frames.
defaults:
  - base_perception_train   # the schema (tracking_rl/core/schema.py, PerceptionTrainConfig): every key and its default
  - _self_

hydra:
  output_subdir: null   # the app writes .hydra/ once it holds the run directory (tracking_rl/core/rundir.py)
  run:
    dir: outputs/perception_train/${now:%Y-%m-%d_%H-%M-%S}
  job:
    chdir: false
