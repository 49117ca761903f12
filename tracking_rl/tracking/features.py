"""The per-decision feature vector: one layout for all three decision kinds.

Row layout (float, ``NUM_FEATURES`` columns; index constants below, names in :data:`FEATURE_NAMES`).
"det" is the decision's detection, "track" its track *after this frame's prediction*, "ref box" the
detection's box when there is one, else the track's predicted box.

====  =====================  ==================================================================================
 col  name                   value (``-`` marks the default where the decision has no such object)
====  =====================  ==================================================================================
   0  ``DET_SCORE``          detection confidence ``C`` (- 0)
   1  ``BOX_IOU``            matched: IoU(det box, predicted track box); unmatched track: its best IoU with any
                             detection of the frame; unmatched detection: its best IoU with any predicted track
   2  ``MASK_IOU``           matched, both masks known: mask IoU of det mask / track's last mask on the
                             predicted box (:mod:`~tracking_rl.tracking.association`); else -1
   3  ``HAS_MASK``           1 when ``MASK_IOU`` is a value, 0 when it is the -1 placeholder
   4  ``TRACK_AGE``          frames since the track started (- 0)
   5  ``TIME_SINCE_UPDATE``  frames since the track was last updated: 1 for a track seen on the previous
                             frame, 2, 3, ... while it coasts (- 0)
   6  ``HIT_STREAK``         consecutive updated frames up to the last update (- 0)
   7  ``HITS``               updated frames in the track's life (- 0)
   8  ``UNCERTAINTY``        Kalman position uncertainty of the prediction, in box sizes (- 0)
   9  ``BORDER_DIST``        ``min(x1, y1, W - x2, H - y2) / min(W, H)`` of the ref box: 0 touching the image
                             border, negative when partly outside
  10  ``CROWDING``           number of *other* detections whose IoU with the ref box exceeds ``CROWD_IOU``
  11  ``BOX_SIZE``           ``sqrt(w h / (W H))`` of the ref box
  12  ``IS_TENTATIVE``       one-hot of the track's state (all 0 for an unmatched detection)
  13  ``IS_TRACKED``
  14  ``IS_LOST``
  15  ``STAGE``              matched: association stage (1 = first / only stage, 2 = ByteTrack low-score
                             stage, 3 = tentative tracks); 0 otherwise
====  =====================  ==================================================================================

The helpers below work on numpy float64 arrays (the tracker's per-frame form). The tracker builds the columns of every track (:data:`TRACK_COLUMNS`,
:func:`track_rows`) and of every detection (:data:`DETECTION_COLUMNS`, :func:`detection_rows`) once per
frame; a decision's row is its track's row plus its detection's row (the two sets of columns are disjoint),
then the columns of the pair or of the lone object (``BOX_IOU``, ``STAGE``, ...) and :func:`set_defaults`.
"""

from __future__ import annotations

import numpy as np

from tracking_rl.tracking.association import box_iou
from tracking_rl.tracking.state import TrackState

FEATURE_NAMES = ("DET_SCORE", "BOX_IOU", "MASK_IOU", "HAS_MASK", "TRACK_AGE", "TIME_SINCE_UPDATE",
                 "HIT_STREAK", "HITS", "UNCERTAINTY", "BORDER_DIST", "CROWDING", "BOX_SIZE", "IS_TENTATIVE",
                 "IS_TRACKED", "IS_LOST", "STAGE")
(DET_SCORE, BOX_IOU, MASK_IOU, HAS_MASK, TRACK_AGE, TIME_SINCE_UPDATE, HIT_STREAK, HITS, UNCERTAINTY,
 BORDER_DIST, CROWDING, BOX_SIZE, IS_TENTATIVE, IS_TRACKED, IS_LOST, STAGE) = range(len(FEATURE_NAMES))
NUM_FEATURES = len(FEATURE_NAMES)
DEFAULTS = {MASK_IOU: -1.0}
CROWD_IOU = 0.1
#: columns that belong to the track (:func:`track_rows`) and to the detection (:func:`detection_rows`)
TRACK_COLUMNS = (TRACK_AGE, TIME_SINCE_UPDATE, HIT_STREAK, HITS, UNCERTAINTY, IS_TENTATIVE, IS_TRACKED, IS_LOST)
DETECTION_COLUMNS = (DET_SCORE, BORDER_DIST, CROWDING, BOX_SIZE)
#: the one-hot column of each :class:`TrackState` value (``_STATE_COLUMN[state]``)
_STATE_COLUMN = np.full(max(TrackState) + 1, NUM_FEATURES, np.int64)   # REMOVED: an invalid column
_STATE_COLUMN[[TrackState.TENTATIVE, TrackState.TRACKED, TrackState.LOST]] = IS_TENTATIVE, IS_TRACKED, IS_LOST
_DEFAULT_COLUMNS, _DEFAULT_VALUES = np.array(list(DEFAULTS)), np.array(list(DEFAULTS.values()))


def set_defaults(rows: np.ndarray) -> np.ndarray:
    """Write :data:`DEFAULTS` into ``rows [n, NUM_FEATURES]`` (in place; returned for chaining)."""
    rows[:, _DEFAULT_COLUMNS] = _DEFAULT_VALUES
    return rows


def track_rows(age, time_since_update, hit_streak, hits, uncertainty, state) -> np.ndarray:
    """``[T, NUM_FEATURES]``: each track's :data:`TRACK_COLUMNS` (``state``: :class:`TrackState` values of
    live tracks), 0 elsewhere."""
    out = np.zeros((len(state), NUM_FEATURES))
    out[:, TRACK_AGE] = age
    out[:, TIME_SINCE_UPDATE] = time_since_update
    out[:, HIT_STREAK] = hit_streak
    out[:, HITS] = hits
    out[:, UNCERTAINTY] = uncertainty
    out[np.arange(len(state)), _STATE_COLUMN[state]] = 1.0
    return out


def detection_rows(boxes: np.ndarray, scores: np.ndarray, width: float, height: float,
                   det_iou: np.ndarray | None = None) -> np.ndarray:
    """``[N, NUM_FEATURES]``: each detection's :data:`DETECTION_COLUMNS`, 0 elsewhere (``det_iou``: the
    detections' IoU with each other, ``[N, N]``, if already computed)."""
    out = np.zeros((len(scores), NUM_FEATURES))
    out[:, DET_SCORE] = scores
    out[:, BORDER_DIST] = border_distance(boxes, width, height)
    out[:, CROWDING] = detection_crowding(boxes, iou=det_iou)
    out[:, BOX_SIZE] = box_size(boxes, width, height)
    return out


def border_distance(boxes: np.ndarray, width: float, height: float) -> np.ndarray:
    """``[N]``: ``min(x1, y1, W - x2, H - y2) / min(W, H)`` (negative for a box partly outside)."""
    boxes = np.asarray(boxes, dtype=np.float64)
    d = np.minimum(np.minimum(boxes[:, 0], boxes[:, 1]), np.minimum(width - boxes[:, 2], height - boxes[:, 3]))
    return d / min(width, height)


def box_size(boxes: np.ndarray, width: float, height: float) -> np.ndarray:
    """``[N]``: ``sqrt(w h / (W H))``."""
    boxes = np.asarray(boxes, dtype=np.float64)
    wh = np.maximum(boxes[:, 2:] - boxes[:, :2], 0)
    return np.sqrt(wh[:, 0] * wh[:, 1] / (width * height))


def crowding(iou_with_detections: np.ndarray, threshold: float = CROWD_IOU) -> np.ndarray:
    """``[N]`` count of detections with IoU > ``threshold`` per row of ``iou [N, D]``."""
    return (np.asarray(iou_with_detections) > threshold).sum(-1).astype(np.float64)


def detection_crowding(det_boxes: np.ndarray, threshold: float = CROWD_IOU,
                       iou: np.ndarray | None = None) -> np.ndarray:
    """``[N]``: for each detection, the number of *other* detections with IoU > ``threshold`` (``iou``:
    their IoU with each other, ``[N, N]``, if already computed)."""
    if iou is None:
        iou = box_iou(np.asarray(det_boxes, dtype=np.float64), np.asarray(det_boxes, dtype=np.float64))
    over = iou > threshold
    return (over.sum(-1) - over.diagonal()).astype(np.float64)   # not counting itself
