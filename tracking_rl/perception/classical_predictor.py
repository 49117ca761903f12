"""``ClassicalPredictor``: the OpenCV detector and mask segmenter as a predictor (no learning), a reference row.

Per frame: ``ClassicalDetectTransform.detect_frame`` (saturation threshold, opening, connected components: the
blobs' boxes and colour-contrast ``obj_prob``), then ``SegmentTransform.segment`` (Otsu on colour distance from
the box surroundings) inside each box, into the predictor contract (``tracking_rl.perception.predictor``):
detections sorted by decreasing ``obj_prob`` (``cls_prob`` is 1, a single class, label 0), ``mask_prob`` the
classical masks as 0.0 / 1.0 and ``masks`` the masks themselves.
"""
from __future__ import annotations

import numpy as np
import torch

from tracking_rl.transforms.classical_detect import ClassicalDetectTransform, pixels_hwc
from tracking_rl.transforms.segment import SegmentTransform


class ClassicalPredictor:
    """``ClassicalPredictor(max_det=16, mask_size=28, **classical_kwargs)``: ``classical_kwargs`` go to
    ``ClassicalDetectTransform`` (``sat_threshold``, ``sat_full``, ``min_area``, ``open_size``) except
    ``margin``, which goes to ``SegmentTransform``."""

    num_classes = 1
    segments = True

    def __init__(self, max_det: int = 16, mask_size: int = 28, **classical_kwargs):
        margin = classical_kwargs.pop("margin", 3)
        self.detector = ClassicalDetectTransform(max_det, **classical_kwargs)
        self.segmenter = SegmentTransform(mask_size, margin=margin)
        self.max_det, self.mask_size = int(max_det), int(mask_size)

    @torch.inference_mode()
    def __call__(self, images: torch.Tensor) -> dict[str, torch.Tensor]:
        frames = pixels_hwc(images)  # validates uint8 [B, 3, H, W]
        b, d, m = frames.shape[0], self.max_det, self.mask_size
        boxes = np.zeros((b, d, 4), np.float32)
        obj = np.zeros((b, d), np.float32)
        valid = np.zeros((b, d), bool)
        masks = np.zeros((b, d, m, m), bool)
        for i in range(b):
            bx, pr = self.detector.detect_frame(frames[i])
            order = np.argsort(-pr, kind="stable")
            bx, pr = bx[order], pr[order]
            k = bx.shape[0]
            boxes[i, :k], obj[i, :k], valid[i, :k] = bx, pr, True
            for j in range(k):
                masks[i, j] = self.segmenter.segment(frames[i], bx[j].tolist())
        valid_t = torch.from_numpy(valid)
        masks_t = torch.from_numpy(masks)
        return {
            "boxes": torch.from_numpy(boxes), "obj_prob": torch.from_numpy(obj), "cls_prob": valid_t.float(),
            "labels": torch.zeros(b, d, dtype=torch.int64), "valid": valid_t,
            "mask_prob": masks_t.float(), "masks": masks_t,
        }
