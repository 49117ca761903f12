"""``SegmentTransform``: a classical instance mask inside each detection box.

For each valid detection: crop the box, widened by ``margin`` pixels on each side (clipped to the image), from
``"pixels"``; estimate the local background as the per-channel median of the widened crop's outer ring;
threshold the Euclidean RGB distance from it with Otsu's method; cut the result back to the box and resize it
(area averaging, then ``> 0.5``) to a ``mask_size x mask_size`` grid spanning the box: cell ``(i, j)`` covers
rows ``y1 + i * h / M ...`` and columns ``x1 + j * w / M ...`` of the box.

Writes ``("detections", "masks")`` bool ``[B, D, M, M]``; invalid detections (and boxes under one pixel) get
all-False masks. Reads ``("detections", "boxes" | "valid")`` and ``"pixels"``.
"""
from __future__ import annotations

import math

import cv2
import numpy as np
import torch
from tensordict import TensorDictBase
from torchrl.data import Categorical, Composite

from tracking_rl.transforms.base import ChainTransform
from tracking_rl.transforms.classical_detect import pixels_hwc


def box_bounds(box, width: int, height: int, margin: int = 0) -> tuple[int, int, int, int]:
    """Integer pixel bounds ``x0, y0, x1, y1`` (end exclusive) covering box ``x1, y1, x2, y2``, widened and clipped."""
    x0 = max(0, math.floor(box[0]) - margin)
    y0 = max(0, math.floor(box[1]) - margin)
    x1 = min(width, math.ceil(box[2]) + margin)
    y1 = min(height, math.ceil(box[3]) + margin)
    return x0, y0, x1, y1


def resize_mask(mask: np.ndarray, size: int) -> np.ndarray:
    """Binary ``[h, w]`` mask -> bool ``[size, size]`` (area averaging, majority)."""
    return cv2.resize(mask.astype(np.float32), (size, size), interpolation=cv2.INTER_AREA) > 0.5


class SegmentTransform(ChainTransform):
    """Otsu on colour distance from the box surroundings -> ``("detections", "masks")``."""

    def __init__(self, mask_size: int = 28, *, margin: int = 3):
        if mask_size < 1:
            raise ValueError(f"SegmentTransform.mask_size: expected an integer >= 1, got {mask_size}")
        if margin < 1:
            raise ValueError(f"SegmentTransform.margin: expected an integer >= 1 (pixels), got {margin}")
        super().__init__(in_keys=["pixels", ("detections", "boxes"), ("detections", "valid")],
                         out_keys=[("detections", "masks")])
        self.mask_size, self.margin = int(mask_size), int(margin)

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        if ("detections", "boxes") not in observation_spec.keys(True):
            raise KeyError("SegmentTransform: expected ('detections', 'boxes') in the observation spec; put a detector before it")
        det = observation_spec["detections"]
        d = det["boxes"].shape[-2]
        m = self.mask_size
        b = observation_spec.shape
        det["masks"] = Categorical(2, shape=(*b, d, m, m), dtype=torch.bool, device=observation_spec.device)
        return observation_spec

    def segment(self, frame: np.ndarray, box) -> np.ndarray:
        """Bool ``[M, M]`` mask of the object in ``box`` (``x1, y1, x2, y2`` pixels) of an RGB frame ``[H, W, 3]``."""
        h, w = frame.shape[:2]
        bx0, by0, bx1, by1 = box_bounds(box, w, h)
        if bx1 - bx0 < 1 or by1 - by0 < 1:
            return np.zeros((self.mask_size, self.mask_size), bool)
        x0, y0, x1, y1 = box_bounds(box, w, h, self.margin)
        crop = frame[y0:y1, x0:x1].astype(np.float32)
        ring = np.ones(crop.shape[:2], bool)
        ring[1:-1, 1:-1] = False
        if x0 < bx0 or y0 < by0 or x1 > bx1 or y1 > by1:  # the widened crop has a margin: use it, not the box
            ring[:] = True
            ring[by0 - y0:by1 - y0, bx0 - x0:bx1 - x0] = False
        bg = np.median(crop[ring], axis=0)
        dist = np.sqrt(((crop - bg) ** 2).sum(-1))
        dist8 = np.clip(dist * (255.0 / max(float(dist.max()), 1e-6)), 0, 255).astype(np.uint8)
        _, fg = cv2.threshold(dist8, 0, 1, cv2.THRESH_BINARY | cv2.THRESH_OTSU)
        return resize_mask(fg[by0 - y0:by1 - y0, bx0 - x0:bx1 - x0], self.mask_size)

    def compute(self, next_td: TensorDictBase, prev_td: TensorDictBase | None) -> TensorDictBase:
        pixels = next_td.get("pixels")
        boxes = next_td.get(("detections", "boxes"))
        valid = next_td.get(("detections", "valid"))
        batch, d, m = boxes.shape[:-2], boxes.shape[-2], self.mask_size
        frames = pixels_hwc(pixels.reshape(-1, *pixels.shape[-3:]))
        flat_boxes = boxes.reshape(-1, d, 4).detach().cpu().numpy().tolist()
        flat_valid = valid.reshape(-1, d).cpu().numpy().tolist()
        masks = np.zeros((frames.shape[0], d, m, m), bool)
        for i, (row, ok) in enumerate(zip(flat_boxes, flat_valid)):
            for j in range(d):
                if ok[j]:
                    masks[i, j] = self.segment(frames[i], row[j])
        next_td.set(("detections", "masks"), torch.from_numpy(masks).reshape(*batch, d, m, m).to(pixels.device))
        return next_td
