"""Ignored regions: how much of a box lies inside them, and which predictions to drop because of them.

The rule (VisDrone2019-MOT toolkit, ``eval/dropObjects.m``): a prediction is dropped when the part of its
area inside the ignored regions of **the same frame** is at least half of its area,

    area(box ∩ (R_1 ∪ ... ∪ R_K)) / area(box) >= 0.5,

the regions taken as a union (overlapping regions are not counted twice, as the toolkit paints them into one
mask). The toolkit rasterises boxes and regions onto the integer pixel grid (coordinates rounded, clipped to
the image); here the areas are exact, in continuous pixel coordinates, so results can differ from the
toolkit's for boxes within about a pixel of the threshold. A zero-area box counts as inside when its centre
lies in (or on the border of) a region.
"""

from __future__ import annotations

import numpy as np

from tracking_rl.data.tracks import Tracks

DROP_THRESHOLD = 0.5
"""Fraction of a prediction's area inside ignored regions from which it is dropped (``>=``)."""


def covered_fraction(boxes_xywh, regions_xywh) -> np.ndarray:
    """Fraction of each box's area inside the union of the regions, float64 ``[N]`` in ``[0, 1]``.

    ``boxes_xywh`` ``[N, 4]`` and ``regions_xywh`` ``[K, 4]`` are ``(left, top, width, height)`` in pixels.
    Exact area of the union via coordinate compression (fine for the few regions a frame has).
    """
    boxes = np.asarray(boxes_xywh, dtype=np.float64).reshape(-1, 4)
    regions = np.asarray(regions_xywh, dtype=np.float64).reshape(-1, 4)
    out = np.zeros(len(boxes))
    if not len(regions):
        return out
    r0, r1 = regions[:, :2], regions[:, :2] + regions[:, 2:]
    for i, (x, y, w, h) in enumerate(boxes):
        b0, b1 = np.array([x, y]), np.array([x + w, y + h])
        if w <= 0 or h <= 0:  # degenerate: inside if the centre is
            c = (b0 + b1) / 2
            out[i] = float(np.any(np.all((r0 <= c) & (c <= r1), axis=1)))
            continue
        lo, hi = np.clip(r0, b0, b1), np.clip(r1, b0, b1)
        keep = np.all(hi > lo, axis=1)
        if not keep.any():
            continue
        lo, hi = lo[keep], hi[keep]
        xs = np.unique(np.concatenate([lo[:, 0], hi[:, 0]]))
        ys = np.unique(np.concatenate([lo[:, 1], hi[:, 1]]))
        cx, cy = (xs[:-1] + xs[1:]) / 2, (ys[:-1] + ys[1:]) / 2
        inside = ((lo[:, 0, None, None] <= cx[None, :, None]) & (cx[None, :, None] < hi[:, 0, None, None])
                  & (lo[:, 1, None, None] <= cy[None, None, :]) & (cy[None, None, :] < hi[:, 1, None, None]))
        cell = np.diff(xs)[:, None] * np.diff(ys)[None, :]
        out[i] = min(1.0, float((cell * inside.any(axis=0)).sum()) / (w * h))
    return out


def in_regions(predictions: Tracks, regions: Tracks, threshold: float = DROP_THRESHOLD) -> np.ndarray:
    """Boolean ``[N]``: prediction ``i`` has ``covered_fraction >= threshold`` w.r.t. its own frame's regions.

    ``regions`` is a :class:`Tracks` of ignored regions (only ``frame`` and ``xywh`` are used); a frame
    without regions flags nothing.
    """
    flags = np.zeros(len(predictions), dtype=bool)
    for frame in np.intersect1d(predictions.frames, regions.frames):
        rows = np.flatnonzero(predictions.frame == frame)
        frac = covered_fraction(predictions.xywh[rows], regions.xywh[regions.frame == frame])
        flags[rows] = frac >= threshold
    return flags
