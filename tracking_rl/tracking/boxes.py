"""Box format conversions (torch, any leading shape ``[..., 4]``).

* ``xyxy``: ``(x1, y1, x2, y2)`` = left, top, right, bottom in pixels (the tracker's input/output format);
* ``xywh``: ``(left, top, width, height)`` (MOTChallenge files, :class:`~tracking_rl.data.tracks.Tracks`);
* ``cxcywh``: ``(centre x, centre y, width, height)`` (the Kalman measurement).
"""

from __future__ import annotations

import torch


def xyxy_to_cxcywh(boxes: torch.Tensor) -> torch.Tensor:
    x1, y1, x2, y2 = boxes.unbind(-1)
    return torch.stack([(x1 + x2) / 2, (y1 + y2) / 2, x2 - x1, y2 - y1], dim=-1)


def cxcywh_to_xyxy(boxes: torch.Tensor) -> torch.Tensor:
    cx, cy, w, h = boxes.unbind(-1)
    return torch.stack([cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2], dim=-1)


def xyxy_to_xywh(boxes: torch.Tensor) -> torch.Tensor:
    return torch.cat([boxes[..., :2], boxes[..., 2:] - boxes[..., :2]], dim=-1)


def xywh_to_xyxy(boxes: torch.Tensor) -> torch.Tensor:
    return torch.cat([boxes[..., :2], boxes[..., :2] + boxes[..., 2:]], dim=-1)
