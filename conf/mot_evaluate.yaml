# python -m tracking_rl.mot_evaluate: MOT trackers on identical detections, scored with TrackEval.
defaults:
  - config
  - base_mot_evaluate        # the schema (tracking_rl/core/schema.py, MOTEvaluateConfig): config's keys + tracker, motmetrics
  - override task: mot     # which brings scene=table4 and algo=dddqn, so that an experiment= file may pick others
  - _self_

# Its keys beside config's: tracker (rl | bytetrack | sort | supervision | ocsort | botsort, or a list:
# tracker=[rl,bytetrack,supervision]), checkpoint (tracker=rl: a task=mot training checkpoint, checkpoints/final.pt),
# motmetrics (also py-motmetrics' overall MOTA / MOTP / IDF1 / IDSW, motmetrics/<name> in eval.json); eval.episodes
# held-out simulated sequences from eval.seed (a data set's eval_split is used whole), eval.video (the first N
# sequences of each tracker as annotated videos, videos/<tracker>/episode_<k>.webm). Their defaults are the
# schema's (tracking_rl/core/schema.py: MOTEvaluateConfig, EvalConfig); task=mot makes HOTA the objective. Nothing is
# set here, so that an experiment= file's values (eval.seed, objective, scene=...) are not replaced by this file's.

hydra:
  run:
    dir: outputs/mot_evaluate/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: outputs/mot_evaluate_sweeps/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
