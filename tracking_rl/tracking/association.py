"""Association primitives: box IoU, mask IoU and thresholded linear assignment.

Boxes are ``xyxy`` (``x1, y1, x2, y2`` pixels), torch ``[N, 4]``; :func:`box_iou_np` and
:func:`linear_assignment_np` are the numpy float64 forms the tracker calls every frame. IoU is pure
geometry, so boxes partly (or wholly) outside the image need no clipping; a box of zero or negative extent
has zero area and IoU 0 with everything (itself included).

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
import torch
from scipy.optimize import linear_sum_assignment

MASK_IOU_RESOLUTION = 32


def box_area(boxes: torch.Tensor) -> torch.Tensor:
    """``[N]`` areas; negative extents count as 0."""
    return (boxes[:, 2] - boxes[:, 0]).clamp_min(0) * (boxes[:, 3] - boxes[:, 1]).clamp_min(0)


def box_iou(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Pairwise IoU ``[N, M]`` of xyxy boxes ``a [N, 4]`` and ``b [M, 4]`` (``[N, 0]`` etc. when empty)."""
    a = torch.as_tensor(a)
    b = torch.as_tensor(b, dtype=a.dtype, device=a.device)
    if a.shape[0] == 0 or b.shape[0] == 0:
        return torch.zeros(a.shape[0], b.shape[0], dtype=a.dtype, device=a.device)
    lt = torch.maximum(a[:, None, :2], b[None, :, :2])
    rb = torch.minimum(a[:, None, 2:], b[None, :, 2:])
    inter = (rb - lt).clamp_min(0).prod(-1)
    union = box_area(a)[:, None] + box_area(b)[None, :] - inter
    return torch.where(union > 0, inter / union.clamp_min(torch.finfo(a.dtype).tiny), torch.zeros_like(inter))


_TINY = np.finfo(np.float64).tiny
#: above this many pairs, :func:`box_iou_np` finishes only the pairs that overlap in x
SPARSE_IOU_PAIRS = 1024


def box_iou_np(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """:func:`box_iou` on numpy float arrays (the tracker's form): the same arithmetic, so the same values.

    Past :data:`SPARSE_IOU_PAIRS` pairs, the y extent, areas and ratio are computed only for the pairs whose
    x extents overlap (in a tracking frame, a few per box), the rest being 0 anyway."""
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


def _sample_masks(boxes, masks, gx, gy):
    """Values of ``masks [P, M, M]`` (box frame of ``boxes [P, 4]``) at grid points ``gx [P, G]``, ``gy``."""
    p = boxes.shape[0]
    mh, mw = masks.shape[-2:]
    w = boxes[:, 2] - boxes[:, 0]
    h = boxes[:, 3] - boxes[:, 1]
    ok = (w > 0) & (h > 0)
    sx = torch.where(ok[:, None], (gx - boxes[:, :1]) / torch.where(ok, w, 1)[:, None], -1.0)
    sy = torch.where(ok[:, None], (gy - boxes[:, 1:2]) / torch.where(ok, h, 1)[:, None], -1.0)
    inx = (sx >= 0) & (sx < 1)
    iny = (sy >= 0) & (sy < 1)
    ix = (sx * mw).floor().clamp(0, mw - 1).long()
    iy = (sy * mh).floor().clamp(0, mh - 1).long()
    rows = torch.arange(p, device=boxes.device)[:, None, None]
    values = masks[rows, iy[:, :, None], ix[:, None, :]]                    # [P, G, G]
    return values & iny[:, :, None] & inx[:, None, :]


def _as_bool_masks(masks: torch.Tensor) -> torch.Tensor:
    masks = torch.as_tensor(masks)
    return masks if masks.dtype == torch.bool else masks >= 0.5


def paired_mask_iou(boxes_a: torch.Tensor, masks_a: torch.Tensor, boxes_b: torch.Tensor,
                    masks_b: torch.Tensor, resolution: int = MASK_IOU_RESOLUTION) -> torch.Tensor:
    """Mask IoU ``[P]`` of row ``k`` of ``a`` with row ``k`` of ``b``; box-frame masks ``[P, M, M]``
    (``M`` may differ between ``a`` and ``b``), sampled on a ``resolution^2`` grid over each union box."""
    boxes_a = torch.as_tensor(boxes_a)
    boxes_b = torch.as_tensor(boxes_b, dtype=boxes_a.dtype, device=boxes_a.device)
    if boxes_a.shape[0] != boxes_b.shape[0]:
        raise ValueError(f"paired_mask_iou: {boxes_a.shape[0]} boxes in a but {boxes_b.shape[0]} in b")
    p = boxes_a.shape[0]
    if p == 0:
        return torch.zeros(0, dtype=boxes_a.dtype, device=boxes_a.device)
    masks_a, masks_b = _as_bool_masks(masks_a), _as_bool_masks(masks_b)
    lo = torch.minimum(boxes_a[:, :2], boxes_b[:, :2])
    hi = torch.maximum(boxes_a[:, 2:], boxes_b[:, 2:])
    t = (torch.arange(resolution, dtype=boxes_a.dtype, device=boxes_a.device) + 0.5) / resolution
    gx = lo[:, :1] + t[None] * (hi[:, :1] - lo[:, :1])
    gy = lo[:, 1:] + t[None] * (hi[:, 1:] - lo[:, 1:])
    va = _sample_masks(boxes_a, masks_a, gx, gy)
    vb = _sample_masks(boxes_b, masks_b, gx, gy)
    inter = (va & vb).sum((1, 2)).to(boxes_a.dtype)
    union = (va | vb).sum((1, 2)).to(boxes_a.dtype)
    return torch.where(union > 0, inter / union.clamp_min(1), torch.zeros_like(inter))


def mask_iou(boxes_a: torch.Tensor, masks_a: torch.Tensor, boxes_b: torch.Tensor, masks_b: torch.Tensor,
             resolution: int = MASK_IOU_RESOLUTION) -> torch.Tensor:
    """Pairwise mask IoU ``[N, M]``; only pairs whose boxes overlap are evaluated (others are 0)."""
    boxes_a = torch.as_tensor(boxes_a)
    overlap = box_iou(boxes_a, boxes_b) > 0
    out = torch.zeros(overlap.shape, dtype=boxes_a.dtype, device=boxes_a.device)
    i, j = overlap.nonzero(as_tuple=True)
    if i.numel():
        out[i, j] = paired_mask_iou(boxes_a[i], torch.as_tensor(masks_a)[i], torch.as_tensor(boxes_b)[j],
                                    torch.as_tensor(masks_b)[j], resolution)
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


def linear_assignment_np(cost: np.ndarray, threshold: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`linear_assignment` on a numpy ``cost [N, M]``, returning numpy int64 arrays."""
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


def linear_assignment(cost, threshold: float):
    """Minimum-cost matching of rows to columns with no pair costing more than ``threshold``.

    ``cost`` ``[N, M]`` (torch or numpy; ``+inf`` = forbidden, NaN is an error). Pairs above ``threshold``
    are replaced by a prohibitive constant before ``scipy.optimize.linear_sum_assignment`` and dropped from
    its result, so the matching maximises the number of admissible pairs, then minimises their total cost.
    The solver only sees the parts of the problem where rows compete for columns (see :func:`assign`).

    Returns ``(matches [K, 2] int64 (row, col), unmatched_rows [N-K] int64, unmatched_cols [M-K] int64)``
    as torch tensors on the cost's device (numpy input: CPU), each sorted by row / index.
    """
    device = cost.device if isinstance(cost, torch.Tensor) else torch.device("cpu")
    c = cost.detach().cpu().double().numpy() if isinstance(cost, torch.Tensor) else np.asarray(cost, float)
    out = linear_assignment_np(c, threshold)
    return tuple(torch.as_tensor(a, dtype=torch.int64, device=device) for a in out)
