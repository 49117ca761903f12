"""Training targets and loss of ``NanoDetSeg`` (anchor-free assignment, YOLOX-style objectness, YOLACT masks).

Assignment (``assign_cells``): a grid cell is a positive for ground-truth box ``g`` when its centre lies inside
``g`` and within ``radius`` strides of ``g``'s centre on both axes (FCOS's centre sampling); a box that no cell
centre falls into (a small or thin one) gets the cell containing its centre. A cell claimed by several boxes goes
to the smallest one.

Loss (``detection_loss``), with ``P`` positives:

* boxes: ``box_gain * mean_P (1 - GIoU(pred, gt))``;
* objectness: ``sum_cells BCE(obj, t) / P`` with ``t = IoU(pred, gt)`` (detached) at positives, 0 elsewhere, so
  the score ranks boxes by their quality (as YOLOv5 / YOLOX / VarifocalNet do);
* classes: ``mean_P BCE(cls, one-hot)`` (a no-op channel with one class, kept for the multi-class case);
* masks: at positives (at most ``max_mask`` a batch, the first ones), the mask logit ``coef . protos`` over the
  prototype map against the gt mask's coverage of each prototype cell (2x2 average), BCE summed over the cells
  inside the gt box over the box's cell count, averaged (YOLACT / YOLOv8-seg crop the loss to the box the same
  way). Inference samples the same map on the box grid by RoIAlign.
"""
from __future__ import annotations

import torch
import torch.nn.functional as F
from torchvision.ops import box_iou, generalized_box_iou_loss

from tracking_rl.perception.nano import PROTO_STRIDE, STRIDE, NanoDetSeg, cell_centres, decode_boxes


def assign_cells(gt_boxes: torch.Tensor, gt_valid: torch.Tensor, grid_hw: tuple[int, int], *,
                 stride: int = STRIDE, radius: float = 2.5) -> torch.Tensor:
    """``gt_boxes [B, G, 4]`` xyxy px, ``gt_valid [B, G]`` -> the assigned box index per cell ``[B, N]`` (-1: none)."""
    gh, gw = grid_hw
    b, g = gt_valid.shape
    dev = gt_boxes.device
    c = cell_centres(gh, gw, stride, dev)  # [N, 2]
    if g == 0:
        return torch.full((b, gh * gw), -1, dtype=torch.long, device=dev)
    x1, y1, x2, y2 = (gt_boxes[..., i][:, None, :] for i in range(4))  # [B, 1, G]
    cx, cy = c[None, :, 0, None], c[None, :, 1, None]  # [1, N, 1]
    inside = (cx > x1) & (cx < x2) & (cy > y1) & (cy < y2)
    gx, gy = (x1 + x2) / 2, (y1 + y2) / 2
    near = ((cx - gx).abs() < radius * stride) & ((cy - gy).abs() < radius * stride)
    pos = inside & near & gt_valid[:, None, :]  # [B, N, G]
    # a box without any cell centre inside: the cell holding its centre
    col = (gx / stride).floor().clamp(0, gw - 1).long()
    row = (gy / stride).floor().clamp(0, gh - 1).long()
    centre_cell = (row * gw + col).squeeze(1)  # [B, G]
    lonely = gt_valid & ~pos.any(1)
    if lonely.any():
        bi, gi = lonely.nonzero(as_tuple=True)
        pos[bi, centre_cell[bi, gi], gi] = True
    area = ((gt_boxes[..., 2] - gt_boxes[..., 0]) * (gt_boxes[..., 3] - gt_boxes[..., 1]))[:, None, :]
    area = torch.where(pos, area.expand_as(pos), torch.full_like(pos, float("inf"), dtype=area.dtype))
    best = area.argmin(-1)  # [B, N]
    return torch.where(pos.any(-1), best, torch.full_like(best, -1))


def pad_targets(targets: list[dict], device=None) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Per-image label dicts -> ``boxes [B, G, 4]``, ``labels [B, G]``, ``valid [B, G]`` (G = most boxes)."""
    g = max([len(t["boxes"]) for t in targets] + [0])
    b = len(targets)
    boxes = torch.zeros(b, g, 4, device=device)
    labels = torch.zeros(b, g, dtype=torch.long, device=device)
    valid = torch.zeros(b, g, dtype=torch.bool, device=device)
    for i, t in enumerate(targets):
        n = len(t["boxes"])
        boxes[i, :n], labels[i, :n], valid[i, :n] = t["boxes"], t["labels"], True
    return boxes, labels, valid


def detection_loss(model: NanoDetSeg, head: torch.Tensor, protos: torch.Tensor, targets: list[dict], *,
                   box_gain: float, mask_gain: float, radius: float,
                   max_mask: int = 1024) -> tuple[torch.Tensor, dict[str, float]]:
    """The total loss and its parts (module doc). ``targets``: per-image dicts with ``boxes``, ``labels`` and
    ``masks`` ``bool [n, H, W]`` at the network input's resolution (``PerceptionDataset`` labels)."""
    b, _, gh, gw = head.shape
    dev = head.device
    obj, cls, dist, coef = model.split(head)
    gt_boxes, gt_labels, gt_valid = pad_targets(targets, dev)
    assigned = assign_cells(gt_boxes, gt_valid, (gh, gw), radius=radius)  # [B, N]
    pos = assigned >= 0
    bi, ci = pos.nonzero(as_tuple=True)
    gi = assigned[bi, ci]
    n_pos = max(int(bi.numel()), 1)
    obj_t = torch.zeros_like(obj)
    parts = {}
    if bi.numel():
        centres = cell_centres(gh, gw, STRIDE, dev)[ci]
        pred = decode_boxes(dist[bi, ci], centres)
        gt = gt_boxes[bi, gi]
        l_box = generalized_box_iou_loss(pred, gt, reduction="mean")
        with torch.no_grad():
            iou = box_iou(pred, gt).diagonal().clamp(0, 1)
        obj_t[bi, ci] = iou
        onehot = F.one_hot(gt_labels[bi, gi], model.num_classes).to(cls.dtype)
        l_cls = F.binary_cross_entropy_with_logits(cls[bi, ci], onehot)
        # masks (YOLOv8-seg's form): logits over the whole prototype map, BCE inside the gt box / box area
        sel = torch.arange(bi.numel(), device=dev)[:max_mask]
        mb, mc, mg = bi[sel], ci[sel], gi[sel]
        ph, pw = protos.shape[-2:]
        flat_p, cm = protos.flatten(2), coef[mb, mc]
        # one matmul per image (positives come sorted by image): gathering the maps per positive costs far more
        counts = torch.bincount(mb, minlength=b).tolist()
        logits = torch.cat([c @ flat_p[i] for i, c in enumerate(cm.split(counts)) if counts[i]]).view(-1, ph, pw)
        offsets = torch.tensor([0] + [len(t["boxes"]) for t in targets], device=dev).cumsum(0)
        all_masks = torch.cat([t["masks"] for t in targets]).to(dev, torch.float32).unsqueeze(1)  # [M, 1, H, W]
        soft = F.adaptive_avg_pool2d(all_masks, (ph, pw))[:, 0]  # the share of each prototype cell covered
        mask_t = soft[offsets[mb] + mg]
        gb = gt_boxes[mb, mg] / PROTO_STRIDE  # the box in prototype cells
        xs = torch.arange(pw, device=dev).add(0.5)
        ys = torch.arange(ph, device=dev).add(0.5)
        inside = ((xs[None, None, :] > gb[:, 0, None, None]) & (xs[None, None, :] < gb[:, 2, None, None])
                  & (ys[None, :, None] > gb[:, 1, None, None]) & (ys[None, :, None] < gb[:, 3, None, None]))
        bce = F.binary_cross_entropy_with_logits(logits, mask_t, reduction="none")
        area = inside.flatten(1).sum(1).clamp(min=1)
        l_mask = ((bce * inside).flatten(1).sum(1) / area).mean()
        parts["iou"] = float(iou.mean())
    else:
        l_box = l_cls = l_mask = head.sum() * 0.0
    l_obj = F.binary_cross_entropy_with_logits(obj, obj_t, reduction="sum") / n_pos
    loss = box_gain * l_box + l_obj + l_cls + mask_gain * l_mask
    parts.update(box=l_box.item(), obj=l_obj.item(), cls=l_cls.item(), mask=l_mask.item(), positives=float(bi.numel()))
    return loss, parts
