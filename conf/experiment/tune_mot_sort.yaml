# @package _global_
# Roboflow trackers' SORT (tracker=sort, task.peers.sort), tuned on scene=uav_mot: experiment=tune_mot's 12 trials.
# python -m tracking_rl.mot_evaluate -m experiment=tune_mot_sort [task.association.cmc=truth]
defaults:
  - tune_mot
  - _self_
hydra:
  sweeper:
    study_name: tune_mot_sort_${scene.name}_cmc_${task.association.cmc}
    storage: sqlite:///outputs/studies/tune_mot_sort_${scene.name}_cmc_${task.association.cmc}.db
    params:
      tracker: sort                 # fixed (mot_evaluate's own key: an experiment file cannot set it)
      motmetrics: false
      +task.peers.sort.track_activation_threshold: interval(0.1, 0.8)
      +task.peers.sort.minimum_iou_threshold: interval(0.05, 0.5)
      +task.peers.sort.minimum_consecutive_frames: int(interval(1, 4))
      +task.peers.sort.lost_track_buffer: int(interval(5, 60))
