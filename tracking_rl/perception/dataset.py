"""Labelled frames for detection / instance segmentation, rendered by our own simulator (labels for free).

``render_dataset(...)`` draws seeded, domain-randomised scenes with ``envs.uav_env.UAVTrackingEnv`` (independent
resets, no stepping), renders them with ``tracking_rl.transforms.render.RenderTransform`` and turns the rendered
instance map into per-target boxes, labels and masks; it returns a ``PerceptionDataset``.

Labels (per image, torchvision / torchmetrics detection style, from ``PerceptionDataset[i]``):

* ``"boxes"`` ``float32 [n, 4]`` xyxy pixels, the **modal** box: the tight box of the target's *visible* pixels
  (pixel-edge convention: a mask whose pixels span columns ``c0..c1`` and rows ``r0..r1`` has the box
  ``(c0, r0, c1 + 1, r1 + 1)``), so the box always matches the mask exactly. A detector trained on these boxes
  learns what it can see, which is what instance segmentation needs and what a tracker gets from a detector.
* ``"labels"`` ``int64 [n]``: the target's class (``("targets", "class")`` of the env: 0 .. ``num_classes - 1``;
  with ``num_classes > 1`` the env gives class 0 to target 0 only). No background offset: add 1 for a
  torchvision model that reserves 0 for background (``to_coco`` uses ``category_id = label + 1``).
* ``"masks"`` ``bool [n, H, W]``: ``instance_map == instance_id``; occluder pixels are 0 in the instance map and a
  later-drawn target hides an earlier one, so masks of one image never overlap and never cover an occluder.
* ``"amodal_boxes"`` ``float32 [n, 4]``: the env's ``("truth", "boxes")``, the whole projected footprint's box
  (hidden parts included) clipped to the image.
* ``"visible"`` ``float32 [n]``: the renderer's visible fraction (visible pixels / analytic footprint area).
* ``"instance_ids"`` ``int64 [n]``: the target's value in the instance map (target index + 1).

A target is labelled only when it has at least ``min_visible_px`` visible pixels; smaller remnants stay in the
stored instance map (value > 0) but get no label (treat them as "ignore" if it matters).

Storage: images ``uint8 [N, 3, H, W]`` and instance maps ``uint8 [N, H, W]`` (masks are derived on access, so a
dataset costs 4 bytes per pixel whatever the number of targets); per-target fields are concatenated over images
with ``offsets [N + 1]``. ``save`` / ``load`` use a single ``torch.save`` file of plain tensors and primitives
(``torch.load(weights_only=True)``).
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
import torch
from torch.utils.data import Dataset

from envs.uav_env import UAVTrackingEnv
from tracking_rl.core import atomic
from tracking_rl.perception.files import load_checked
from tracking_rl.transforms.render import RenderTransform

FORMAT = "tracking_rl.perception.dataset"
VERSION = 1
_PER_TARGET = ("boxes", "labels", "instance_ids", "amodal_boxes", "visible")
_KEYS = ("format", "version", "images", "instance_maps", "offsets", *_PER_TARGET, "meta")

#: default renderer variants, one picked per batch: textured ground, flat ground, clean and noisy, with and
#: without target stripes, strong and no brightness jitter (``RenderTransform`` keyword arguments)
DEFAULT_RENDER_VARIANTS: tuple[dict[str, Any], ...] = (
    {"background": "texture", "brightness_jitter": 0.3, "noise_std": 4.0, "target_texture": True},
    {"background": "texture", "brightness_jitter": 0.45, "noise_std": 10.0, "target_texture": False},
    {"background": "flat", "brightness_jitter": 0.3, "noise_std": 3.0, "target_texture": True},
    {"background": "texture", "brightness_jitter": 0.0, "noise_std": 0.0, "target_texture": True},
)


class DatasetFormatError(ValueError):
    """A file is not a ``PerceptionDataset`` of the expected format / version / keys."""


class PerceptionDataset(Dataset):
    """Rendered frames and their labels; ``ds[i] -> (image uint8 [3, H, W], target dict)`` (see the module doc).

    Build it with ``render_dataset`` or ``PerceptionDataset.load``; the constructor takes the stored tensors:
    ``images`` ``uint8 [N, 3, H, W]``, ``instance_maps`` ``uint8 [N, H, W]``, ``offsets`` ``int64 [N + 1]``
    (targets of image ``i`` are rows ``offsets[i]:offsets[i + 1]`` of the per-target tensors) and the per-target
    ``boxes`` / ``amodal_boxes`` ``float32 [M, 4]``, ``labels`` / ``instance_ids`` ``int64 [M]``, ``visible``
    ``float32 [M]``; ``meta`` a dict of primitives (the generator's arguments, ``num_classes``).
    """

    def __init__(self, images, instance_maps, offsets, boxes, labels, instance_ids, amodal_boxes, visible, meta=None):
        n = images.shape[0]
        if images.dtype != torch.uint8 or images.dim() != 4 or images.shape[1] != 3:
            raise ValueError(f"PerceptionDataset.images: expected uint8 [N, 3, H, W], got {images.dtype} {tuple(images.shape)}")
        if instance_maps.shape != (n, *images.shape[2:]):
            raise ValueError(f"PerceptionDataset.instance_maps: expected [N, H, W] = {(n, *images.shape[2:])}, "
                             f"got {tuple(instance_maps.shape)}")
        if offsets.shape != (n + 1,) or int(offsets[0]) != 0 or int(offsets[-1]) != boxes.shape[0]:
            raise ValueError(f"PerceptionDataset.offsets: expected [N + 1] from 0 to {boxes.shape[0]}, got {offsets.tolist()[:8]}...")
        self.images = images
        self.instance_maps = instance_maps
        self.offsets = offsets.long()
        self.boxes = boxes.float()
        self.labels = labels.long()
        self.instance_ids = instance_ids.long()
        self.amodal_boxes = amodal_boxes.float()
        self.visible = visible.float()
        self.meta = dict(meta or {})

    # ------------------------------------------------------------------ Dataset API
    def __len__(self) -> int:
        return self.images.shape[0]

    def num_targets(self, i: int) -> int:
        return int(self.offsets[i + 1] - self.offsets[i])

    def target(self, i: int) -> dict[str, torch.Tensor]:
        """The label dict of image ``i`` (module doc), masks included."""
        a, b = int(self.offsets[i]), int(self.offsets[i + 1])
        ids = self.instance_ids[a:b]
        masks = self.instance_maps[i].unsqueeze(0) == ids.to(torch.uint8)[:, None, None]
        return {
            "boxes": self.boxes[a:b].clone(), "labels": self.labels[a:b].clone(), "masks": masks,
            "amodal_boxes": self.amodal_boxes[a:b].clone(), "visible": self.visible[a:b].clone(),
            "instance_ids": ids.clone(),
        }

    def __getitem__(self, i: int):
        if not -len(self) <= i < len(self):
            raise IndexError(f"PerceptionDataset: index {i} out of range for {len(self)} images")
        i = i % len(self)
        return self.images[i], self.target(i)

    @staticmethod
    def collate(batch: Sequence[tuple[torch.Tensor, dict]]):
        """``DataLoader`` ``collate_fn``: ``(images uint8 [B, 3, H, W], [target dict] * B)``."""
        images, targets = zip(*batch)
        return torch.stack(images), list(targets)

    # ------------------------------------------------------------------ files
    def state(self) -> dict[str, Any]:
        return {
            "format": FORMAT, "version": VERSION, "images": self.images, "instance_maps": self.instance_maps,
            "offsets": self.offsets, "boxes": self.boxes, "labels": self.labels, "instance_ids": self.instance_ids,
            "amodal_boxes": self.amodal_boxes, "visible": self.visible, "meta": self.meta,
        }

    def save(self, path: str | Path) -> Path:
        """Write the dataset to ``path`` (one ``torch.save`` file, parent folders created); returns the path."""
        return atomic.save_torch(path, self.state())

    @classmethod
    def load(cls, path: str | Path) -> "PerceptionDataset":
        """Read a file written by ``save``.

        Raises ``FileNotFoundError`` when ``path`` does not exist and ``DatasetFormatError`` (a ``ValueError``)
        when it cannot be read as a ``torch.save`` file or is not a dataset of format ``FORMAT`` version
        ``VERSION`` with every expected key; both messages name the path.
        """
        state = load_checked(path, fmt=FORMAT, version=VERSION, keys=_KEYS, who="PerceptionDataset.load",
                             kind="dataset file", error=DatasetFormatError)
        try:
            return cls(**{k: state[k] for k in _KEYS if k not in ("format", "version")})
        except (ValueError, AttributeError, TypeError) as err:
            raise DatasetFormatError(f"PerceptionDataset.load: {str(path)!r} holds inconsistent tensors ({err})") from err


# ---------------------------------------------------------------------------------------------- generator
def _int_range(name: str, value, lo_min: int) -> tuple[int, int]:
    lo, hi = (value, value) if isinstance(value, int) else tuple(value)
    if not (isinstance(lo, int) and isinstance(hi, int) and lo_min <= lo <= hi):
        raise ValueError(f"render_dataset.{name}: expected an integer range {lo_min} <= lo <= hi, got {value!r}")
    return lo, hi


def _float_range(name: str, value, lo_min: float) -> tuple[float, float]:
    lo, hi = (float(value), float(value)) if isinstance(value, (int, float)) else (float(value[0]), float(value[1]))
    if not lo_min < lo <= hi:
        raise ValueError(f"render_dataset.{name}: expected a range {lo_min} < lo <= hi, got {value!r}")
    return lo, hi


def _randint(gen: torch.Generator, lo: int, hi: int) -> int:
    return int(torch.randint(lo, hi + 1, (), generator=gen))


def _uniform(gen: torch.Generator, lo: float, hi: float) -> float:
    return lo + (hi - lo) * float(torch.rand((), generator=gen))


def extract_labels(instance_map: torch.Tensor, classes: torch.Tensor, amodal: torch.Tensor, visible: torch.Tensor,
                   min_visible_px: int):
    """Per-target labels of a batch of frames from the rendered instance map.

    ``instance_map`` ``uint8 [B, H, W]`` (0 background, ``k + 1`` target ``k``), ``classes`` ``[B, T]``,
    ``amodal`` ``[B, T, 4]`` (the env's truth boxes), ``visible`` ``[B, T]``. Returns ``(counts [B], boxes,
    labels, instance_ids, amodal_boxes, visible)``, the per-target tensors concatenated over frames in order.
    A target is kept when it has ``>= max(1, min_visible_px)`` pixels; its box is its pixels' tight box.
    """
    b, h, w = instance_map.shape
    t = classes.shape[1]
    ids = torch.arange(1, t + 1, dtype=torch.uint8)
    onehot = instance_map.unsqueeze(1) == ids[None, :, None, None]  # [B, T, H, W]
    px = onehot.flatten(2).sum(-1)  # [B, T]
    keep = px >= max(1, int(min_visible_px))
    cols, rows = onehot.any(2), onehot.any(3)  # [B, T, W], [B, T, H]
    xr, yr = torch.arange(w), torch.arange(h)
    big = max(w, h) + 1
    x0 = torch.where(cols, xr, big).amin(-1)
    x1 = torch.where(cols, xr, -1).amax(-1) + 1
    y0 = torch.where(rows, yr, big).amin(-1)
    y1 = torch.where(rows, yr, -1).amax(-1) + 1
    boxes = torch.stack([x0, y0, x1, y1], -1).float()
    inst = ids.long().expand(b, t)
    return (keep.sum(-1), boxes[keep], classes.long()[keep], inst[keep], amodal.float()[keep], visible.float()[keep])


def _check_dataset_args(num_frames, batch, targets, occluders, altitude, occluder_height, render_variants):
    """``(targets, occluders, altitude)`` ranges of :func:`render_dataset`'s arguments, checked (``ValueError``)."""
    if not (isinstance(num_frames, int) and num_frames >= 1):
        raise ValueError(f"render_dataset.num_frames: expected an integer >= 1, got {num_frames!r}")
    if not (isinstance(batch, int) and batch >= 1):
        raise ValueError(f"render_dataset.batch: expected an integer >= 1, got {batch!r}")
    t_range = _int_range("targets", targets, 1)
    if t_range[1] > 254:
        raise ValueError(f"render_dataset.targets: the uint8 instance map holds at most 254 targets, got {targets!r}")
    k_range = _int_range("occluders", occluders, 0)
    alt = _float_range("altitude", altitude, 0.0)
    if k_range[1] > 0 and alt[0] <= occluder_height[1]:
        raise ValueError(f"render_dataset.altitude: expected altitudes above the highest occluder "
                         f"(occluder_height[1] = {occluder_height[1]} m), got {altitude!r}")
    if not render_variants:
        raise ValueError("render_dataset.render_variants: expected at least one RenderTransform option dict")
    return t_range, k_range, alt


def _draw_batch(gen, b, t_range, k_range, alt, variants, num_classes, width, height, hfov_deg, occluder_radius,
                occluder_height, half_tan):
    """One batch's draws from ``gen`` (targets, occluders, altitude sub-range, variant, env seed, in that order):
    ``(env config, variant, record)``; the discs spread over about the ground visible from the higher altitude."""
    n_t = _randint(gen, *t_range)
    n_k = _randint(gen, *k_range)
    a1, a2 = sorted((_uniform(gen, *alt), _uniform(gen, *alt)))
    variant = variants[_randint(gen, 0, len(variants) - 1)]
    env_seed = int(torch.randint(0, 2**31 - 1, (), generator=gen))
    cfg = {
        "num_envs": b,
        "targets": {"num": n_t, "num_classes": num_classes},
        "camera": {"width": width, "height": height, "hfov_deg": hfov_deg},
        "uav": {"z_min": alt[0], "z_max": alt[1] + 1.0, "init_altitude": [a1, a2]},
        "occluders": {"num": n_k, "placement": "uniform", "clear_at_reset": False,
                      "radius": list(occluder_radius), "height": list(occluder_height),
                      "spread": max(1e-3, 0.8 * a2 * half_tan)},
    }
    record = {"frames": b, "targets": n_t, "occluders": n_k, "altitude": [a1, a2],
              "variant": variants.index(variant), "env_seed": env_seed}
    return cfg, variant, record


def _render_batch(cfg: dict, env_seed: int, variant: dict, renderers: dict):
    """The rendered reset of a ``UAVTrackingEnv(cfg, seed=env_seed)``; the renderer of ``variant`` is built once
    (``renderers`` caches it: the camera, hence R and K, is the same for every batch) and its noise follows this
    env's generator."""
    env = UAVTrackingEnv(cfg, seed=env_seed)
    td = env.reset()
    key = tuple(sorted(variant.items()))
    if key not in renderers:
        renderers[key] = RenderTransform.from_env(env, **variant)
    render = renderers[key]
    render.generator = env.generator
    return render.forward(td)


def render_dataset(
    num_frames: int,
    width: int,
    height: int,
    seed: int,
    *,
    targets: int | tuple[int, int] = (1, 8),
    occluders: int | tuple[int, int] = (0, 3),
    altitude: float | tuple[float, float] = (6.0, 25.0),
    num_classes: int = 1,
    batch: int = 64,
    min_visible_px: int = 20,
    hfov_deg: float = 90.0,
    occluder_radius: tuple[float, float] = (1.0, 2.0),
    occluder_height: tuple[float, float] = (1.0, 2.5),
    render_variants: Sequence[Mapping[str, Any]] = DEFAULT_RENDER_VARIANTS,
    num_textures: int = 8,
) -> PerceptionDataset:
    """Render ``num_frames`` labelled ``width x height`` frames, reproducibly from ``seed`` alone.

    Frames are made ``batch`` at a time; each batch is one freshly built ``UAVTrackingEnv`` (``num_envs = batch``,
    the last batch smaller) with its own randomised configuration, all drawn from a ``torch.Generator`` seeded
    with ``seed`` (the env is seeded from it too, and its world generator drives the renderer's noise):

    * ``targets``: number of targets per scene, an integer range ``[lo, hi]`` (or one integer), drawn per batch;
      target 0 lies at a random image offset (``uav.init_offset``), the others within half an altitude of it, so
      some leave the image and the labelled count varies per frame as well.
    * ``occluders``: number of occluder discs (table tops, drawn above the targets), an integer range drawn per
      batch; placed uniformly (``placement="uniform"``) over about the visible ground around target 0, without
      ``clear_at_reset``, so targets are partly and fully hidden.
    * ``altitude``: camera altitude range in metres (the scale: a target's size in pixels is about
      ``focal * length / altitude``); each batch draws a sub-range ``[a, b]`` of it and each frame an altitude
      uniformly in that sub-range. Must lie above ``occluder_height[1]`` when there can be occluders.
    * ``num_classes``: the env's ``targets.num_classes`` (labels 0 .. num_classes - 1).
    * ``batch``: frames per env / per randomised configuration (also the granularity of the per-batch draws).
    * ``min_visible_px``: a target with fewer visible pixels gets no label (see the module doc).
    * ``hfov_deg``: the camera's horizontal field of view (degrees).
    * ``occluder_radius`` / ``occluder_height``: the discs' radius and height ranges (metres).
    * ``render_variants``: ``RenderTransform`` keyword dicts (``background``, ``brightness_jitter``,
      ``noise_std``, ``target_texture``); one is picked per batch. Brightness within a variant varies per frame
      (a hash of the scene seed), the ground texture and its offset too.
    * ``num_textures``: ground textures per renderer (``RenderTransform.num_textures``, unless a variant sets it).

    Returns a ``PerceptionDataset``; its ``meta`` records these arguments and, under ``"batches"``, each batch's
    draws (first frame, frame count, targets, occluders, altitude sub-range, variant index, env seed).
    """
    t_range, k_range, alt = _check_dataset_args(num_frames, batch, targets, occluders, altitude, occluder_height,
                                                render_variants)
    variants = [dict({"num_textures": num_textures}, **v) for v in render_variants]

    gen = torch.Generator().manual_seed(int(seed))
    renderers: dict[tuple, Any] = {}
    half_tan = math.tan(math.radians(hfov_deg) / 2)  # ground half-width over altitude, horizontally
    out = {k: [] for k in ("images", "instance_maps", "counts", *_PER_TARGET)}
    done, records = 0, []
    while done < num_frames:
        b = min(batch, num_frames - done)
        cfg, variant, record = _draw_batch(gen, b, t_range, k_range, alt, variants, num_classes, width, height,
                                           hfov_deg, occluder_radius, occluder_height, half_tan)
        records.append({"first": done, **record})
        td = _render_batch(cfg, record["env_seed"], variant, renderers)
        inst = td.get(("truth", "instance_map"))
        counts, *per_target = extract_labels(inst, td.get(("targets", "class")), td.get(("truth", "boxes")),
                                             td.get(("truth", "visible")), min_visible_px)
        out["images"].append(td.get("pixels").contiguous())
        out["instance_maps"].append(inst.contiguous())
        out["counts"].append(counts)
        for k, v in zip(_PER_TARGET, per_target):
            out[k].append(v)
        done += b

    meta = {
        "num_frames": num_frames, "width": width, "height": height, "seed": int(seed), "targets": list(t_range),
        "occluders": list(k_range), "altitude": list(alt), "num_classes": num_classes, "batch": batch,
        "min_visible_px": min_visible_px, "hfov_deg": hfov_deg, "occluder_radius": list(occluder_radius),
        "occluder_height": list(occluder_height), "render_variants": [dict(v) for v in variants],
        "batches": records,
    }
    return _assemble(out, meta)


def _assemble(out: dict, meta: dict) -> PerceptionDataset:
    """The ``PerceptionDataset`` of the per-batch lists ``out`` (frames and per-target labels, concatenated in order;
    the frames' label offsets from their counts)."""
    counts = torch.cat(out["counts"])
    offsets = torch.cat([torch.zeros(1, dtype=torch.long), counts.cumsum(0)])
    return PerceptionDataset(
        torch.cat(out["images"]), torch.cat(out["instance_maps"]), offsets,
        boxes=torch.cat(out["boxes"]), labels=torch.cat(out["labels"]), instance_ids=torch.cat(out["instance_ids"]),
        amodal_boxes=torch.cat(out["amodal_boxes"]), visible=torch.cat(out["visible"]), meta=meta,
    )


# ---------------------------------------------------------------------------------------------- COCO
def mask_to_rle(mask: torch.Tensor | np.ndarray) -> dict[str, Any]:
    """Uncompressed COCO RLE of a 2-D mask: ``{"counts": [...], "size": [h, w]}``.

    Pixels are read in column-major (Fortran) order, as COCO / pycocotools do; ``counts`` alternates runs of
    0s and 1s starting with 0s (a leading 0 when the first pixel is set). pycocotools reads it with
    ``frPyObjects`` (its ``annToRLE`` does so for a ``segmentation`` whose ``counts`` is a list).
    """
    m = np.asarray(mask, dtype=bool)
    h, w = m.shape
    flat = m.reshape(-1, order="F")
    change = np.flatnonzero(flat[1:] != flat[:-1]) + 1
    bounds = np.concatenate([[0], change, [flat.size]])
    runs = np.diff(bounds).tolist()
    if flat.size and flat[0]:
        runs = [0] + runs
    return {"counts": [int(r) for r in runs], "size": [int(h), int(w)]}


def to_coco(dataset: PerceptionDataset, file_pattern: str = "{:06d}.png") -> dict[str, Any]:
    """COCO ground truth of ``dataset``: ``{"info", "images", "annotations", "categories"}``.

    Image ``i`` has id ``i + 1`` and file name ``file_pattern.format(i)`` (the frames are not written out here);
    annotation ids count from 1 over the images in order. ``bbox`` is the modal box as ``[x, y, w, h]`` (pixel
    edges), ``area`` the mask's pixel count, ``iscrowd`` 0, ``segmentation`` the uncompressed RLE of the mask
    (``mask_to_rle``: column-major runs), ``category_id = label + 1`` (COCO ids start at 1). Extra fields:
    ``amodal_bbox`` (``[x, y, w, h]``) and ``visible``.
    """
    h, w = dataset.images.shape[2:]
    num_classes = int(dataset.meta.get("num_classes", int(dataset.labels.max()) + 1 if len(dataset.labels) else 1))
    names = ["target"] if num_classes == 1 else [f"target_{c}" for c in range(num_classes)]
    images, annotations = [], []
    for i in range(len(dataset)):
        images.append({"id": i + 1, "width": int(w), "height": int(h), "file_name": file_pattern.format(i)})
        tgt = dataset.target(i)
        for box, label, mask, amodal, vis in zip(tgt["boxes"].tolist(), tgt["labels"].tolist(), tgt["masks"],
                                                 tgt["amodal_boxes"].tolist(), tgt["visible"].tolist()):
            annotations.append({
                "id": len(annotations) + 1, "image_id": i + 1, "category_id": int(label) + 1,
                "bbox": [box[0], box[1], box[2] - box[0], box[3] - box[1]], "area": float(mask.sum()),
                "iscrowd": 0, "segmentation": mask_to_rle(mask.numpy()),
                "amodal_bbox": [amodal[0], amodal[1], amodal[2] - amodal[0], amodal[3] - amodal[1]], "visible": vis,
            })
    return {
        "info": {"description": "tracking_rl.perception rendered frames", **{k: dataset.meta[k] for k in
                 ("seed", "num_frames", "width", "height") if k in dataset.meta}},
        "images": images, "annotations": annotations,
        "categories": [{"id": c + 1, "name": n, "supercategory": "vehicle"} for c, n in enumerate(names)],
    }
