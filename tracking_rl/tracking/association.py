"""Association primitives: box IoU, mask IoU and thresholded linear assignment.

Boxes are ``xyxy`` (``x1, y1, x2, y2`` pixels), torch ``[N, 4]``. IoU is pure geometry, so boxes partly
(or wholly) outside the image need no clipping; a box of zero or negative extent has zero area and IoU 0
with everything (itself included).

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


def linear_assignment(cost, threshold: float):
    """Minimum-cost matching of rows to columns with no pair costing more than ``threshold``.

    ``cost`` ``[N, M]`` (torch or numpy; ``+inf`` = forbidden, NaN is an error). Pairs above ``threshold``
    are replaced by a prohibitive constant before ``scipy.optimize.linear_sum_assignment`` and dropped from
    its result, so the matching maximises the number of admissible pairs, then minimises their total cost.

    Returns ``(matches [K, 2] int64 (row, col), unmatched_rows [N-K] int64, unmatched_cols [M-K] int64)``
    as torch tensors on the cost's device (numpy input: CPU), each sorted by row / index.
    """
    device = cost.device if isinstance(cost, torch.Tensor) else torch.device("cpu")
    c = cost.detach().cpu().double().numpy() if isinstance(cost, torch.Tensor) else np.asarray(cost, float)
    if c.ndim != 2:
        raise ValueError(f"linear_assignment: cost must be a 2-D matrix, got shape {c.shape}")
    if np.isnan(c).any():
        raise ValueError("linear_assignment: cost holds NaN")
    n, m = c.shape
    allowed = c <= threshold
    if not allowed.any():
        matches = np.zeros((0, 2), np.int64)
    else:
        finite = c[allowed]
        big = (np.abs(finite).max() + abs(float(threshold)) + 1.0) * (min(n, m) + 1)
        rows, cols = linear_sum_assignment(np.where(allowed, c, big))
        keep = allowed[rows, cols]
        matches = np.stack([rows[keep], cols[keep]], axis=1).astype(np.int64)
    un_rows = np.setdiff1d(np.arange(n), matches[:, 0])
    un_cols = np.setdiff1d(np.arange(m), matches[:, 1])
    as_t = lambda a: torch.as_tensor(a, dtype=torch.int64, device=device)  # noqa: E731
    return as_t(matches.reshape(-1, 2)), as_t(un_rows), as_t(un_cols)
