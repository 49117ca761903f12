"""Multi-object tracking core: a batched Kalman/IoU tracker whose life-cycle decisions come from a policy.

* :mod:`~tracking_rl.tracking.motion`: :class:`KalmanBoxMotion`, batched constant-velocity box filter;
* :mod:`~tracking_rl.tracking.cmc`: camera-motion compensation of the predictions (``TrackerConfig.cmc``:
  the frame-to-frame transform, from the scene's camera or estimated from the boxes, and the Kalman warp);
* :mod:`~tracking_rl.tracking.association`: :func:`box_iou`, :func:`mask_iou`, :func:`paired_mask_iou`,
  :func:`linear_assignment`;
* :mod:`~tracking_rl.tracking.state`: :class:`TrackState`, :class:`TrackArrays` (the tracks as numpy arrays);
* :mod:`~tracking_rl.tracking.policy`: decision kinds, action enums, the ``decide`` protocol;
* :mod:`~tracking_rl.tracking.features`: the per-decision feature layout (named column constants);
* :mod:`~tracking_rl.tracking.tracker`: :class:`Tracker` (``step``, and ``decisions``: the frame as a generator
  of :class:`PendingDecision`), :class:`TrackerConfig`, :class:`FrameResult`, :class:`DecisionRecord`,
  :func:`answer_decisions`;
* :mod:`~tracking_rl.tracking.bytetrack`: :class:`ByteTrackPolicy`, :class:`ByteTrackTracker`;
* :mod:`~tracking_rl.tracking.runner`: :func:`run_tracker` (sequence -> :class:`~tracking_rl.data.Tracks`).

The package is numpy only (float64 reals, int64 indices): features, actions, pending decisions, records,
results and tracks. Torch comes in where the RL agent meets the TensorDict environment,
:mod:`tracking_rl.mot.env`.
"""

from tracking_rl.tracking import features
from tracking_rl.tracking.association import box_iou, linear_assignment, mask_iou, paired_mask_iou
from tracking_rl.tracking.bytetrack import ByteTrackPolicy, ByteTrackTracker
from tracking_rl.tracking.motion import KalmanBoxMotion
from tracking_rl.tracking.policy import (
    DECISION_KINDS,
    MATCHED,
    UNMATCHED_DETECTION,
    UNMATCHED_TRACK,
    ConstantPolicy,
    MatchedAction,
    Policy,
    UnmatchedDetectionAction,
    UnmatchedTrackAction,
)
from tracking_rl.tracking.runner import detections_from_tracks, run_tracker
from tracking_rl.tracking.state import TrackArrays, TrackState
from tracking_rl.tracking.tracker import (
    Decision,
    DecisionRecord,
    FrameResult,
    PendingDecision,
    Tracker,
    TrackerConfig,
    answer_decisions,
)

__all__ = [
    "DECISION_KINDS", "MATCHED", "UNMATCHED_DETECTION", "UNMATCHED_TRACK", "ByteTrackPolicy", "ByteTrackTracker",
    "ConstantPolicy", "Decision", "DecisionRecord", "FrameResult", "KalmanBoxMotion", "MatchedAction",
    "PendingDecision", "Policy", "TrackArrays", "TrackState", "Tracker", "TrackerConfig",
    "UnmatchedDetectionAction", "UnmatchedTrackAction", "answer_decisions", "box_iou", "detections_from_tracks",
    "features", "linear_assignment", "mask_iou", "paired_mask_iou", "run_tracker",
]
