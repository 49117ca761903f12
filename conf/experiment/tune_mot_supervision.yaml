# @package _global_
# Roboflow trackers' ByteTrack (tracker=supervision, task.peers.supervision), tuned on scene=uav_mot:
# experiment=tune_mot's 12 trials.
# python -m tracking_rl.mot_evaluate -m experiment=tune_mot_supervision [task.association.cmc=truth]
defaults:
  - tune_mot
  - _self_
hydra:
  sweeper:
    study_name: tune_mot_supervision_${scene.name}_cmc_${task.association.cmc}
    storage: sqlite:///outputs/studies/tune_mot_supervision_${scene.name}_cmc_${task.association.cmc}.db
    params:
      tracker: supervision                 # fixed (mot_evaluate's own key: an experiment file cannot set it)
      motmetrics: false
      +task.peers.supervision.track_activation_threshold: interval(0.4, 0.9)
      +task.peers.supervision.high_conf_det_threshold: interval(0.3, 0.8)
      +task.peers.supervision.minimum_iou_threshold: interval(0.05, 0.5)
      +task.peers.supervision.minimum_consecutive_frames: int(interval(1, 4))
      +task.peers.supervision.lost_track_buffer: int(interval(5, 60))
