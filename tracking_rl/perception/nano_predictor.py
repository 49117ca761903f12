"""``NanoPredictor``: the nano detector as a chain predictor (``tracking_rl.perception.predictor``).

Per call: frames ``uint8 [B, 3, H, W]`` -> float in ``[0, 1]``, resized (area averaging) to the width the model
was trained at (``input_width``; the height keeps the aspect, rounded to a multiple of 16) when they are of
another size -> the network (BatchNorm folded into the convolutions, channels-last) -> ``postprocess``
(score threshold ``conf``, NMS at ``iou``, best ``max_det``, masks on the ``mask_size`` box grid) -> boxes
scaled back to the frame's pixels. The box-grid masks need no rescaling.
"""
from __future__ import annotations

import copy
from pathlib import Path

import torch
import torch.nn.functional as F

from tracking_rl.perception.nano import MAX_STRIDE, NanoDetSeg, fuse_conv_bn, postprocess
from tracking_rl.perception.weights import load_weights


def model_size(h: int, w: int, input_width: int) -> tuple[int, int]:
    """The network input ``(h', w')`` for an ``h x w`` frame: width ``input_width``, aspect kept, both multiples
    of ``MAX_STRIDE`` (at least one stride)."""
    w2 = max(MAX_STRIDE, round(input_width / MAX_STRIDE) * MAX_STRIDE)
    h2 = max(MAX_STRIDE, round(h * w2 / w / MAX_STRIDE) * MAX_STRIDE)
    return h2, w2


class NanoPredictor:
    def __init__(self, model: NanoDetSeg, input_width: int, *, max_det: int = 16, conf: float = 0.25,
                 iou: float = 0.6, mask_size: int = 28, segment: bool = True, pre_nms: int = 100, meta=None):
        for name, v in (("conf", conf), ("iou", iou)):
            if not 0.0 <= float(v) <= 1.0:
                raise ValueError(f"perception.{name}: expected a value in [0, 1], got {v!r}")
        for name, v in (("max_det", max_det), ("mask_size", mask_size), ("pre_nms", pre_nms)):
            if not (isinstance(v, int) and v >= 1):
                raise ValueError(f"perception.{name}: expected an integer >= 1, got {v!r}")
        net = fuse_conv_bn(copy.deepcopy(model).eval())
        self.net = net.to(memory_format=torch.channels_last)
        self.input_width = int(input_width)
        self.max_det, self.conf, self.iou, self.mask_size = int(max_det), float(conf), float(iou), int(mask_size)
        self.segments, self.pre_nms = bool(segment), int(pre_nms)
        self.num_classes = model.num_classes
        self.meta = dict(meta or {})

    @classmethod
    def load(cls, weights: str | Path | None = None, **kw) -> "NanoPredictor":
        """From a weights file (default: the shipped ``tracking_rl/perception/weights/nano.pt``)."""
        model, input_width, meta = load_weights(weights)
        return cls(model, input_width, meta=meta, **kw)

    @torch.inference_mode()
    def __call__(self, images: torch.Tensor) -> dict[str, torch.Tensor]:
        if images.dtype != torch.uint8 or images.dim() != 4 or images.shape[1] != 3:
            raise ValueError(f"NanoPredictor: expected uint8 frames [B, 3, H, W], got {images.dtype} {tuple(images.shape)}")
        h, w = images.shape[-2:]
        h2, w2 = model_size(h, w, self.input_width)
        x = images.float().div_(255.0)
        if (h2, w2) != (h, w):
            x = F.interpolate(x, size=(h2, w2), mode="area")
        x = x.contiguous(memory_format=torch.channels_last)
        head, protos = self.net(x, protos=self.segments)
        out = postprocess(self.net, head, protos, conf=self.conf, iou=self.iou, max_det=self.max_det,
                          mask_size=self.mask_size, pre_nms=self.pre_nms, image_size=(h2, w2),
                          with_masks=self.segments)
        if (h2, w2) != (h, w):
            scale = torch.tensor([w / w2, h / h2, w / w2, h / h2], device=out["boxes"].device)
            out["boxes"] = out["boxes"] * scale
        return out
