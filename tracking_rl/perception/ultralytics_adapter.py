"""``UltralyticsPredictor``: the user's own ultralytics YOLOv8 detect / segment weights as a chain predictor.

Optional: needs ``pip install 'tracking-rl[ultralytics]'`` (``ultralytics`` is imported only when a predictor is
built). Weights are the user's: a path to a trained ``.pt`` checkpoint (``best.pt`` of ``yolo train``) or an
already built ``ultralytics.YOLO`` object. Nothing is downloaded: a missing path raises ``FileNotFoundError``
before ultralytics sees it (ultralytics itself would try to fetch an official model of that name), and
``YOLO_OFFLINE=1`` is set, unless already set, before ultralytics is first imported (no online check, no usage
events).

Conventions (the contract of ``tracking_rl.perception.predictor``):

* Input: ``uint8 [B, 3, H, W]`` **RGB** frames. Ultralytics reads a numpy image as **BGR** ``HWC``, so each frame
  is handed over as ``frame.permute(1, 2, 0)[..., ::-1]`` (a list of ``B`` arrays: one batch); ultralytics
  letterboxes it to ``imgsz`` itself and maps its boxes back to the frame's pixels.
* Scores: YOLOv8 has no separate objectness; it scores each box by its best class probability (the
  ``conf`` of ``result.boxes``). So ``obj_prob = conf`` and ``cls_prob = 1.0`` on valid slots, and the product
  ``obj_prob * cls_prob`` the chain ranks by is that confidence. ``labels`` are ultralytics' class ids.
* Boxes: ``result.boxes.xyxy`` in frame pixels, slots in decreasing ``conf`` (stable), at most ``max_det``;
  invalid slots all zero.
* Masks (segment models, ``segment=True``): predicted with ``retina_masks=True``, so ``result.masks.data`` are
  masks at the frame's own size (not the letterboxed one). Ultralytics has already thresholded them (mask
  logit > 0, i.e. sigmoid > 0.5) and cropped them to the box. ``box_grid_masks`` samples them on the
  ``mask_size x mask_size`` grid spanning each box (``torchvision.ops.roi_align``, ``aligned=True``: pixel ``i``
  covers ``[i, i + 1)``; cell ``(i, j)`` covers ``x1 + [j, j + 1] w / M``, ``y1 + [i, i + 1] h / M``): so
  ``mask_prob`` is the fraction of each cell inside ultralytics' mask (bilinear samples averaged, about the area
  fraction for boxes of ``M`` pixels or more), not the network's sigmoid, and ``masks = mask_prob >= 0.5``.
  A detect model (or ``segment=False``) gives ``segments = False`` and no mask keys. (A segment model drops the
  boxes whose mask came out empty in any case: ultralytics does that itself.)

Other ultralytics detect / segment families (YOLO11, ...) go through the same ``Results``; the tests use YOLOv8.
"""
from __future__ import annotations

import os
from pathlib import Path

import torch
from torchvision.ops import roi_align

INSTALL_HINT = "pip install 'tracking-rl[ultralytics]'"
TASKS = ("detect", "segment")


def _import_ultralytics():
    os.environ.setdefault("YOLO_OFFLINE", "1")
    try:
        import ultralytics  # lazy: the optional tracking-rl[ultralytics] extra
    except ImportError as e:
        raise ImportError(f"UltralyticsPredictor needs the optional ultralytics package: {INSTALL_HINT}") from e
    return ultralytics


def load_yolo(weights):
    """An ``ultralytics.YOLO`` from a checkpoint path, or ``weights`` itself when it is already a model."""
    ultralytics = _import_ultralytics()
    from ultralytics.engine.model import Model  # lazy: the optional tracking-rl[ultralytics] extra

    if isinstance(weights, Model):
        return weights
    if not isinstance(weights, (str, os.PathLike)):
        raise TypeError(f"perception.weights: expected a checkpoint path or an ultralytics.YOLO, "
                        f"got {type(weights).__name__}")
    path = Path(weights).expanduser()
    expected = "a YOLOv8 .pt detect or segment checkpoint (e.g. the best.pt written by `yolo train`)"
    if not path.is_file():
        raise FileNotFoundError(f"perception.weights: {str(path)!r} is not a file; expected {expected}")
    if path.suffix.lower() in (".yaml", ".yml"):
        raise ValueError(f"perception.weights: {str(path)!r} is a model definition (untrained weights); "
                         f"expected {expected}")
    try:
        return ultralytics.YOLO(str(path))
    except Exception as e:
        reason = (str(e).strip().splitlines() or [""])[0]  # ultralytics' own advice (re-download ...) does not apply
        raise ValueError(f"perception.weights: ultralytics could not load {str(path)!r} "
                         f"({type(e).__name__}: {reason}); expected {expected}") from e


def box_grid_masks(full_masks: torch.Tensor, boxes: torch.Tensor, size: int) -> torch.Tensor:
    """Full-frame masks ``[N, H, W]`` (any dtype, values in ``[0, 1]``) and their boxes ``float [N, 4]`` xyxy
    pixels -> ``float32 [N, size, size]`` on the grid spanning each box (module doc; ``roi_align``, aligned)."""
    n = full_masks.shape[0]
    if n == 0:
        return torch.zeros((0, size, size), dtype=torch.float32, device=full_masks.device)
    rois = torch.cat([torch.arange(n, dtype=torch.float32, device=boxes.device)[:, None], boxes.float()], 1)
    out = roi_align(full_masks.float()[:, None], rois.to(full_masks.device), output_size=size, spatial_scale=1.0,
                    sampling_ratio=-1, aligned=True)
    return out[:, 0].clamp_(0.0, 1.0)


class UltralyticsPredictor:
    """An ultralytics YOLOv8 detect / segment model behind the predictor contract (module doc for conventions).

    ``weights``: a checkpoint path or an ``ultralytics.YOLO``; ``max_det``, ``conf``, ``iou``: ultralytics'
    prediction options (detections kept, confidence threshold, NMS IoU); ``imgsz``: inference size (int or
    ``(h, w)``; ``None``: the checkpoint's training size, 640 for a model built from YAML); ``mask_size``: ``M``;
    ``device``: ultralytics' device string (``"cpu"``, ``"cuda:0"``); ``segment``: use the mask head when the
    model has one.
    """

    def __init__(self, weights, *, max_det: int = 16, conf: float = 0.25, iou: float = 0.7, imgsz=None,
                 mask_size: int = 28, device: str = "cpu", segment: bool = True):
        if not 0.0 <= float(conf) <= 1.0:
            raise ValueError(f"perception.conf: expected a confidence in [0, 1], got {conf!r}")
        if not 0.0 < float(iou) <= 1.0:
            raise ValueError(f"perception.iou: expected an NMS IoU in (0, 1], got {iou!r}")
        for name, v in (("max_det", max_det), ("mask_size", mask_size)):
            if not (isinstance(v, int) and v >= 1):
                raise ValueError(f"perception.{name}: expected an integer >= 1, got {v!r}")
        self.model = load_yolo(weights)
        task = getattr(self.model, "task", None)
        if task not in TASKS:
            raise ValueError(f"perception.weights: the model's task is {task!r}, expected one of {TASKS} "
                             f"(a YOLOv8 .pt detect or segment checkpoint)")
        if imgsz is not None:  # ultralytics wants an int or a plain (h, w) sequence, not a Hydra ListConfig
            imgsz = int(imgsz) if isinstance(imgsz, (int, float)) else [int(x) for x in imgsz]
        self.max_det, self.conf, self.iou, self.imgsz = int(max_det), float(conf), float(iou), imgsz
        self.mask_size, self.device = int(mask_size), str(device)
        self.num_classes = len(self.model.names)
        self.segments = bool(segment) and task == "segment"

    @classmethod
    def from_model(cls, model, **kwargs) -> UltralyticsPredictor:
        """The same as the constructor with an already built ``ultralytics.YOLO``."""
        return cls(model, **kwargs)

    def predict_options(self) -> dict:
        """The keyword arguments handed to ``YOLO.predict`` (also for running the model directly, e.g. in a test)."""
        opts = dict(conf=self.conf, iou=self.iou, max_det=self.max_det, device=self.device, verbose=False,
                    retina_masks=self.segments)
        if self.imgsz is not None:
            opts["imgsz"] = self.imgsz
        return opts

    def __call__(self, images: torch.Tensor) -> dict[str, torch.Tensor]:
        if images.dtype != torch.uint8 or images.dim() != 4 or images.shape[1] != 3:
            raise ValueError(f"UltralyticsPredictor: expected uint8 RGB frames [B, 3, H, W], "
                             f"got {images.dtype} {tuple(images.shape)}")
        b, d, m = images.shape[0], self.max_det, self.mask_size
        out = {"boxes": torch.zeros(b, d, 4), "obj_prob": torch.zeros(b, d), "cls_prob": torch.zeros(b, d),
               "labels": torch.zeros(b, d, dtype=torch.int64), "valid": torch.zeros(b, d, dtype=torch.bool)}
        if self.segments:
            out["mask_prob"] = torch.zeros(b, d, m, m)
        if b:
            bgr = images.permute(0, 2, 3, 1).flip(-1).cpu().numpy()  # RGB CHW -> BGR HWC, ultralytics' numpy order
            results = self.model.predict(list(bgr), **self.predict_options())
            for i, r in enumerate(results):
                conf = r.boxes.conf.float().cpu()
                order = torch.sort(conf, descending=True, stable=True).indices[:d]
                k = order.numel()
                boxes = r.boxes.xyxy.float().cpu()[order]
                out["boxes"][i, :k] = boxes
                out["obj_prob"][i, :k] = conf[order]
                out["cls_prob"][i, :k] = 1.0
                out["labels"][i, :k] = r.boxes.cls.cpu()[order].long()
                out["valid"][i, :k] = True
                if self.segments and k and r.masks is not None:
                    out["mask_prob"][i, :k] = box_grid_masks(r.masks.data.cpu()[order], boxes, m)
        if self.segments:
            out["masks"] = out["mask_prob"] >= 0.5
        return {key: v.to(images.device) for key, v in out.items()}
