"""Synthetic detector output for the tracker benchmark: boxes moving in an image, with a detector's noise."""
from __future__ import annotations

import torch


def synthetic_detections(num_targets: int, frames: int, width: int = 1920, height: int = 1080, seed: int = 0,
                         miss: float = 0.1, clutter: float = 0.05, jitter: float = 1.0):
    """Per-frame ``(boxes_xyxy, scores)`` (float64 tensors, rows in random order) of ``num_targets`` boxes
    (20-60 px) moving at constant velocity (up to 4 px/frame, bouncing off the image border), with a
    detector's noise: centre jitter of ``jitter`` px and size jitter of 2 % (std), each target missed with
    probability ``miss`` per frame, scores 0.35-1 (so some go to ByteTrack's low-score stage), and on
    average ``clutter * num_targets`` false positives per frame (random boxes, scores 0.1-0.7). Every
    decision kind occurs: matched pairs, coasting tracks, new and rejected detections."""
    g = torch.Generator().manual_seed(seed)

    def rand(*shape):
        return torch.rand(*shape, generator=g, dtype=torch.float64)

    extent = torch.tensor([width, height], dtype=torch.float64)
    size = 20 + 40 * rand(num_targets, 2)
    span = extent - size                                           # centre range: size / 2 .. extent - size / 2
    start = rand(num_targets, 2) * span
    vel = (rand(num_targets, 2) - 0.5) * 8
    out = []
    for k in range(frames):
        u = (start + vel * k) % (2 * span)
        centre = size / 2 + torch.where(u > span, 2 * span - u, u)  # reflected at the borders
        centre = centre + jitter * torch.randn(num_targets, 2, generator=g, dtype=torch.float64)
        wh = size * (1 + 0.02 * torch.randn(num_targets, 2, generator=g, dtype=torch.float64))
        seen = rand(num_targets) >= miss
        boxes = torch.cat([centre - wh / 2, centre + wh / 2], -1)[seen]
        scores = 0.35 + 0.65 * rand(int(seen.sum()))
        n_false = int(torch.poisson(torch.tensor(clutter * num_targets, dtype=torch.float64), generator=g))
        if n_false:
            xy, fwh = rand(n_false, 2) * (extent - 60), 20 + 40 * rand(n_false, 2)
            boxes = torch.cat([boxes, torch.cat([xy, xy + fwh], -1)])
            scores = torch.cat([scores, 0.1 + 0.6 * rand(n_false)])
        order = torch.randperm(boxes.shape[0], generator=g)
        out.append((boxes[order], scores[order]))
    return out
