"""``OracleDetectTransform``: detections from the projected ground truth, with a detector's failure modes.

Cheap (no pixels), so training can skip rendering. From ``("truth", "boxes" | "visible")`` and
``("targets", "class")`` it writes the detection contract (``tracking_rl.transforms.detections``) with

* a miss with probability ``miss_prob``, and always when less than ``min_visible`` of the target is visible
  (``("truth", "visible")``: in view and not hidden by an occluder);
* partial occlusion, ``partial``: ``"threshold"`` (default) detects any target above ``min_visible`` alike;
  ``"proportional"`` also misses a partly hidden one with probability ``1 - visible`` and scales its
  ``P(object)`` by ``visible``. The box of a detected target is its full (amodal) box either way,
* box jitter: each coordinate moves by ``N(0, box_jitter * box side)``,
* false positives: ``Poisson(false_positives)`` random boxes a frame, side ``fp_size`` of the image's
  smaller side, scores from ``fp_score``,
* scores: true detections draw ``P(object)`` from ``tp_score`` and ``P(class)`` from ``cls_score``.

All draws use the environment's generator. Real detections fill the first slots in target order, false
positives the slots after them, up to ``max_det``.
"""
from __future__ import annotations

import torch
from tensordict import TensorDictBase

from tracking_rl.transforms.base import ChainTransform
from tracking_rl.transforms.detections import declare_detections


#: how a partly hidden target (``("truth", "visible")`` below 1: out of view or occluded) is detected
PARTIAL_MODES = ("threshold", "proportional")


def _uniform(shape, rng, generator, device):
    lo, hi = rng
    return lo + (hi - lo) * torch.rand(shape, generator=generator, device=device)


class OracleDetectTransform(ChainTransform):
    def __init__(
        self,
        width: int,
        height: int,
        *,
        max_det: int,
        miss_prob: float,
        min_visible: float,
        box_jitter: float,
        false_positives: float,
        fp_size: tuple[float, float],
        tp_score: tuple[float, float],
        fp_score: tuple[float, float],
        cls_score: tuple[float, float],
        num_classes: int = 1,
        partial: str = "threshold",
    ):
        super().__init__(in_keys=[("truth", "boxes"), ("truth", "visible")], out_keys=[("detections", "boxes")])
        for name, p in (("miss_prob", miss_prob), ("min_visible", min_visible)):
            if not 0.0 <= p <= 1.0:
                raise ValueError(f"perception.{name}: expected a probability in [0, 1], got {p}")
        if partial not in PARTIAL_MODES:
            raise ValueError(f"perception.partial: expected one of {PARTIAL_MODES}, got {partial!r}")
        self.partial = partial
        if box_jitter < 0 or false_positives < 0:
            raise ValueError("perception.box_jitter and perception.false_positives must be >= 0")
        self.width, self.height, self.max_det, self.num_classes = width, height, max_det, num_classes
        self.miss_prob, self.min_visible, self.box_jitter = miss_prob, min_visible, box_jitter
        self.false_positives, self.fp_size = false_positives, fp_size
        self.tp_score, self.fp_score, self.cls_score = tp_score, fp_score, cls_score

    def transform_observation_spec(self, observation_spec):
        return declare_detections(observation_spec, self.max_det, self.num_classes)

    def compute(self, td: TensorDictBase, prev_td=None) -> TensorDictBase:
        gen = self.generator
        boxes = td.get(("truth", "boxes"))
        visible = td.get(("truth", "visible"))
        labels = td.get(("targets", "class"))
        b, t = visible.shape
        dev, d = boxes.device, self.max_det
        seen = visible >= max(self.min_visible, 1e-6)
        if self.miss_prob > 0:
            seen = seen & (torch.rand(b, t, generator=gen, device=dev) >= self.miss_prob)
        if self.box_jitter > 0:
            side = torch.cat([boxes[..., 2:] - boxes[..., :2]] * 2, dim=-1)
            boxes = boxes + self.box_jitter * side * torch.randn(b, t, 4, generator=gen, device=dev)
        obj = _uniform((b, t), self.tp_score, gen, dev)
        if self.partial == "proportional":
            seen = seen & (torch.rand(b, t, generator=gen, device=dev) < visible)
            obj = obj * visible
        cls = _uniform((b, t), self.cls_score, gen, dev)

        out_boxes = torch.zeros(b, d, 4, device=dev)
        out_obj, out_cls = torch.zeros(b, d, device=dev), torch.zeros(b, d, device=dev)
        out_lab = torch.zeros(b, d, dtype=torch.long, device=dev)
        out_valid = torch.zeros(b, d, dtype=torch.bool, device=dev)
        n = min(t, d)
        out_boxes[:, :n], out_obj[:, :n], out_cls[:, :n] = boxes[:, :n], obj[:, :n], cls[:, :n]
        out_lab[:, :n], out_valid[:, :n] = labels[:, :n], seen[:, :n]
        if self.false_positives > 0 and d > t:
            k = d - t
            rate = torch.full((b,), float(self.false_positives), device=dev)
            count = torch.poisson(rate, generator=gen).clamp(max=k)
            slot = torch.arange(k, device=dev).expand(b, k)
            fp_valid = slot < count.unsqueeze(-1)
            short = min(self.width, self.height)
            size = _uniform((b, k, 2), self.fp_size, gen, dev) * short
            centre = torch.rand(b, k, 2, generator=gen, device=dev) * torch.tensor([self.width, self.height], device=dev)
            out_boxes[:, t:] = torch.cat([centre - size / 2, centre + size / 2], -1) * fp_valid.unsqueeze(-1)
            out_obj[:, t:] = _uniform((b, k), self.fp_score, gen, dev) * fp_valid
            out_cls[:, t:] = _uniform((b, k), self.cls_score, gen, dev) * fp_valid
            out_lab[:, t:] = (torch.rand(b, k, generator=gen, device=dev) * self.num_classes).long().clamp(max=self.num_classes - 1)
            out_valid[:, t:] = fp_valid
        v = out_valid.unsqueeze(-1)
        td.set(("detections", "boxes"), out_boxes * v)
        td.set(("detections", "obj_prob"), out_obj * out_valid)
        td.set(("detections", "cls_prob"), out_cls * out_valid)
        td.set(("detections", "labels"), out_lab * out_valid)
        td.set(("detections", "valid"), out_valid)
        return td
