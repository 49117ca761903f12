"""Box format conversions on numpy arrays of any leading shape ``[..., 4]``.

* ``xyxy``: ``(x1, y1, x2, y2)`` = left, top, right, bottom in pixels (the tracker's input/output format);
* ``xywh``: ``(left, top, width, height)`` (MOTChallenge files, :class:`~tracking_rl.data.tracks.Tracks`);
* ``cxcywh``: ``(centre x, centre y, width, height)`` (the Kalman measurement).
"""

from __future__ import annotations

import numpy as np


def xyxy_to_cxcywh(boxes: np.ndarray) -> np.ndarray:
    lo, hi = boxes[..., :2], boxes[..., 2:]
    return np.concatenate([(lo + hi) / 2, hi - lo], -1)


def cxcywh_to_xyxy(boxes: np.ndarray) -> np.ndarray:
    centre, half = boxes[..., :2], boxes[..., 2:] / 2
    return np.concatenate([centre - half, centre + half], -1)


def xyxy_to_xywh(boxes: np.ndarray) -> np.ndarray:
    return np.concatenate([boxes[..., :2], boxes[..., 2:] - boxes[..., :2]], -1)


def xywh_to_xyxy(boxes: np.ndarray) -> np.ndarray:
    return np.concatenate([boxes[..., :2], boxes[..., :2] + boxes[..., 2:]], -1)
