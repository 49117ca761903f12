"""``ClassicalDetectTransform``: an OpenCV (no learning) detector on ``"pixels"``.

Per frame: RGB -> HSV; foreground = saturation above ``sat_threshold`` (the renderer's ground textures are of low
saturation, its targets of saturation >= 0.6); a morphological opening (``open_size`` square kernel) removes
noise speckle; ``cv2.connectedComponentsWithStats`` (8-connectivity) gives the blobs. Blobs of at least
``min_area`` pixels become detections, largest first, at most ``max_det``.

Writes the detection contract (batch ``[B]``, ``D = max_det`` slots; invalid slots are all zeros):

* ``("detections", "boxes")`` float32 ``[B, D, 4]``: the blob's pixel extent as ``x1, y1, x2, y2`` with the image
  spanning ``[0, W] x [0, H]`` (pixel ``i`` covers ``[i, i + 1)``), the convention of ``("truth", "boxes")``;
* ``("detections", "obj_prob")`` float32 ``[B, D]``: colour contrast, ``(mean blob saturation - sat_threshold) /
  (sat_full - sat_threshold)`` clipped to ``[0, 1]`` (``sat_full`` = 0.6, the renderer's least target saturation);
* ``("detections", "cls_prob")`` float32 ``[B, D]``: 1.0 — a single class (``num_classes`` = 1), label 0;
* ``("detections", "labels")`` int64 ``[B, D]``: 0; ``("detections", "valid")`` bool ``[B, D]``.

Touching targets of similar saturation merge into one blob: this detector does not split them.
"""
from __future__ import annotations

import cv2
import numpy as np
import torch
from tensordict import TensorDictBase
from torchrl.data import Composite

from tracking_rl.transforms.base import ChainTransform
from tracking_rl.transforms.detections import DETECTION_KEYS, declare_detections

def pixels_hwc(pixels: torch.Tensor) -> np.ndarray:
    """``uint8 [B, 3, H, W]`` -> a ``[B, H, W, 3]`` numpy array (no copy when the tensor is channels-last)."""
    if pixels.dtype != torch.uint8 or pixels.dim() != 4 or pixels.shape[1] != 3:
        raise ValueError(f"pixels: expected a uint8 tensor [B, 3, H, W], got {pixels.dtype} {tuple(pixels.shape)}")
    return pixels.detach().cpu().permute(0, 2, 3, 1).contiguous().numpy()


class ClassicalDetectTransform(ChainTransform):
    """Saturation threshold + opening + connected components -> the padded detection contract."""

    def __init__(self, max_det: int = 16, *, sat_threshold: float = 0.42, sat_full: float = 0.6,
                 min_area: int = 12, open_size: int = 3, num_classes: int = 1):
        if max_det < 1:
            raise ValueError(f"ClassicalDetectTransform.max_det: expected an integer >= 1, got {max_det}")
        if not 0.0 < sat_threshold < sat_full <= 1.0:
            raise ValueError(f"ClassicalDetectTransform: expected 0 < sat_threshold < sat_full <= 1, got {sat_threshold}, {sat_full}")
        if num_classes != 1:
            raise ValueError(f"ClassicalDetectTransform.num_classes: a classical detector has one class, got {num_classes}")
        super().__init__(in_keys=["pixels"], out_keys=[("detections", k) for k in DETECTION_KEYS])
        self.max_det, self.num_classes = int(max_det), int(num_classes)
        self.sat_threshold, self.sat_full = float(sat_threshold), float(sat_full)
        self.min_area, self.open_size = int(min_area), int(open_size)
        self._kernel = np.ones((open_size, open_size), np.uint8) if open_size > 1 else None

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        return declare_detections(observation_spec, self.max_det, self.num_classes)

    def detect_frame(self, frame: np.ndarray):
        """One RGB frame ``[H, W, 3]`` -> ``boxes [n, 4]``, ``obj_prob [n]`` (numpy, ``n <= max_det``)."""
        sat = cv2.cvtColor(frame, cv2.COLOR_RGB2HSV)[..., 1]
        _, fg = cv2.threshold(sat, self.sat_threshold * 255.0, 255, cv2.THRESH_BINARY)
        if self._kernel is not None:
            fg = cv2.morphologyEx(fg, cv2.MORPH_OPEN, self._kernel)
        n, labels, stats, _ = cv2.connectedComponentsWithStats(fg, connectivity=8)
        if n <= 1:
            return np.zeros((0, 4), np.float32), np.zeros(0, np.float32)
        area = stats[1:, cv2.CC_STAT_AREA]
        keep = np.nonzero(area >= self.min_area)[0]
        keep = keep[np.argsort(-area[keep], kind="stable")][: self.max_det]
        mean_sat = np.bincount(labels.ravel(), weights=sat.ravel(), minlength=n)[1:] / np.maximum(area, 1) / 255.0
        s = stats[1:][keep]
        boxes = np.stack([s[:, 0], s[:, 1], s[:, 0] + s[:, 2], s[:, 1] + s[:, 3]], -1).astype(np.float32)
        prob = np.clip((mean_sat[keep] - self.sat_threshold) / (self.sat_full - self.sat_threshold), 0.0, 1.0)
        return boxes, prob.astype(np.float32)

    def compute(self, next_td: TensorDictBase, prev_td: TensorDictBase | None) -> TensorDictBase:
        pixels = next_td.get("pixels")
        frames = pixels_hwc(pixels.reshape(-1, *pixels.shape[-3:]))
        n, d = frames.shape[0], self.max_det
        boxes = np.zeros((n, d, 4), np.float32)
        obj = np.zeros((n, d), np.float32)
        valid = np.zeros((n, d), bool)
        for i in range(n):
            bx, pr = self.detect_frame(frames[i])
            k = bx.shape[0]
            boxes[i, :k], obj[i, :k], valid[i, :k] = bx, pr, True
        batch, dev = pixels.shape[:-3], pixels.device
        valid_t = torch.from_numpy(valid).reshape(*batch, d).to(dev)
        next_td.set(("detections", "boxes"), torch.from_numpy(boxes).reshape(*batch, d, 4).to(dev))
        next_td.set(("detections", "obj_prob"), torch.from_numpy(obj).reshape(*batch, d).to(dev))
        next_td.set(("detections", "cls_prob"), valid_t.to(torch.float32))
        next_td.set(("detections", "labels"), torch.zeros(*batch, d, dtype=torch.int64, device=dev))
        next_td.set(("detections", "valid"), valid_t)
        return next_td
