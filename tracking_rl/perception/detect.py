"""``DetectTransform``: a detector (and its masks) on ``"pixels"``, the chain's one way to run a predictor.

Wraps a predictor (``tracking_rl.perception.predictor``: the classical detector, the nano model, the ultralytics
adapter) and writes its output into the chain: the detection contract (``tracking_rl.transforms.detections``)
and, when the predictor segments and ``segment`` is true (``perception.segment``), ``("detections", "mask_prob")``
``float32 [B, D, M, M]`` and ``("detections", "masks")`` ``bool`` (the contract's box-grid convention), which
``FuseTransform`` reads; ``"masks"`` alone when the predictor's masks are hard (``soft_masks`` false: its
``mask_prob`` is only ``masks`` as 0.0 / 1.0, and ``FuseTransform`` reads a bool mask as 0 / 1).
Frames are handed over as they are (``uint8 [B, 3, H, W]``); resizing to the model's scale is the predictor's
business. ``segment=False`` (or a predictor that does not segment): the detection keys only.
"""
from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torchrl.data import Bounded, Categorical, Composite

from tracking_rl.perception.predictor import MASK_KEYS, PREDICTION_KEYS, check_predictions
from tracking_rl.transforms.base import ChainTransform
from tracking_rl.transforms.detections import declare_detections


class DetectTransform(ChainTransform):
    """``DetectTransform(predictor, segment=True)``: ``predictor`` meets ``tracking_rl.perception.predictor``."""

    def __init__(self, predictor, *, segment: bool = True):
        segment = bool(segment) and bool(getattr(predictor, "segments", False))
        self.soft_masks = segment and bool(getattr(predictor, "soft_masks", True))
        mask_keys = MASK_KEYS if self.soft_masks else ("masks",) if segment else ()
        self.keys = PREDICTION_KEYS + mask_keys
        super().__init__(in_keys=["pixels"], out_keys=[("detections", k) for k in self.keys])
        self.predictor, self.segment = predictor, segment
        self.max_det, self.mask_size = int(predictor.max_det), int(predictor.mask_size)

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        declare_detections(observation_spec, self.max_det, int(self.predictor.num_classes))
        if self.segment:
            det, b, m = observation_spec["detections"], observation_spec.shape, self.mask_size
            shape = (*b, self.max_det, m, m)
            if self.soft_masks:
                det["mask_prob"] = Bounded(0.0, 1.0, shape=shape, device=observation_spec.device)
            det["masks"] = Categorical(2, shape=shape, dtype=torch.bool, device=observation_spec.device)
        return observation_spec

    @torch.inference_mode()
    def _predict(self, frames: torch.Tensor) -> dict:
        return self.predictor(frames)

    def compute(self, next_td: TensorDictBase, prev_td: TensorDictBase | None) -> TensorDictBase:
        pixels = next_td.get("pixels")
        batch = pixels.shape[:-3]
        frames = pixels.reshape(-1, *pixels.shape[-3:])
        pred = self._predict(frames)
        check_predictions(pred, frames.shape[0], self.max_det, self.mask_size if self.segment else None,
                          who=type(self.predictor).__name__)
        for k in self.keys:
            v = pred[k].clone() if pred[k].is_inference() else pred[k]
            next_td.set(("detections", k), v.reshape(*batch, *v.shape[1:]).to(pixels.device))
        return next_td
