"""Association primitives: box IoU, mask IoU and thresholded linear assignment, on numpy arrays.

Everything here is numpy (float64 boxes, int64 indices), the tracker's per-frame form: at a few to a few
hundred boxes a numpy op costs ~1 us where a CPU torch op costs ~5-10 us.

Boxes are ``xyxy`` (``x1, y1, x2, y2`` pixels), ``[N, 4]``. IoU is pure geometry, so boxes partly (or
wholly) outside the image need no clipping; a box of zero or negative extent has zero area and IoU 0 with
everything (itself included).

Masks: the representation of :class:`~tracking_rl.transforms.segment.SegmentTransform`. Each object's
mask is a bool (or ``>= 0.5`` float) ``[M, M]`` grid spanning *its own box*: cell ``(i, j)`` covers rows
``y1 + [i, i + 1] h / M`` and columns ``x1 + [j, j + 1] w / M``. Because the mask travels with its box, a
track can keep its last mask and pair it with its *predicted* box (motion compensated for free). Mask IoU of
two objects is computed by sampling both masks at the centres of a ``G x G`` grid over the union of their
boxes (nearest cell, zero outside a box) and counting, so it is exact up to that grid's resolution. Pixels
outside either box are background, so two objects with disjoint boxes have mask IoU 0 and
:func:`mask_iou` only evaluates pairs whose boxes overlap.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment

MASK_IOU_RESOLUTION = 32
_TINY = np.finfo(np.float64).tiny
#: above this many pairs, :func:`box_iou` finishes only the pairs that overlap in x
SPARSE_IOU_PAIRS = 1024


def box_iou(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Pairwise IoU ``[N, M]`` (float64) of xyxy boxes ``a [N, 4]`` and ``b [M, 4]`` (float64 arrays;
    ``[N, 0]`` etc. when empty).

    Past :data:`SPARSE_IOU_PAIRS` pairs, the y extent, areas and ratio are computed only for the pairs whose
    x extents overlap (in a tracking frame, a few per box), the rest being 0 anyway; both paths do the same
    arithmetic per pair, so they give the same values."""
    out = np.zeros((a.shape[0], b.shape[0]))
    if out.size == 0:
        return out
    iw = np.minimum(a[:, 2:3], b[:, 2]) - np.maximum(a[:, 0:1], b[:, 0])      # [N, M] x overlap
    area_a = np.maximum(a[:, 2] - a[:, 0], 0) * np.maximum(a[:, 3] - a[:, 1], 0)
    area_b = np.maximum(b[:, 2] - b[:, 0], 0) * np.maximum(b[:, 3] - b[:, 1], 0)
    if out.size <= SPARSE_IOU_PAIRS:
        ih = np.minimum(a[:, 3:4], b[:, 3]) - np.maximum(a[:, 1:2], b[:, 1])
        inter = np.maximum(iw, 0, out=iw)
        inter *= np.maximum(ih, 0, out=ih)
        union = area_a[:, None] + area_b - inter
        return np.divide(inter, np.maximum(union, _TINY, out=union), out=out)  # union 0 -> inter 0 -> IoU 0
    i, j = np.nonzero(iw > 0)
    ih = np.minimum(a[i, 3], b[j, 3]) - np.maximum(a[i, 1], b[j, 1])
    inter = iw[i, j] * np.maximum(ih, 0)
    union = area_a[i] + area_b[j] - inter
    out[i, j] = inter / np.maximum(union, _TINY)
    return out


def _sample_masks(boxes: np.ndarray, masks: np.ndarray, gx: np.ndarray, gy: np.ndarray) -> np.ndarray:
    """Values of ``masks [P, M, M]`` (box frame of ``boxes [P, 4]``) at grid points ``gx [P, G]``, ``gy``."""
    p = boxes.shape[0]
    mh, mw = masks.shape[-2:]
    w = boxes[:, 2] - boxes[:, 0]
    h = boxes[:, 3] - boxes[:, 1]
    ok = (w > 0) & (h > 0)
    sx = np.where(ok[:, None], (gx - boxes[:, :1]) / np.where(ok, w, 1.0)[:, None], -1.0)
    sy = np.where(ok[:, None], (gy - boxes[:, 1:2]) / np.where(ok, h, 1.0)[:, None], -1.0)
    inx = (sx >= 0) & (sx < 1)
    iny = (sy >= 0) & (sy < 1)
    ix = np.clip(np.floor(sx * mw), 0, mw - 1).astype(np.int64)
    iy = np.clip(np.floor(sy * mh), 0, mh - 1).astype(np.int64)
    rows = np.arange(p)[:, None, None]
    values = masks[rows, iy[:, :, None], ix[:, None, :]]                    # [P, G, G]
    return values & iny[:, :, None] & inx[:, None, :]


def _as_bool_masks(masks) -> np.ndarray:
    masks = np.asarray(masks)
    return masks if masks.dtype == bool else masks >= 0.5


def paired_mask_iou(boxes_a: np.ndarray, masks_a: np.ndarray, boxes_b: np.ndarray, masks_b: np.ndarray,
                    resolution: int = MASK_IOU_RESOLUTION) -> np.ndarray:
    """Mask IoU ``[P]`` (float64) of row ``k`` of ``a`` with row ``k`` of ``b``; box-frame masks ``[P, M, M]``
    (``M`` may differ between ``a`` and ``b``), sampled on a ``resolution^2`` grid over each union box."""
    boxes_a, boxes_b = np.asarray(boxes_a, np.float64), np.asarray(boxes_b, np.float64)
    if boxes_a.shape[0] != boxes_b.shape[0]:
        raise ValueError(f"paired_mask_iou: {boxes_a.shape[0]} boxes in a but {boxes_b.shape[0]} in b")
    if boxes_a.shape[0] == 0:
        return np.zeros(0)
    masks_a, masks_b = _as_bool_masks(masks_a), _as_bool_masks(masks_b)
    lo = np.minimum(boxes_a[:, :2], boxes_b[:, :2])
    hi = np.maximum(boxes_a[:, 2:], boxes_b[:, 2:])
    t = (np.arange(resolution, dtype=np.float64) + 0.5) / resolution
    gx = lo[:, :1] + t[None] * (hi[:, :1] - lo[:, :1])
    gy = lo[:, 1:] + t[None] * (hi[:, 1:] - lo[:, 1:])
    va = _sample_masks(boxes_a, masks_a, gx, gy)
    vb = _sample_masks(boxes_b, masks_b, gx, gy)
    inter = (va & vb).sum((1, 2)).astype(np.float64)
    union = (va | vb).sum((1, 2)).astype(np.float64)
    return np.where(union > 0, inter / np.maximum(union, 1.0), 0.0)


def mask_iou(boxes_a: np.ndarray, masks_a: np.ndarray, boxes_b: np.ndarray, masks_b: np.ndarray,
             resolution: int = MASK_IOU_RESOLUTION) -> np.ndarray:
    """Pairwise mask IoU ``[N, M]`` (float64); only pairs whose boxes overlap are evaluated (others are 0)."""
    boxes_a, boxes_b = np.asarray(boxes_a, np.float64), np.asarray(boxes_b, np.float64)
    overlap = box_iou(boxes_a, boxes_b) > 0
    out = np.zeros(overlap.shape)
    i, j = np.nonzero(overlap)
    if i.size:
        out[i, j] = paired_mask_iou(boxes_a[i], np.asarray(masks_a)[i], boxes_b[j], np.asarray(masks_b)[j],
                                    resolution)
    return out


def assign(allowed: np.ndarray, cost: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The matching of :func:`linear_assignment` as ``(rows, cols)`` int64 arrays sorted by row, given the
    admissible pairs ``allowed`` (bool ``[N, M]``) and ``cost`` (float ``[N, M]``, finite where allowed);
    no checks (the tracker's inner call).

    The matching splits over the connected components of the admissible (row, column) graph. A row whose
    only admissible column is admissible for no other row is a component of its own: matched as is (in a
    tracking frame, most are). ``scipy.optimize.linear_sum_assignment`` only sees the rest, with the
    inadmissible pairs at a prohibitive cost.
    """
    if allowed.size == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    row_count, col_count = allowed.sum(1), allowed.sum(0)
    first = allowed.argmax(1)
    alone = (row_count == 1) & (col_count[first] == 1)
    rows = np.flatnonzero(alone)
    cols = first[rows]
    rest_rows = np.flatnonzero(row_count > alone)                  # admissible pairs, not alone
    if rest_rows.size == 0:
        return rows, cols
    taken = np.zeros(allowed.shape[1], bool)
    taken[cols] = True
    rest_cols = np.flatnonzero((col_count > 0) & ~taken)
    sub_allowed, sub_cost = allowed[rest_rows][:, rest_cols], cost[rest_rows][:, rest_cols]
    big = (2 * np.abs(sub_cost[sub_allowed]).max() + 1.0) * (min(sub_cost.shape) + 1)  # > any cost gap
    r, k = linear_sum_assignment(np.where(sub_allowed, sub_cost, big))
    keep = sub_allowed[r, k]
    rows = np.concatenate([rows, rest_rows[r[keep]]])
    cols = np.concatenate([cols, rest_cols[k[keep]]])
    order = np.argsort(rows)
    return rows[order], cols[order]


def linear_assignment(cost, threshold: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Minimum-cost matching of rows to columns with no pair costing more than ``threshold``.

    ``cost`` ``[N, M]`` (float array; ``+inf`` = forbidden, NaN is an error). Pairs above ``threshold``
    are replaced by a prohibitive constant before ``scipy.optimize.linear_sum_assignment`` and dropped from
    its result, so the matching maximises the number of admissible pairs, then minimises their total cost.
    The solver only sees the parts of the problem where rows compete for columns (see :func:`assign`).

    Returns int64 arrays ``(matches [K, 2] (row, col), unmatched_rows [N-K], unmatched_cols [M-K])``, each
    sorted by row / index.
    """
    c = np.asarray(cost, dtype=np.float64)
    if c.ndim != 2:
        raise ValueError(f"linear_assignment: cost must be a 2-D matrix, got shape {c.shape}")
    if np.isnan(c).any():
        raise ValueError("linear_assignment: cost holds NaN")
    n, m = c.shape
    if n == 0 or m == 0:
        return np.zeros((0, 2), np.int64), np.arange(n), np.arange(m)
    rows, cols = assign(c <= threshold, c)
    free_rows, free_cols = np.ones(n, bool), np.ones(m, bool)
    free_rows[rows] = False
    free_cols[cols] = False
    return np.stack([rows, cols], axis=1), np.flatnonzero(free_rows), np.flatnonzero(free_cols)
