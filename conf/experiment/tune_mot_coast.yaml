# @package _global_
# Our ByteTrack rules with reported coasting (task.baseline.report_lost: a lost track is output at its Kalman
# prediction while it coasts, for at most max_time_lost frames), tuned on scene=uav_mot: experiment=tune_mot's 12
# trials.
# python -m tracking_rl.mot_evaluate -m experiment=tune_mot_coast [task.association.cmc=truth|boxes]
defaults:
  - tune_mot
  - _self_
task:
  baseline:
    report_lost: true
hydra:
  sweeper:
    study_name: tune_mot_coast_${scene.name}_cmc_${task.association.cmc}
    storage: sqlite:///outputs/studies/tune_mot_coast_${scene.name}_cmc_${task.association.cmc}.db
    params:
      tracker: bytetrack                 # fixed (mot_evaluate's own key: an experiment file cannot set it)
      motmetrics: false
      task.baseline.high_thresh: interval(0.3, 0.8)
      task.baseline.new_track_thresh: interval(0.4, 0.9)
      task.baseline.match_iou: interval(0.05, 0.5)
      task.baseline.max_time_lost: int(interval(1, 16))
