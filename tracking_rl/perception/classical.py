"""The classical (no learning) detector and mask segmenter: OpenCV on one numpy RGB frame ``[H, W, 3]`` at a time.

``BlobDetector`` (the boxes): RGB -> HSV; foreground = saturation above ``sat_threshold`` (the renderer's ground
textures are of low saturation, its targets of saturation >= 0.6); a morphological opening (``open_size`` square
kernel) removes noise speckle; ``cv2.connectedComponentsWithStats`` (8-connectivity) gives the blobs. Blobs of at
least ``min_area`` pixels become detections, largest first, at most ``max_det``:

* the box: the blob's pixel extent as ``x1, y1, x2, y2`` with the image spanning ``[0, W] x [0, H]`` (pixel ``i``
  covers ``[i, i + 1)``), the convention of ``("truth", "boxes")``;
* ``obj_prob``: colour contrast, ``(mean blob saturation - sat_threshold) / (sat_full - sat_threshold)`` clipped to
  ``[0, 1]`` (``sat_full`` = 0.6, the renderer's least target saturation). A single class: no class probability.

Touching targets of similar saturation merge into one blob: this detector does not split them.

``OtsuSegmenter`` (a mask inside a box): crop the box, widened by ``margin`` pixels on each side (clipped to the
image); estimate the local background as the per-channel median of the widened crop's outer ring; threshold the
Euclidean RGB distance from it with Otsu's method; cut the result back to the box and resize it (area averaging,
then ``> 0.5``) to a ``mask_size x mask_size`` grid spanning the box: cell ``(i, j)`` covers rows
``y1 + i * h / M ...`` and columns ``x1 + j * w / M ...`` of the box (the box-grid convention of the predictor
contract, ``tracking_rl.perception.predictor``). A box under one pixel gets an all-False mask.

``ClassicalPredictor`` (``tracking_rl.perception.classical_predictor``) runs both on a batch of frames, in the
training chain and in the perception evaluation alike.
"""
from __future__ import annotations

import math

import cv2
import numpy as np
import torch


def pixels_hwc(pixels: torch.Tensor) -> np.ndarray:
    """``uint8 [B, 3, H, W]`` -> a ``[B, H, W, 3]`` numpy array (no copy when the tensor is channels-last)."""
    if pixels.dtype != torch.uint8 or pixels.dim() != 4 or pixels.shape[1] != 3:
        raise ValueError(f"pixels: expected a uint8 tensor [B, 3, H, W], got {pixels.dtype} {tuple(pixels.shape)}")
    return pixels.detach().cpu().permute(0, 2, 3, 1).contiguous().numpy()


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


class BlobDetector:
    """Saturation threshold + opening + connected components (module doc): ``detector(frame) -> (boxes, obj_prob)``."""

    def __init__(self, max_det: int = 16, *, sat_threshold: float = 0.42, sat_full: float = 0.6,
                 min_area: int = 12, open_size: int = 3):
        if max_det < 1:
            raise ValueError(f"perception.max_det: expected an integer >= 1, got {max_det}")
        if not 0.0 < sat_threshold < sat_full <= 1.0:
            raise ValueError(f"classical detector: expected 0 < sat_threshold < sat_full <= 1, got {sat_threshold}, {sat_full}")
        self.max_det = int(max_det)
        self.sat_threshold, self.sat_full = float(sat_threshold), float(sat_full)
        self.min_area, self.open_size = int(min_area), int(open_size)
        self._kernel = np.ones((open_size, open_size), np.uint8) if open_size > 1 else None

    def __call__(self, frame: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One RGB frame ``uint8 [H, W, 3]`` -> ``boxes float32 [n, 4]``, ``obj_prob float32 [n]`` (``n <= max_det``,
        largest blob first)."""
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


class OtsuSegmenter:
    """Otsu on colour distance from the box surroundings (module doc): ``segmenter(frame, box) -> bool [M, M]``."""

    def __init__(self, mask_size: int = 28, *, margin: int = 3):
        if mask_size < 1:
            raise ValueError(f"perception.mask_size: expected an integer >= 1, got {mask_size}")
        if margin < 1:
            raise ValueError(f"classical segmenter: margin: expected an integer >= 1 (pixels), got {margin}")
        self.mask_size, self.margin = int(mask_size), int(margin)

    def __call__(self, frame: np.ndarray, box) -> np.ndarray:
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
