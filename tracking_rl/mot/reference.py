"""The outside ByteTrack reference: Roboflow's ``trackers`` package (``ByteTrackTracker`` on
``supervision.Detections``), the successor of ``supervision.ByteTrack`` (removed from supervision 0.31).

``trackers`` 2.6.1 is installed with ``pip install --no-deps trackers==2.6.1``: its ``opencv-python`` requirement
would clash with this project's ``opencv-python-headless``, whose ``cv2`` serves it as well.

Semantics of ``trackers``' ByteTrack that show in the output (checked in ``tests/test_mot_reference.py``):

* a track is output only once confirmed: a new detection (score >= ``track_activation_threshold`` and >=
  ``high_conf_det_threshold``) starts an unconfirmed tracklet and is returned with ``tracker_id = -1``; the tracklet
  is confirmed, and gets an id, on the update where it reaches ``minimum_consecutive_frames`` consecutive matches
  (the spawning frame counts as one) -- but never on the spawning frame itself, so even with
  ``minimum_consecutive_frames=1`` a track's first row is the frame after its first detection. Rows with
  ``tracker_id = -1`` (unconfirmed tracklets, unmatched low-score detections) are dropped here;
* the output boxes and scores are the *matched detections'* (not the Kalman estimates), and a lost track outputs
  nothing until it is matched again (within ``lost_track_buffer`` frames, scaled by ``frame_rate / 30``);
* ids are 0-based there; here they are shifted by +1 (MOTChallenge ids are >= 1).
"""
from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from tracking_rl.data.tracks import Tracks

INSTALL = "pip install --no-deps trackers==2.6.1"

#: ``trackers.ByteTrackTracker``'s own defaults (2.6.1)
DEFAULTS = {"lost_track_buffer": 30, "frame_rate": 30.0, "track_activation_threshold": 0.7,
            "minimum_consecutive_frames": 2, "minimum_iou_threshold": 0.1, "high_conf_det_threshold": 0.6}


def _import():
    try:
        import supervision as sv  # lazy: optional extra (supervision)
        from trackers import ByteTrackTracker  # lazy: optional extra (trackers)
    except ImportError as err:
        raise ImportError("the outside ByteTrack reference needs Roboflow's `trackers` package (with supervision); "
                          f"install it with `{INSTALL}` ({err})") from err
    return sv, ByteTrackTracker


def _frame(item, k: int) -> tuple[np.ndarray, np.ndarray]:
    """``(boxes_xyxy [N, 4], scores [N])`` of frame ``k + 1`` as float32 numpy arrays (torch tensors accepted)."""
    if isinstance(item, dict):
        item = (item["boxes"], item["scores"])
    if not isinstance(item, (tuple, list)) or len(item) not in (2, 3):
        raise ValueError(f"run_supervision_bytetrack: frame {k + 1} is {type(item).__name__}; expected "
                         "(boxes_xyxy, scores[, masks]) or a mapping with 'boxes', 'scores'")
    boxes, scores = (np.asarray(x.detach().cpu() if hasattr(x, "detach") else x, dtype=np.float32)
                     for x in item[:2])
    boxes = boxes.reshape(-1, 4)
    scores = scores.reshape(-1)
    if len(boxes) != len(scores):
        raise ValueError(f"run_supervision_bytetrack: frame {k + 1} has {len(boxes)} boxes but {len(scores)} scores")
    return boxes, scores


def run_supervision_bytetrack(frames: Iterable, *, width: int | None = None, height: int | None = None,
                              lost_track_buffer: int = DEFAULTS["lost_track_buffer"],
                              frame_rate: float = DEFAULTS["frame_rate"],
                              track_activation_threshold: float = DEFAULTS["track_activation_threshold"],
                              minimum_consecutive_frames: int = DEFAULTS["minimum_consecutive_frames"],
                              minimum_iou_threshold: float = DEFAULTS["minimum_iou_threshold"],
                              high_conf_det_threshold: float = DEFAULTS["high_conf_det_threshold"]) -> Tracks:
    """Run ``trackers.ByteTrackTracker`` (arguments named and defaulted as there) over ``frames`` (item ``k`` =
    frame ``k + 1``: ``(boxes_xyxy [N, 4], scores [N][, masks])`` or ``{"boxes", "scores"}``, as for
    :func:`~tracking_rl.tracking.runner.run_tracker`; ``Sequence.frame_detections()`` gives them).

    ``width`` / ``height`` (the image size, as our trackers take it) are accepted and unused: ``trackers``'
    ByteTrack does not depend on the image size and does not clip boxes to it.

    Returns the confirmed rows as :class:`Tracks` like ``run_tracker``: 1-based ``frame``, ``id`` (the library's
    0-based id + 1), ``xywh`` (the matched detection's box), ``score``; rows by frame, then id. Masks are ignored.
    """
    sv, ByteTrackTracker = _import()
    tracker = ByteTrackTracker(lost_track_buffer=lost_track_buffer, frame_rate=frame_rate,
                               track_activation_threshold=track_activation_threshold,
                               minimum_consecutive_frames=minimum_consecutive_frames,
                               minimum_iou_threshold=minimum_iou_threshold,
                               high_conf_det_threshold=high_conf_det_threshold)
    out_frame, out_id, out_xyxy, out_score = [], [], [], []
    for k, item in enumerate(frames):
        boxes, scores = _frame(item, k)
        res = tracker.update(sv.Detections(xyxy=boxes, confidence=scores))
        if not len(res):
            continue
        keep = np.asarray(res.tracker_id) >= 0
        out_frame.append(np.full(int(keep.sum()), k + 1, np.int64))
        out_id.append(np.asarray(res.tracker_id)[keep].astype(np.int64) + 1)
        out_xyxy.append(np.asarray(res.xyxy, dtype=np.float64)[keep].reshape(-1, 4))
        out_score.append(np.asarray(res.confidence, dtype=np.float64)[keep])
    if not out_frame:
        return Tracks(frame=np.zeros(0, np.int64), id=np.zeros(0, np.int64), xywh=np.zeros((0, 4)),
                      score=np.zeros(0))
    xyxy = np.concatenate(out_xyxy)
    return Tracks(frame=np.concatenate(out_frame), id=np.concatenate(out_id),
                  xywh=np.concatenate([xyxy[:, :2], xyxy[:, 2:] - xyxy[:, :2]], axis=1),
                  score=np.concatenate(out_score)).sorted()
