# Multi-object tracking (seed nisd_yolov8_nis_dddqn_uav_mot): a DQN-family agent makes the track life-cycle
# decisions ByteTrack hard-codes (tracking_rl/tracking/policy.py). One environment step = one decision.
# Sequences: the simulator (scene=table4 | mot_crowd, detections from task.detector) or, with data=<format>
# data.root=PATH, a data set on disk (its det.txt or a detector over its frames; its ground truth for the reward).
name: mot
detector:                  # noisy oracle over the simulator's ground truth (tracking_rl/mot/detections.py)
  p_detect: 0.9            # detection probability of a fully visible target
  min_visible: 0.3         # no detection below this visible fraction
  jitter: 0.05             # box-coordinate noise std, fraction of the box size
  fp_rate: 1.0             # false positives per frame (Poisson)
  p_duplicate: 0.02        # a second, shifted box on a target
  clutter:                 # persistent false alarms at fixed spots
    count: 1
    rate: 0.3
association:               # candidate pairs (tracking_rl.tracking.TrackerConfig): ByteTrack's own, so the agent
  two_stage: true          # and the rule-based baseline decide over the same pairs
  match_iou: 0.2
  high_score: 0.5
  low_score: 0.1
  second_match_iou: 0.5
  tentative_match_iou: 0.3
  fuse_score: true
  mask_weight: 0.0         # > 0: mix mask IoU into the similarity where masks exist
  min_hits: 2
  report_lost: true        # the agent's COAST reports the track at its predicted box ("coast on the prediction")
reward:                    # tracking_rl/mot/rewards.py: +correct for a right decision, else the named penalty
  correct: 1.0
  false_update: -1.0
  id_switch: -2.0
  missed_update: -1.0
  premature_termination: -1.0
  dead_coast: -0.5
  false_birth: -1.0
  missed_birth: -1.0
  horizon: 0               # COAST is right while the track's target is in view (ground-truth row, hidden or not)
                           # on this frame or one of the next `horizon` frames
  iou_threshold: 0.5        # detection-to-target matching
  coast_iou: 0.5           # ... and, while the target is on the frame, the reported prediction overlaps it this much
fusion:                    # seed eq. (10)-(11), Algorithm 2: accept iff alpha C + (1 - alpha) Q/max Q > threshold
  enabled: true            # (tracking only: training explores epsilon-greedily on Q)
  alpha: 0.5               # chosen on the validation sequences (eval.val_seed on) with a DDDQN over
  threshold: 0.75          # alpha 0-0.75 x threshold 0.5-0.9; enabled=false: the greedy arg-max
  kinds: [matched, unmatched_detection]
baseline:                  # tracker=bytetrack (tracking_rl.tracking.ByteTrackPolicy thresholds)
  high_thresh: 0.5
  low_thresh: 0.1
  match_iou: 0.2
  second_match_iou: 0.5
  tentative_match_iou: 0.3
  new_track_thresh: 0.6
  max_time_lost: 30
  min_hits: 2
  fuse_score: true
  report_lost: false       # true: also report lost tracks at their predictions while they coast (not ByteTrack)
supervision: {}            # tracker=supervision: trackers.ByteTrackTracker keyword arguments (its defaults if empty)
