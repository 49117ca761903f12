"""``FuseTransform``: mask-tight boxes and the detection confidence ``C = P(class) * P(object)``.

Writes ``("detections", "fused_boxes")`` (each box shrunk to the extent of its mask, when a segmenter wrote
``("detections", "masks")``; the detector's box otherwise, and where a mask is empty) and
``("detections", "confidence")``.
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


class FuseTransform(ChainTransform):
    def __init__(self):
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
        masks = det.get("masks", None)
        fused = mask_tight_boxes(boxes, masks) if masks is not None else boxes.clone()
        det.set("fused_boxes", fused)
        det.set("confidence", detection_confidence(det.get("cls_prob"), det.get("obj_prob")))
        return td
