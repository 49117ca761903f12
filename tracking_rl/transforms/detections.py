"""The detection contract every detector writes, and helpers to declare it.

Keys (padded to ``max_det`` slots ``D``; invalid slots are zero):
``("detections", "boxes")`` float ``[B, D, 4]`` xyxy pixels, ``("detections", "obj_prob")`` ``[B, D]``,
``("detections", "cls_prob")`` ``[B, D]`` (probability of the predicted class), ``("detections", "labels")``
int64 ``[B, D]``, ``("detections", "valid")`` bool ``[B, D]``.
"""
from __future__ import annotations

import torch
from torchrl.data import Bounded, Categorical, Composite, Unbounded

DETECTION_KEYS = ("boxes", "obj_prob", "cls_prob", "labels", "valid")


def ensure_group(spec: Composite, name: str) -> Composite:
    if name not in spec.keys():
        spec[name] = Composite(shape=spec.shape, device=spec.device)
    return spec[name]


def declare_detections(spec: Composite, max_det: int, num_classes: int) -> Composite:
    """Add the detection keys to an observation spec (batch shape ``spec.shape``).

    Boxes are unbounded: a jittered or partly visible box may extend past the image.
    """
    b, dev = spec.shape, spec.device
    group = ensure_group(spec, "detections")
    group["boxes"] = Unbounded(shape=(*b, max_det, 4), device=dev)
    group["obj_prob"] = Bounded(0.0, 1.0, shape=(*b, max_det), device=dev)
    group["cls_prob"] = Bounded(0.0, 1.0, shape=(*b, max_det), device=dev)
    group["labels"] = Categorical(num_classes, shape=(*b, max_det), device=dev)
    group["valid"] = Categorical(2, shape=(*b, max_det), dtype=torch.bool, device=dev)
    return spec
