"""Box format conversions (torch tensors or numpy arrays, any leading shape ``[..., 4]``; the result is of
the input's kind).

* ``xyxy``: ``(x1, y1, x2, y2)`` = left, top, right, bottom in pixels (the tracker's input/output format);
* ``xywh``: ``(left, top, width, height)`` (MOTChallenge files, :class:`~tracking_rl.data.tracks.Tracks`);
* ``cxcywh``: ``(centre x, centre y, width, height)`` (the Kalman measurement).
"""

from __future__ import annotations

import numpy as np
import torch


def _cat(parts, like):
    return torch.cat(parts, -1) if isinstance(like, torch.Tensor) else np.concatenate(parts, -1)


def xyxy_to_cxcywh(boxes):
    lo, hi = boxes[..., :2], boxes[..., 2:]
    return _cat([(lo + hi) / 2, hi - lo], boxes)


def cxcywh_to_xyxy(boxes):
    centre, half = boxes[..., :2], boxes[..., 2:] / 2
    return _cat([centre - half, centre + half], boxes)


def xyxy_to_xywh(boxes):
    return _cat([boxes[..., :2], boxes[..., 2:] - boxes[..., :2]], boxes)


def xywh_to_xyxy(boxes):
    return _cat([boxes[..., :2], boxes[..., :2] + boxes[..., 2:]], boxes)
