"""``ClassicalPredictor``: the OpenCV detector and mask segmenter as a predictor (no learning).

The one way the classical detector runs: in the training chain (``perception=classical``: ``DetectTransform``,
``tracking_rl.perception.detect``) and in the perception evaluation (``predictor=classical``, a reference row).
Per frame: ``BlobDetector`` (``tracking_rl.perception.classical``: saturation threshold, opening, connected
components: the ``max_det`` largest blobs' boxes and colour-contrast ``obj_prob``), then, when it segments,
``OtsuSegmenter`` (Otsu on colour distance from the box surroundings) inside each box, into the predictor contract
(``tracking_rl.perception.predictor``): detections sorted by decreasing ``obj_prob`` (ties: the larger blob first;
``cls_prob`` is 1, a single class, label 0), ``mask_prob`` the classical masks as 0.0 / 1.0 and ``masks`` the
masks themselves.
"""
from __future__ import annotations

import numpy as np
import torch

from tracking_rl.perception.classical import BlobDetector, OtsuSegmenter, pixels_hwc


class ClassicalPredictor:
    """``ClassicalPredictor(max_det=16, mask_size=28, *, segment=True, margin=3, **detector_kwargs)``:
    ``detector_kwargs`` go to ``BlobDetector`` (``sat_threshold``, ``sat_full``, ``min_area``, ``open_size``),
    ``mask_size`` and ``margin`` to ``OtsuSegmenter``; ``segment=False``: boxes only (no masks computed)."""

    def __init__(self, max_det: int = 16, mask_size: int = 28, *, segment: bool = True, margin: int = 3,
                 num_classes: int = 1, **detector_kwargs):
        if num_classes != 1:
            raise ValueError(f"ClassicalPredictor.num_classes: a classical detector has one class, got {num_classes}")
        self.detector = BlobDetector(max_det, **detector_kwargs)
        self.segmenter = OtsuSegmenter(mask_size, margin=margin)
        self.max_det, self.mask_size = int(max_det), int(mask_size)
        self.num_classes, self.segments = 1, bool(segment)
        self.soft_masks = False  # mask_prob is the hard masks as 0.0 / 1.0: the chain carries only "masks"

    @torch.inference_mode()
    def __call__(self, images: torch.Tensor) -> dict[str, torch.Tensor]:
        frames = pixels_hwc(images)  # validates uint8 [B, 3, H, W]
        b, d, m = frames.shape[0], self.max_det, self.mask_size
        boxes = np.zeros((b, d, 4), np.float32)
        obj = np.zeros((b, d), np.float32)
        valid = np.zeros((b, d), bool)
        masks = np.zeros((b, d, m, m), bool) if self.segments else None
        for i in range(b):
            bx, pr = self.detector(frames[i])
            order = np.argsort(-pr, kind="stable")
            bx, pr = bx[order], pr[order]
            k = bx.shape[0]
            boxes[i, :k], obj[i, :k], valid[i, :k] = bx, pr, True
            if masks is not None:
                for j in range(k):
                    masks[i, j] = self.segmenter(frames[i], bx[j].tolist())
        valid_t = torch.from_numpy(valid)
        out = {
            "boxes": torch.from_numpy(boxes), "obj_prob": torch.from_numpy(obj), "cls_prob": valid_t.float(),
            "labels": torch.zeros(b, d, dtype=torch.int64), "valid": valid_t,
        }
        if masks is not None:
            masks_t = torch.from_numpy(masks)
            out.update(mask_prob=masks_t.float(), masks=masks_t)
        return out
