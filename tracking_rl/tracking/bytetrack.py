"""ByteTrack (Zhang et al., ECCV 2022) as a rule-based policy for :class:`~tracking_rl.tracking.tracker.Tracker`.

The thresholds are named after ByteTrack's own (``track_thresh``, ``det_thresh``, ``match_thresh``,
``track_buffer``) and default to its MOT17 settings; the association part (two stages, score fusion,
tentative-track stage) is handed to the tracker as :attr:`ByteTrackPolicy.tracker_config`, and the
life-cycle rules are :meth:`ByteTrackPolicy.decide`, read off the same feature rows an agent would see:

* matched pair: always UPDATE (association already enforced the IoU minimums);
* unmatched track: TERMINATE if TENTATIVE (ByteTrack drops an unconfirmed track at its first miss) or if
  ``TIME_SINCE_UPDATE > max_time_lost`` (ByteTrack: ``frame_id - end_frame > max_time_lost``), else COAST;
* unmatched detection: START if ``DET_SCORE >= new_track_thresh`` (ByteTrack's ``det_thresh``), else
  REJECT (this also discards the low-score detections left after the second stage).

Not reproduced: ByteTrack's removal of TRACKED/LOST duplicates (IoU > 0.85) and its frame-rate scaling of
the buffer (pass ``max_time_lost`` already scaled). ``min_hits`` = 2 is ByteTrack's rule "activated on the
second match, or at once on frame 1".
"""

from __future__ import annotations

import dataclasses

import numpy as np

from tracking_rl.core.schema import MOTBaseline
from tracking_rl.tracking import features as F
from tracking_rl.tracking.policy import (
    MATCHED,
    UNMATCHED_DETECTION,
    UNMATCHED_TRACK,
    MatchedAction,
    UnmatchedDetectionAction,
    UnmatchedTrackAction,
)
from tracking_rl.tracking.tracker import Tracker, TrackerConfig


class ByteTrackPolicy:
    """ByteTrack's thresholds and life-cycle rules.

    * ``high_thresh`` (0.5, ByteTrack ``track_thresh``): first-stage detections have score ``>=`` this;
    * ``low_thresh`` (0.1): second-stage detections have ``low_thresh < score < high_thresh``;
    * ``match_iou`` (0.2 = 1 - ``match_thresh`` 0.8): minimum (score-fused) IoU in the first stage;
    * ``second_match_iou`` (0.5) and ``tentative_match_iou`` (0.3): minimum IoU in stages 2 and 3;
    * ``new_track_thresh`` (0.6, ByteTrack ``det_thresh = track_thresh + 0.1``): score to start a track;
    * ``max_time_lost`` (30 frames, ``track_buffer`` at 30 fps): terminate a track unseen for longer;
    * ``min_hits`` (2): updates to confirm a tentative track; ``fuse_score`` (True): IoU times score;
    * ``report_lost`` (False, ByteTrack's behaviour): also output the lost tracks at their predicted boxes
      while they coast (not ByteTrack: a variant for comparison with a learned policy that reports them).
    """

    two_stage = True

    def __init__(self, **thresholds):
        # the keywords and their defaults: the schema's task.baseline (MOTBaseline), ByteTrack's MOT17 settings
        b = MOTBaseline(**thresholds)
        high_thresh, low_thresh, match_iou = b.high_thresh, b.low_thresh, b.match_iou
        second_match_iou, tentative_match_iou, new_track_thresh = b.second_match_iou, b.tentative_match_iou, \
            b.new_track_thresh
        max_time_lost, min_hits, fuse_score, report_lost = b.max_time_lost, b.min_hits, b.fuse_score, b.report_lost
        if int(max_time_lost) != max_time_lost or max_time_lost < 0:
            raise ValueError(f"ByteTrackPolicy.max_time_lost: expected an integer >= 0, got {max_time_lost!r}")
        if not 0.0 <= float(new_track_thresh) <= 1.0:
            raise ValueError(f"ByteTrackPolicy.new_track_thresh: expected a number in [0, 1], "
                             f"got {new_track_thresh!r}")
        self.high_thresh, self.low_thresh = float(high_thresh), float(low_thresh)
        self.match_iou, self.second_match_iou = float(match_iou), float(second_match_iou)
        self.tentative_match_iou, self.new_track_thresh = float(tentative_match_iou), float(new_track_thresh)
        self.max_time_lost, self.min_hits, self.fuse_score = int(max_time_lost), int(min_hits), bool(fuse_score)
        self.tracker_config = TrackerConfig(
            match_iou=self.match_iou, two_stage=True, high_score=self.high_thresh, low_score=self.low_thresh,
            second_match_iou=self.second_match_iou, tentative_match_iou=self.tentative_match_iou,
            fuse_score=self.fuse_score, mask_weight=0.0, min_hits=self.min_hits, activate_first_frame=True,
            report_lost=bool(report_lost))

    def decide(self, kind: str, features: np.ndarray) -> np.ndarray:
        """int64 ``[n]`` actions for the feature rows ``[n, NUM_FEATURES]`` of one kind (see the module)."""
        f = features
        if kind == MATCHED:
            actions = np.full(f.shape[0], int(MatchedAction.UPDATE))
        elif kind == UNMATCHED_TRACK:
            drop = (f[:, F.IS_TENTATIVE] > 0) | (f[:, F.TIME_SINCE_UPDATE] > self.max_time_lost)
            actions = np.where(drop, int(UnmatchedTrackAction.TERMINATE), int(UnmatchedTrackAction.COAST))
        elif kind == UNMATCHED_DETECTION:
            start = f[:, F.DET_SCORE] >= self.new_track_thresh
            actions = np.where(start, int(UnmatchedDetectionAction.START), int(UnmatchedDetectionAction.REJECT))
        else:
            raise ValueError(f"ByteTrackPolicy.decide: unknown decision kind {kind!r}")
        return actions.astype(np.int64, copy=False)


class ByteTrackTracker(Tracker):
    """``Tracker`` driven by a :class:`ByteTrackPolicy` built from ``thresholds`` (its keyword arguments);
    ``cmc``: the camera-motion compensation of its predictions (``task.association.cmc``, ``None``: the schema's
    default, none; :mod:`~tracking_rl.tracking.cmc`)."""

    def __init__(self, width: float, height: float, *, motion=None, cmc: str | None = None, **thresholds):
        policy = ByteTrackPolicy(**thresholds)
        config = policy.tracker_config
        if cmc is not None:
            config = dataclasses.replace(config, cmc=cmc)
            policy.tracker_config = config
        super().__init__(width, height, policy, config=config, motion=motion)
