# python -m tracking_rl.mot_evaluate: MOT trackers on identical detections, scored with TrackEval.
defaults:
  - config
  - base_mot_evaluate        # the schema (tracking_rl/core/schema.py, MOTEvaluateConfig): config's keys + tracker, motmetrics
  - override task: mot     # which brings scene=table4 and algo=dddqn, so that an experiment= file may pick others
  - _self_

tracker: bytetrack         # rl | bytetrack | supervision, or a list: tracker=[rl,bytetrack,supervision]
checkpoint: null           # tracker=rl: a task=mot training checkpoint (checkpoints/final.pt)
objective: HOTA
motmetrics: true           # also py-motmetrics' overall MOTA / MOTP / IDF1 / IDSW (motmetrics/<name> in eval.json)
eval:
  episodes: 20             # held-out simulated sequences (a data set's eval_split is used whole)
  seed: 100_000
  video: 0                 # the first N sequences of each tracker as annotated videos, videos/<tracker>/episode_<k>.webm

hydra:
  run:
    dir: outputs/mot_evaluate/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: outputs/mot_evaluate_sweeps/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
