"""Held-out figures of a perception predictor (``tracking_rl.perception.predictor``) on labelled frames.

Pure functions; ``perception_metrics`` runs a predictor over a ``PerceptionDataset`` and returns

* the COCO box figures ``map_50`` (AP at IoU 0.5) and ``map_50_95`` (AP averaged over IoU 0.50:0.05:0.95), from
  ``torchmetrics.detection.MeanAveragePrecision`` with the ``faster_coco_eval`` backend (101-point interpolated
  precision, at most 100 detections per image, areas "all"), and when the predictor segments the same for the
  pasted masks (``segm_map_50`` / ``segm_map_50_95``, masks ``paste_masks(...) >= 0.5``);
* ``mask_iou``: the mean, over ground-truth objects matched by a raw box (at the operating point below), of the
  IoU between the pasted predicted mask ``>= 0.5`` and the ground-truth mask (``mask_iou_count`` such objects);
* two rows at one operating point, ``"boxes"`` (the predictor's boxes with confidence ``C = obj_prob * cls_prob``,
  eq. 9 of the fusion seed) and ``"fused"`` (``fuse_detections``' mask-tight boxes and fused confidence): the
  detections with confidence ``>= score_threshold`` are matched to the ground truth by ``match_detections``
  (IoU ``>= iou_threshold``, the COCO greedy rule) and counted as true positives, false positives (unmatched
  detections, duplicates included) and false negatives (unmatched ground-truth objects).
"""
from __future__ import annotations

import logging
import math
from typing import Any

import torch
import torch.nn.functional as F

from tracking_rl.perception.predictor import check_predictions
from tracking_rl.transforms.fuse import detection_confidence, fuse_detections


def paste_masks(mask_prob: torch.Tensor, boxes: torch.Tensor, height: int, width: int) -> torch.Tensor:
    """Box-grid masks ``[n, M, M]`` -> full-frame maps ``float32 [n, height, width]``.

    The inverse of the box-grid convention of the predictor contract (``tracking_rl.perception.predictor``):
    cell ``(i, j)`` of box ``(x1, y1, x2, y2)`` covers ``x1 + [j, j + 1] w / M`` and ``y1 + [i, i + 1] h / M``,
    so its value sits at the cell's centre. Each pixel ``(r, c)`` (covering ``[c, c + 1) x [r, r + 1)``) is
    sampled at its centre ``(c + 0.5, r + 0.5)`` by bilinear interpolation between the cell centres
    (``F.grid_sample``, ``align_corners=False``; between the box edge and the outermost cell centres the edge
    cells' values are held), and is 0 when its centre lies outside the half-open box ``[x1, x2) x [y1, y2)``. So
    an all-ones grid gives exactly 1 on the pixels whose centres lie in the box and 0 elsewhere; a box under a
    pixel may cover no pixel centre and paste to all zeros.
    """
    n = mask_prob.shape[0]
    dev = mask_prob.device
    if n == 0:
        return torch.zeros(0, height, width, device=dev)
    boxes = boxes.to(dev, torch.float32)
    x1, y1, x2, y2 = boxes.unbind(-1)
    bw, bh = (x2 - x1).clamp(min=1e-6), (y2 - y1).clamp(min=1e-6)
    cx = torch.arange(width, device=dev, dtype=torch.float32) + 0.5  # pixel centres
    cy = torch.arange(height, device=dev, dtype=torch.float32) + 0.5
    gx = 2.0 * (cx[None] - x1[:, None]) / bw[:, None] - 1.0  # [n, W]; -1 / +1 are the box edges
    gy = 2.0 * (cy[None] - y1[:, None]) / bh[:, None] - 1.0  # [n, H]
    grid = torch.stack(torch.broadcast_tensors(gx[:, None, :], gy[:, :, None]), -1)  # [n, H, W, 2] (x, y)
    out = F.grid_sample(mask_prob.float()[:, None], grid, mode="bilinear", padding_mode="border",
                        align_corners=False)[:, 0]
    inside_x = (cx[None] >= x1[:, None]) & (cx[None] < x2[:, None])
    inside_y = (cy[None] >= y1[:, None]) & (cy[None] < y2[:, None])
    return out * (inside_y[:, :, None] & inside_x[:, None, :])


def box_iou(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """IoU ``[n, m]`` of xyxy boxes ``a [n, 4]`` and ``b [m, 4]`` (0 where the union is empty)."""
    a, b = a.float(), b.float()
    lt = torch.maximum(a[:, None, :2], b[None, :, :2])
    rb = torch.minimum(a[:, None, 2:], b[None, :, 2:])
    inter = (rb - lt).clamp(min=0).prod(-1)
    area_a = (a[:, 2:] - a[:, :2]).clamp(min=0).prod(-1)
    area_b = (b[:, 2:] - b[:, :2]).clamp(min=0).prod(-1)
    union = area_a[:, None] + area_b[None, :] - inter
    return torch.where(union > 0, inter / union.clamp(min=1e-12), torch.zeros_like(inter))


def mask_iou(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Per-pair IoU ``[n]`` of bool masks ``a, b [n, H, W]`` (0 where both are empty)."""
    inter = (a & b).flatten(1).sum(-1).float()
    union = (a | b).flatten(1).sum(-1).float()
    return torch.where(union > 0, inter / union.clamp(min=1), torch.zeros_like(inter))


def match_detections(pred_boxes: torch.Tensor, pred_scores: torch.Tensor, gt_boxes: torch.Tensor,
                     iou_threshold: float = 0.5, *, pred_labels: torch.Tensor | None = None,
                     gt_labels: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
    """Match detections to ground truth by the COCO rule: ``(tp bool [P], matched int64 [P])``.

    Detections are taken in decreasing score (ties: in the given order); each takes the not yet matched
    ground-truth box of highest IoU with it if that IoU is ``>= iou_threshold`` (and, when labels are given, of
    the same label). ``tp[k]`` says detection ``k`` (in the given order) matched, ``matched[k]`` is the index of
    its ground-truth box or -1. A ground-truth box is matched at most once, so a duplicate of a matched
    detection is a false positive, and a detection whose best free ground truth overlaps less is one too.
    """
    p, g = pred_boxes.shape[0], gt_boxes.shape[0]
    matched = torch.full((p,), -1, dtype=torch.long)
    if p == 0 or g == 0:
        return matched >= 0, matched
    iou = box_iou(pred_boxes.detach().cpu(), gt_boxes.detach().cpu())
    if pred_labels is not None and gt_labels is not None:
        iou = torch.where(pred_labels.cpu()[:, None] == gt_labels.cpu()[None, :], iou, torch.full_like(iou, -1.0))
    order = torch.argsort(pred_scores.detach().cpu(), descending=True, stable=True).tolist()
    free = torch.ones(g, dtype=torch.bool)
    for k in order:
        row = torch.where(free, iou[k], torch.full_like(iou[k], -1.0))
        best = int(row.argmax())
        if float(row[best]) >= iou_threshold:
            matched[k] = best
            free[best] = False
    return matched >= 0, matched


def _ratio(num: float, den: float) -> float | None:
    return float(num) / float(den) if den > 0 else None


class _Counts:
    """TP / FP / FN counts and the IoUs of the true positives of one row (boxes or fused)."""

    def __init__(self):
        self.tp = self.fp = self.fn = 0
        self.ious: list[float] = []

    def add(self, boxes, scores, labels, gt_boxes, gt_labels, score_threshold, iou_threshold):
        keep = scores >= score_threshold
        boxes, scores, labels = boxes[keep], scores[keep], labels[keep]
        tp, matched = match_detections(boxes, scores, gt_boxes, iou_threshold, pred_labels=labels, gt_labels=gt_labels)
        n_tp = int(tp.sum())
        self.tp += n_tp
        self.fp += int(tp.numel()) - n_tp
        self.fn += int(gt_boxes.shape[0]) - n_tp
        if n_tp:
            iou = box_iou(boxes[tp], gt_boxes[matched[tp]]).diagonal()
            self.ious.extend(iou.tolist())
        return keep, tp, matched

    def summary(self, frames: int, objects: int) -> dict[str, Any]:
        return {
            "tp": self.tp, "fp": self.fp, "fn": self.fn,
            "precision": _ratio(self.tp, self.tp + self.fp), "recall": _ratio(self.tp, objects),
            "fn_rate": _ratio(self.fn, objects), "fp_per_frame": _ratio(self.fp, frames),
            "mean_iou": _ratio(sum(self.ious), len(self.ious)),
        }


def _at_fp(ranked: list[tuple[torch.Tensor, torch.Tensor]], max_fp: int, frames: int, objects: int) -> dict:
    """The operating point of the lowest confidence threshold whose false positives stay ``<= max_fp``:
    ``threshold``, ``tp``, ``fp``, ``fn``, ``fn_rate``, ``fp_per_frame`` (the fused row compared with the boxes at
    equal false positives)."""
    scores = torch.cat([s for s, _ in ranked]) if ranked else torch.zeros(0)
    tp = torch.cat([t for _, t in ranked]) if ranked else torch.zeros(0, dtype=torch.bool)
    order = torch.argsort(scores, descending=True, stable=True)
    scores, tp = scores[order], tp[order]
    cum_tp, cum_fp = tp.long().cumsum(0), (~tp).long().cumsum(0)
    # a prefix must end where the score changes (a threshold cannot split equal scores)
    ends = torch.ones_like(tp)
    if len(scores) > 1:
        ends[:-1] = scores[:-1] != scores[1:]
    ok = ends & (cum_fp <= max_fp) & (scores > 0)
    if ok.any():
        i = int(torch.nonzero(ok).max())
        n_tp, n_fp, thr = int(cum_tp[i]), int(cum_fp[i]), float(scores[i])
    else:
        n_tp, n_fp, thr = 0, 0, None
    return {"threshold": thr, "tp": n_tp, "fp": n_fp, "fn": objects - n_tp, "fn_rate": _ratio(objects - n_tp, objects),
            "fp_per_frame": _ratio(n_fp, frames)}


def _map(metric, objects: int) -> tuple[float | None, float | None]:
    """``(map_50, map_50_95)`` of a ``MeanAveragePrecision``; the COCO code's -1 (nothing to rank: no ground
    truth, or not a single detection) becomes 0 when there are ``objects`` to find, else ``None``. The
    backend's INFO summary table is not logged."""
    backend_log = logging.getLogger("faster_coco_eval")
    level = backend_log.level
    backend_log.setLevel(max(level, logging.WARNING))
    try:
        res = metric.compute()
    finally:
        backend_log.setLevel(level)
    out = []
    for key in ("map_50", "map"):
        v = float(res[key])
        out.append((0.0 if objects else None) if v < 0 or math.isnan(v) else v)
    return out[0], out[1]


def perception_metrics(predictor, dataset, *, batch: int = 64, fuse_mode: str = "weighted", fuse_weight: float = 0.5,
                       mask_threshold: float = 0.5, score_threshold: float = 0.5,
                       iou_threshold: float = 0.5) -> dict[str, Any]:
    """Run ``predictor`` over ``dataset`` (``ds[i] -> (image uint8 [3, H, W], {"boxes", "labels", "masks", ...})``,
    a ``PerceptionDataset``) ``batch`` frames at a time and return its figures (module doc) as a dict of plain
    numbers (``None`` where a ratio has no denominator; an mAP is 0 when there is ground truth but not a single
    detection, ``None`` without ground truth):

    * ``frames``, ``objects`` (labelled ground-truth objects), ``occluded_share`` (mean ``1 - visible`` of the
      labelled objects, when the labels have ``"visible"``), ``score_threshold``, ``iou_threshold``, ``fuse``;
    * ``map_50``, ``map_50_95``: COCO box AP of the raw boxes ranked by ``C = obj_prob * cls_prob`` over every
      valid detection (build the predictor with a low ``conf`` such as 0.001 so the whole ranking is seen);
      ``segm_map_50``, ``segm_map_50_95``: the same for the pasted masks ``>= 0.5`` (``None`` without masks);
    * ``mask_iou``: mean mask IoU over the ground-truth objects matched by a raw box in the ``"boxes"`` row
      (``mask_iou_count`` of them; ``None`` without masks);
    * ``"boxes"`` and ``"fused"``: ``tp``, ``fp``, ``fn`` at ``score_threshold`` / ``iou_threshold``,
      ``precision = tp / (tp + fp)``, ``recall = tp / objects``, ``fn_rate = fn / objects`` (``1 - recall``),
      ``fp_per_frame = fp / frames``, ``mean_iou`` (box IoU of the true positives with their ground truth),
      and the row's own ``map_50`` / ``map_50_95`` (the fused row ranks by the fused confidence). ``"fused"``
      uses ``fuse_detections(boxes, C, mask_prob, fuse_mode, fuse_weight, mask_threshold)``; without masks it
      equals ``"boxes"``;
    * ``"fused_at_boxes_fp"``: the fused row at the lowest threshold whose false positives do not exceed the
      boxes row's (``threshold``, ``tp``, ``fp``, ``fn``, ``fn_rate``, ``fp_per_frame``): fusion changes the
      scores, so comparing both at one threshold mixes a shift of the operating point into the comparison.

    Labels are compared as given (a detection matches only ground truth of its label). Unlabelled remnants
    (targets under ``min_visible_px`` visible pixels) are not ignored: a detection of one is a false positive.
    """
    from torchmetrics.detection import MeanAveragePrecision  # lazy: start-up time (seconds), only needed here

    segments = bool(getattr(predictor, "segments", False))
    max_det = int(predictor.max_det)
    mask_size = int(predictor.mask_size) if segments else None
    tally = _Tally(MeanAveragePrecision, segments, score_threshold, iou_threshold)
    n = len(dataset)
    for start in range(0, n, batch):
        items = [dataset[i] for i in range(start, min(n, start + batch))]
        images = torch.stack([im for im, _ in items])
        pred = predictor(images)
        check_predictions(pred, images.shape[0], max_det, mask_size, who=type(predictor).__name__)
        pred = {k: v.detach().cpu() for k, v in pred.items()}
        conf = detection_confidence(pred["cls_prob"], pred["obj_prob"])
        prob = pred["mask_prob"] if segments else None
        fboxes, fconf = fuse_detections(pred["boxes"], conf, prob, fuse_mode, fuse_weight, mask_threshold)
        h, w = images.shape[-2:]
        for k, (_, tgt) in enumerate(items):
            v = pred["valid"][k]
            tally.add(tgt, pred["boxes"][k][v], conf[k][v], pred["labels"][k][v], fboxes[k][v], fconf[k][v],
                      prob[k][v] if segments else None, h, w)
    fuse = {"mode": fuse_mode, "weight": float(fuse_weight), "mask_threshold": float(mask_threshold)}
    return tally.summary(fuse)


class _Tally:
    """The running figures of :func:`perception_metrics`: the mAP metrics, the ``"boxes"`` and ``"fused"`` counts,
    the mask IoUs, the fused ranking and the occluded share, one frame at a time."""

    def __init__(self, mean_ap, segments: bool, score_threshold: float, iou_threshold: float):
        kw = {"box_format": "xyxy", "backend": "faster_coco_eval"}
        self.segments, self.score_threshold, self.iou_threshold = segments, score_threshold, iou_threshold
        self.map_boxes = mean_ap(iou_type="bbox", **kw)
        self.map_fused = mean_ap(iou_type="bbox", **kw)
        self.map_segm = mean_ap(iou_type="segm", **kw) if segments else None
        self.rows = {"boxes": _Counts(), "fused": _Counts()}
        self.mask_ious: list[float] = []
        self.fused_ranked: list[tuple[torch.Tensor, torch.Tensor]] = []  # (fused confidence, tp at any threshold)
        self.frames = self.objects = 0
        self.hidden: list[torch.Tensor] = []

    def add(self, tgt, boxes, scores, labels, fboxes, fconf, prob, h: int, w: int) -> None:
        """One frame: its ground truth ``tgt``, its valid raw detections (``boxes``, ``scores``, ``labels``, mask
        probabilities ``prob`` or ``None``) and their fused boxes and confidences; ``h x w`` the image size."""
        score_threshold, iou_threshold = self.score_threshold, self.iou_threshold
        gt_boxes, gt_labels = tgt["boxes"].float(), tgt["labels"].long()
        self.frames += 1
        self.objects += int(gt_boxes.shape[0])
        if "visible" in tgt:
            self.hidden.append(1.0 - tgt["visible"].float())
        self.map_boxes.update([{"boxes": boxes, "scores": scores, "labels": labels}],
                              [{"boxes": gt_boxes, "labels": gt_labels}])
        self.map_fused.update([{"boxes": fboxes, "scores": fconf, "labels": labels}],
                              [{"boxes": gt_boxes, "labels": gt_labels}])
        keep, tp, matched = self.rows["boxes"].add(boxes, scores, labels, gt_boxes, gt_labels, score_threshold,
                                                   iou_threshold)
        self.rows["fused"].add(fboxes, fconf, labels, gt_boxes, gt_labels, score_threshold, iou_threshold)
        # greedy matching by decreasing score is prefix-consistent: the tp flags of every detection hold
        # for any threshold, so one matching gives the fused row at every operating point
        tp_any, _ = match_detections(fboxes, fconf, gt_boxes, iou_threshold, pred_labels=labels, gt_labels=gt_labels)
        self.fused_ranked.append((fconf, tp_any))
        if self.segments:
            pasted = paste_masks(prob, boxes, h, w) >= 0.5
            gt_masks = tgt["masks"].bool()
            self.map_segm.update([{"masks": pasted, "scores": scores, "labels": labels}],
                                 [{"masks": gt_masks, "labels": gt_labels}])
            if bool(tp.any()):
                self.mask_ious.extend(mask_iou(pasted[keep][tp], gt_masks[matched[tp]]).tolist())

    def summary(self, fuse: dict) -> dict[str, Any]:
        """The figures of :func:`perception_metrics` over the frames added."""
        frames, objects, segments, mask_ious = self.frames, self.objects, self.segments, self.mask_ious
        out: dict[str, Any] = {
            "frames": frames, "objects": objects,
            "occluded_share": float(torch.cat(self.hidden).mean()) if self.hidden and objects else None,
            "score_threshold": float(self.score_threshold), "iou_threshold": float(self.iou_threshold),
            "fuse": fuse,
        }
        out["map_50"], out["map_50_95"] = _map(self.map_boxes, objects)
        out["segm_map_50"], out["segm_map_50_95"] = _map(self.map_segm, objects) if segments else (None, None)
        out["mask_iou"] = _ratio(sum(mask_ious), len(mask_ious)) if segments else None
        out["mask_iou_count"] = len(mask_ious)
        out["fused_at_boxes_fp"] = _at_fp(self.fused_ranked, self.rows["boxes"].fp, frames, objects)
        for name, metric in (("boxes", self.map_boxes), ("fused", self.map_fused)):
            out[name] = self.rows[name].summary(frames, objects)
            if name == "boxes":
                out[name]["map_50"], out[name]["map_50_95"] = out["map_50"], out["map_50_95"]
            else:
                out[name]["map_50"], out[name]["map_50_95"] = _map(metric, objects)
        return out
