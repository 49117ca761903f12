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
"""

from __future__ import annotations

import torch

from tracking_rl.tracking.association import box_iou

FEATURE_NAMES = ("DET_SCORE", "BOX_IOU", "MASK_IOU", "HAS_MASK", "TRACK_AGE", "TIME_SINCE_UPDATE",
                 "HIT_STREAK", "HITS", "UNCERTAINTY", "BORDER_DIST", "CROWDING", "BOX_SIZE", "IS_TENTATIVE",
                 "IS_TRACKED", "IS_LOST", "STAGE")
(DET_SCORE, BOX_IOU, MASK_IOU, HAS_MASK, TRACK_AGE, TIME_SINCE_UPDATE, HIT_STREAK, HITS, UNCERTAINTY,
 BORDER_DIST, CROWDING, BOX_SIZE, IS_TENTATIVE, IS_TRACKED, IS_LOST, STAGE) = range(len(FEATURE_NAMES))
NUM_FEATURES = len(FEATURE_NAMES)
DEFAULTS = {MASK_IOU: -1.0}
CROWD_IOU = 0.1


def border_distance(boxes: torch.Tensor, width: float, height: float) -> torch.Tensor:
    """``[N]``: ``min(x1, y1, W - x2, H - y2) / min(W, H)`` (negative for a box partly outside)."""
    d = torch.stack([boxes[:, 0], boxes[:, 1], width - boxes[:, 2], height - boxes[:, 3]], dim=-1)
    return d.amin(-1) / min(width, height)


def box_size(boxes: torch.Tensor, width: float, height: float) -> torch.Tensor:
    """``[N]``: ``sqrt(w h / (W H))``."""
    wh = (boxes[:, 2:] - boxes[:, :2]).clamp_min(0)
    return (wh[:, 0] * wh[:, 1] / (width * height)).sqrt()


def crowding(iou_with_detections: torch.Tensor, exclude: torch.Tensor | None = None,
             threshold: float = CROWD_IOU) -> torch.Tensor:
    """``[N]`` count of detections with IoU > ``threshold`` per row of ``iou [N, D]``, not counting column
    ``exclude[k]`` of row ``k`` (the row's own detection; ``-1`` = none)."""
    over = iou_with_detections > threshold
    if exclude is not None and over.shape[0]:
        own = exclude >= 0
        rows = torch.arange(over.shape[0], device=over.device)[own]
        over = over.clone()
        over[rows, exclude[own]] = False
    return over.sum(-1).to(iou_with_detections.dtype)


def assemble(n: int, columns: dict[int, torch.Tensor | float], dtype=torch.float64, device="cpu") -> torch.Tensor:
    """``[n, NUM_FEATURES]``: the given ``{column index: values [n] or scalar}``, :data:`DEFAULTS` (else 0)
    elsewhere."""
    out = torch.zeros(n, NUM_FEATURES, dtype=dtype, device=device)
    for col, value in DEFAULTS.items():
        out[:, col] = value
    for col, value in columns.items():
        out[:, col] = torch.as_tensor(value, dtype=dtype, device=device) if isinstance(value, torch.Tensor) \
            else float(value)
    return out


def detection_crowding(det_boxes: torch.Tensor, threshold: float = CROWD_IOU) -> torch.Tensor:
    """``[N]``: for each detection, the number of *other* detections with IoU > ``threshold``."""
    iou = box_iou(det_boxes, det_boxes)
    return crowding(iou, torch.arange(det_boxes.shape[0], device=det_boxes.device), threshold)
