# @package _global_
# Roboflow trackers' BoT-SORT (tracker=botsort, task.peers.botsort), tuned on scene=uav_mot: experiment=tune_mot's
# 12 trials. Its own image-based compensation (enable_cmc) is skipped by the library without frames, as here.
# python -m tracking_rl.mot_evaluate -m experiment=tune_mot_botsort [task.association.cmc=truth]
defaults:
  - tune_mot
  - _self_
hydra:
  sweeper:
    study_name: tune_mot_botsort_${scene.name}_cmc_${task.association.cmc}
    storage: sqlite:///outputs/studies/tune_mot_botsort_${scene.name}_cmc_${task.association.cmc}.db
    params:
      tracker: botsort                 # fixed (mot_evaluate's own key: an experiment file cannot set it)
      motmetrics: false
      +task.peers.botsort.track_activation_threshold: interval(0.4, 0.9)
      +task.peers.botsort.high_conf_det_threshold: interval(0.3, 0.8)
      +task.peers.botsort.minimum_iou_threshold_first_assoc: interval(0.05, 0.5)
      +task.peers.botsort.minimum_consecutive_frames: int(interval(1, 4))
      +task.peers.botsort.lost_track_buffer: int(interval(5, 60))
