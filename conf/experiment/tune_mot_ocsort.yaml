# @package _global_
# Roboflow trackers' OC-SORT (tracker=ocsort, task.peers.ocsort), tuned on scene=uav_mot: experiment=tune_mot's
# 12 trials.
# python -m tracking_rl.mot_evaluate -m experiment=tune_mot_ocsort [task.association.cmc=truth]
defaults:
  - tune_mot
  - _self_
hydra:
  sweeper:
    study_name: tune_mot_ocsort_${scene.name}_cmc_${task.association.cmc}
    storage: sqlite:///outputs/studies/tune_mot_ocsort_${scene.name}_cmc_${task.association.cmc}.db
    params:
      tracker: ocsort                 # fixed (mot_evaluate's own key: an experiment file cannot set it)
      motmetrics: false
      +task.peers.ocsort.high_conf_det_threshold: interval(0.3, 0.8)
      +task.peers.ocsort.minimum_iou_threshold: interval(0.05, 0.5)
      +task.peers.ocsort.minimum_consecutive_frames: int(interval(1, 4))
      +task.peers.ocsort.lost_track_buffer: int(interval(5, 60))
      +task.peers.ocsort.direction_consistency_weight: interval(0.0, 0.5)
