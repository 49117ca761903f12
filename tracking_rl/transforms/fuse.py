"""``FuseTransform``: boxes ``Y`` and masks ``S`` fused into mask-tight boxes and one confidence per detection.

Seed ``nisd_yolov8_nis_dddqn_uav_mot`` sec. 3.1.2 combines the detector's output ``Y`` with the segmentation map
``S`` "by weighted averaging or element-wise multiplication" and says no more. Our precise form, per detection
``i`` with box confidence ``C_i = P(class) * P(object)`` (eq. 9) and soft mask ``S_i(p)`` in ``[0, 1]`` over its
box grid (``("detections", "mask_prob")``; a bool ``"masks"`` counts as 0/1):

* the box as a map: ``Y_i(p) = C_i`` on the box;
* the fused map ``F_i(p)``: ``mode="weighted"``: ``w C_i + (1 - w) S_i(p)``; ``mode="product"``:
  ``C_i S_i(p)``; ``mode="box"``: ``C_i`` (the masks only tighten the box);
* the object's pixels ``O_i = {p : S_i(p) >= mask_threshold}``; the fused box is ``O_i``'s extent
  (``mask_tight_boxes``) and the fused confidence the mean of ``F_i`` over ``O_i`` (``fused_confidence``), so
  ``weighted`` gives ``w C_i + (1 - w) mean_O S_i`` and ``product`` ``C_i mean_O S_i``. A detection whose mask is
  empty gets confidence 0 under ``weighted`` and ``product`` (the segmenter sees no object there) and keeps its
  box; under ``box`` it keeps ``C_i``.

Without masks (the oracle detector, a detector without a mask head) every mode gives the box and ``C_i``.
Writes ``("detections", "fused_boxes")`` and ``("detections", "confidence")``.
"""
from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torchrl.data import Bounded, Unbounded

from tracking_rl.transforms.base import ChainTransform
from tracking_rl.transforms.detections import ensure_group


def detection_confidence(cls_prob: torch.Tensor, obj_prob: torch.Tensor) -> torch.Tensor:
    """Seed ``nisd_yolov8_nis_dddqn_uav_mot`` eq. (9): ``C_i = P(class_i) * P(object_i)``."""
    return cls_prob * obj_prob


def mask_tight_boxes(boxes: torch.Tensor, masks: torch.Tensor) -> torch.Tensor:
    """Shrink xyxy ``boxes`` ``[..., 4]`` to the extent of ``masks`` ``[..., M, M]`` (a grid spanning each box).

    Mask cell ``(i, j)`` covers ``x1 + [j, j + 1] * w / M`` and ``y1 + [i, i + 1] * h / M``. Boxes whose mask
    is empty are returned unchanged.
    """
    m = masks.shape[-1]
    cols = masks.any(dim=-2)  # [..., M] over x
    rows = masks.any(dim=-1)  # [..., M] over y
    idx = torch.arange(m, device=boxes.device)
    big = torch.full_like(idx, m)
    j0 = torch.where(cols, idx, big).amin(-1)
    j1 = torch.where(cols, idx, -1).amax(-1) + 1
    i0 = torch.where(rows, idx, big).amin(-1)
    i1 = torch.where(rows, idx, -1).amax(-1) + 1
    w = (boxes[..., 2] - boxes[..., 0]) / m
    h = (boxes[..., 3] - boxes[..., 1]) / m
    tight = torch.stack(
        [boxes[..., 0] + j0 * w, boxes[..., 1] + i0 * h, boxes[..., 0] + j1 * w, boxes[..., 1] + i1 * h], dim=-1
    )
    return torch.where(cols.any(-1, keepdim=True), tight, boxes)


FUSE_MODES = ("box", "weighted", "product")


def fused_confidence(conf: torch.Tensor, mask_prob: torch.Tensor, mode: str, weight: float,
                     mask_threshold: float) -> torch.Tensor:
    """Fused confidence ``[...]`` of detections with confidence ``conf [...]`` and soft masks ``mask_prob
    [..., M, M]`` (module doc): the mean of the fused map over the mask's object cells, 0 for an empty mask
    (``mode="box"``: ``conf`` unchanged)."""
    if mode not in FUSE_MODES:
        raise ValueError(f"perception.fuse.mode: expected one of {FUSE_MODES}, got {mode!r}")
    if mode == "box":
        return conf
    obj = mask_prob >= mask_threshold
    n = obj.flatten(-2).sum(-1)
    mean_s = (mask_prob * obj).flatten(-2).sum(-1) / n.clamp(min=1)
    fused = weight * conf + (1.0 - weight) * mean_s if mode == "weighted" else conf * mean_s
    return torch.where(n > 0, fused, torch.zeros_like(fused))


def fuse_detections(boxes: torch.Tensor, conf: torch.Tensor, mask_prob: torch.Tensor | None, mode: str,
                    weight: float, mask_threshold: float) -> tuple[torch.Tensor, torch.Tensor]:
    """``(fused_boxes, fused_confidence)`` of boxes ``[..., 4]`` with confidence ``[...]`` and soft masks
    ``[..., M, M]`` (or ``None``: the boxes and confidences unchanged)."""
    if mask_prob is None:
        return boxes.clone(), conf
    mask_prob = mask_prob.float()
    return (mask_tight_boxes(boxes, mask_prob >= mask_threshold),
            fused_confidence(conf, mask_prob, mode, weight, mask_threshold))


class FuseTransform(ChainTransform):
    """``mode`` / ``weight`` / ``mask_threshold``: see the module doc (``perception.fuse`` in the configs)."""

    def __init__(self, mode: str, weight: float, mask_threshold: float):
        if mode not in FUSE_MODES:
            raise ValueError(f"perception.fuse.mode: expected one of {FUSE_MODES}, got {mode!r}")
        if not 0.0 <= float(weight) <= 1.0:
            raise ValueError(f"perception.fuse.weight: expected a weight in [0, 1], got {weight!r}")
        if not 0.0 < float(mask_threshold) <= 1.0:
            raise ValueError(f"perception.fuse.mask_threshold: expected a value in (0, 1], got {mask_threshold!r}")
        self.mode, self.weight, self.mask_threshold = mode, float(weight), float(mask_threshold)
        super().__init__(
            in_keys=[("detections", "boxes"), ("detections", "obj_prob"), ("detections", "cls_prob")],
            out_keys=[("detections", "fused_boxes"), ("detections", "confidence")],
        )

    def transform_observation_spec(self, observation_spec):
        group = ensure_group(observation_spec, "detections")
        boxes = group["boxes"]
        group["fused_boxes"] = Unbounded(shape=boxes.shape, device=boxes.device)
        group["confidence"] = Bounded(0.0, 1.0, shape=boxes.shape[:-1], device=boxes.device)
        return observation_spec

    def compute(self, td: TensorDictBase, prev_td=None) -> TensorDictBase:
        det = td.get("detections")
        boxes = det.get("boxes")
        prob = det.get("mask_prob", None)
        if prob is None:
            prob = det.get("masks", None)
        conf = detection_confidence(det.get("cls_prob"), det.get("obj_prob"))
        fused, conf = fuse_detections(boxes, conf, prob, self.mode, self.weight, self.mask_threshold)
        det.set("fused_boxes", fused)
        det.set("confidence", conf)
        return td
