"""The predictor contract: what a detector (the classical one, the nano model, an ultralytics model) hands the chain.

The chain runs every predictor through ``DetectTransform`` (``tracking_rl.perception.detect``); the perception
evaluation calls it directly.

A *predictor* is a callable ``predictor(images) -> dict`` with ``images`` ``uint8 [B, 3, H, W]`` RGB frames of
any size, returning the padded detection contract of ``tracking_rl.transforms.detections`` for those frames
(``D = predictor.max_det`` slots, valid detections first in decreasing ``obj_prob * cls_prob``, invalid slots
all zero):

* ``"boxes"`` ``float32 [B, D, 4]`` xyxy in pixels of the given frames (pixel ``i`` covers ``[i, i + 1)``);
* ``"obj_prob"`` ``[B, D]``, ``"cls_prob"`` ``[B, D]`` (the predicted class's probability), ``"labels"``
  ``int64 [B, D]``, ``"valid"`` ``bool [B, D]``;
* with masks (``predictor.segments`` true): ``"mask_prob"`` ``float32 [B, D, M, M]``, each detection's soft mask
  on an ``M x M`` grid spanning its box (``M = predictor.mask_size``; cell ``(i, j)`` covers
  ``x1 + [j, j + 1] w / M``, ``y1 + [i, i + 1] h / M``: the box-grid convention) and
  ``"masks"`` ``bool [B, D, M, M]`` = ``mask_prob >= 0.5``.

Attributes every predictor has: ``max_det``, ``num_classes``, ``segments`` (bool), ``mask_size``; optional:
``soft_masks`` (bool, true when absent): false says the masks are hard, ``mask_prob`` being only ``masks`` as
0.0 / 1.0 (the classical segmenter), so the chain carries ``masks`` alone.
``check_predictions`` validates a returned dict (shapes, dtypes), so an adapter's mistakes fail loudly.
"""
from __future__ import annotations

from typing import Mapping, Protocol

import torch

PREDICTION_KEYS = ("boxes", "obj_prob", "cls_prob", "labels", "valid")
MASK_KEYS = ("mask_prob", "masks")


class Predictor(Protocol):
    max_det: int
    num_classes: int
    segments: bool
    mask_size: int

    def __call__(self, images: torch.Tensor) -> dict[str, torch.Tensor]: ...


def check_predictions(pred: Mapping[str, torch.Tensor], batch: int, max_det: int, mask_size: int | None,
                      who: str = "predictor") -> None:
    """Raise ``ValueError`` naming ``who`` and the key when ``pred`` breaks the contract (module doc)."""
    expect = {"boxes": ((batch, max_det, 4), torch.float32), "obj_prob": ((batch, max_det), torch.float32),
              "cls_prob": ((batch, max_det), torch.float32), "labels": ((batch, max_det), torch.int64),
              "valid": ((batch, max_det), torch.bool)}
    if mask_size is not None:
        m = mask_size
        expect["mask_prob"] = ((batch, max_det, m, m), torch.float32)
        expect["masks"] = ((batch, max_det, m, m), torch.bool)
    for key, (shape, dtype) in expect.items():
        if key not in pred:
            raise ValueError(f"{who}: the predictions lack {key!r} (expected {dtype} {shape})")
        v = pred[key]
        if tuple(v.shape) != shape or v.dtype != dtype:
            raise ValueError(f"{who}: predictions[{key!r}] is {v.dtype} {tuple(v.shape)}, expected {dtype} {shape}")
