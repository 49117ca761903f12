"""A batched multi-target scene for MOT, simulated directly in the image plane (pixels).

A nadir camera at a fixed altitude maps the ground plane to the image by a constant scale (pinhole model with
the optical axis along the plane normal: ``u = f X / Z + c``), so ground motion at constant speed is image motion at
constant speed and the scene can be simulated in pixels without a 3-D world. This is the setting of the seed's
simulation (``../shared/seeds/nisd_yolov8_nis_dddqn_uav_mot.txt``, Table 4: 10 objects of 100 x 100 pixels moving
at 10 pixels/frame, 20% object occlusion, 100 frames).

* **Targets**: ``num_targets`` slots. At frame 1 every slot holds a target with its centre uniform in the image and
  a uniform heading. Each frame a target turns by ``N(0, turn_std_deg)`` (heading random walk) and moves
  ``speed_px`` along its heading. A target whose box no longer overlaps the image has left for good: its slot
  gets, in the same frame, a new target with a new id entering from a uniform point on the image border, heading
  inwards (within ``entry_spread_deg`` of the inward normal), its box overlapping the image by ``speed_px`` (1 px
  for parked targets, ``speed_px`` 0). So the number of targets in view is exactly ``num_targets`` in every frame
  and ids are never reused. Paths are independent, so targets cross and hide each other's boxes (no target-target
  occlusion is modelled in ``visibility``: it is the MOTChallenge *static-occluder and image-border* visible
  fraction).
* **Occluders**: ``occluders.count`` static axis-aligned rectangles per sequence (canopies, bridges) with sizes
  uniform in ``occluders.size_px`` and centres uniform in the image.
* **Visibility** of a box: the fraction of a ``visibility_grid x visibility_grid`` grid of sample points (cell
  centres over the amodal box) that lie inside the image and under no occluder (:func:`box_visibility`).
* **Camera ego-motion** (``ego``, off by default: every std 0). Targets and occluders live in a *world* frame, the
  image plane of frame 1; frame ``t`` sees the world through a similarity ``T_t`` (:func:`camera_path`, stored as
  ``SceneBatch.camera``), ``T_t(x) = s_t R(theta_t) (x - c) + c + d_t`` with ``c`` the image centre, ``T_1`` the
  identity. A ground-truth box is the axis-aligned bounding box of the image of its world box's 4 corners (exact
  for ``theta = 0``; with roll it is the amodal box an annotator would draw around the rotated target); the
  visible fraction maps the world box's sample points through ``T_t`` for the in-image test and tests them against
  the occluders in the world (a similarity preserves containment); a target leaves when its image box no longer
  overlaps the image, and an entering one is placed at the image border as above and mapped back to the world
  (``T_t^-1``). The detections, drawn from the ground-truth boxes, follow. The scene renders no pixels.

Randomness: sequence ``k`` of ``simulate(cfg, n, seed)`` draws everything from its own ``torch.Generator`` seeded
from ``(seed, k)`` (:func:`sequence_seed`), in a fixed order and fixed shapes, so it does not depend on ``n``; the
simulation itself is then batched over sequences x targets (a Python loop over frames only). The camera's draws
come last and only when ``ego`` is on, so turning the ego-motion on leaves every other draw (the world's) as it was
and leaving it off reproduces the static camera's scenes bit for bit.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from envs.config import ConfigError, as_container, build_dataclass, requirement
from tracking_rl.core import schema as S
from tracking_rl.data.sequence import Sequence
from tracking_rl.data.tracks import Tracks

PREFIX = "scene.mot"


#: scene.mot.occluders: the schema's (its keys and defaults)
MOTOccluderConfig = S.MOTOccluders
#: scene.mot.ego: the schema's (its keys and defaults)
MOTEgoConfig = S.MOTEgo


def ego_on(ego: S.MOTEgo) -> bool:
    """Whether the camera moves (any of ``ego``'s stds is positive)."""
    return ego.translation_std > 0 or ego.rotation_std > 0 or ego.scale_std > 0


@dataclass
class MOTSceneConfig(S.MOTSceneParams):
    """The image-plane MOT scene: the schema's ``scene.mot`` (its keys and defaults, the ``table4`` preset of
    :data:`PRESETS`), built from a mapping and checked. Its pairs are tuples. ``burst`` is not the simulator's: the
    detector's miss bursts in this scene, read and checked by ``tracking_rl.mot.detections.BurstConfig``."""

    def __post_init__(self):
        if isinstance(self.size_px, list):
            self.size_px = tuple(self.size_px)
        o = self.occluders
        if isinstance(o.size_px, list):
            o.size_px = tuple(tuple(r) if isinstance(r, list) else r for r in o.size_px)

    @classmethod
    def from_dict(cls, node: Mapping[str, Any] | MOTSceneConfig | None = None, prefix: str = PREFIX) -> MOTSceneConfig:
        """Build and validate from a (nested) mapping or an OmegaConf node; unknown keys raise ``ConfigError``."""
        if isinstance(node, MOTSceneConfig):
            return node.validate(prefix)
        return build_dataclass(cls, as_container(node), prefix, _scene_value).validate(prefix)

    def validate(self, prefix: str = PREFIX) -> MOTSceneConfig:
        """Raise ``ConfigError`` naming ``<prefix>.<key>`` and what was expected for any out-of-range value."""
        need = requirement(prefix)

        def is_int(v) -> bool:
            return isinstance(v, (int, np.integer)) and not isinstance(v, bool)

        for key in ("width", "height", "frames", "num_targets", "visibility_grid"):
            v = getattr(self, key)
            need(is_int(v) and v >= 1, key, "an integer >= 1", v)
        need(len(self.size_px) == 2 and all(s > 0 for s in self.size_px), "size_px", "a positive [w, h] in pixels",
             self.size_px)
        need(0 <= self.size_jitter < 1, "size_jitter", "a fraction in [0, 1)", self.size_jitter)
        need(self.speed_px >= 0, "speed_px", "a speed >= 0 in pixels/frame", self.speed_px)
        need(self.turn_std_deg >= 0, "turn_std_deg", "a heading std >= 0 (degrees/frame)", self.turn_std_deg)
        need(0 <= self.entry_spread_deg < 90, "entry_spread_deg", "an angle in [0, 90) degrees", self.entry_spread_deg)
        need(0 <= self.gt_min_visible <= 1, "gt_min_visible", "a fraction in [0, 1]", self.gt_min_visible)
        o = self.occluders
        need(is_int(o.count) and o.count >= 0, "occluders.count", "an integer >= 0", o.count)
        need(len(o.size_px) == 2 and all(len(r) == 2 and 0 < r[0] <= r[1] for r in o.size_px), "occluders.size_px",
             "[[w_lo, w_hi], [h_lo, h_hi]] with 0 < lo <= hi (pixels)", o.size_px)
        e = self.ego
        for key, unit in (("translation_std", "pixels/frame"), ("rotation_std", "radians/frame"),
                          ("scale_std", "log-scale/frame")):
            v = getattr(e, key)
            need(_real(v) and v >= 0, f"ego.{key}", f"a std >= 0 ({unit})", v)
        need(_real(e.correlation) and 0 <= e.correlation < 1, "ego.correlation",
             "a lag-1 autocorrelation in [0, 1)", e.correlation)
        return self


def _real(v) -> bool:
    """A finite real number (not a bool)."""
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool) and math.isfinite(v)


def _pair(value, key: str) -> tuple[float, float]:
    try:
        out = tuple(float(x) for x in value)
    except (TypeError, ValueError) as err:
        raise ConfigError(f"{key}: expected a pair of numbers, got {value!r}") from err
    if len(out) != 2:
        raise ConfigError(f"{key}: expected a pair of numbers, got {value!r}")
    return out


def _scene_value(cls, key: str, value, full: str):
    """Scene values: ``size_px`` pairs (``[[w_lo, w_hi], [h_lo, h_hi]]`` for occluders), numbers elsewhere."""
    if key == "size_px" and cls is MOTOccluderConfig:
        try:
            value = tuple(_pair(r, full) for r in value)
        except TypeError as err:
            raise ConfigError(f"{full}: expected [[w_lo, w_hi], [h_lo, h_hi]], got {value!r}") from err
        if len(value) != 2:
            raise ConfigError(f"{full}: expected [[w_lo, w_hi], [h_lo, h_hi]], got {value!r}")
        return value
    if key == "size_px":
        return _pair(value, full)
    if isinstance(value, str):
        raise ConfigError(f"{full}: expected a number, got {value!r}")
    return value


#: named configs. ``table4``: the seed's Table 4 (10 objects, 100 x 100 px, 10 px/frame, 100 frames, 20% object
#: occlusion read as the share of in-view target-frames with visibility < 0.5: 0.208 measured over 50 sequences of
#: seed 0, of which 0.136 from the image border alone (entering / leaving targets) and 0.072 from the 4 occluders);
#: ``crowd100``: 100 smaller targets on a full-HD image, for speed benchmarks (share 0.193, same measure).
PRESETS: dict[str, dict[str, Any]] = {
    "table4": {},
    "crowd100": {"width": 1920, "height": 1080, "num_targets": 100, "size_px": (40.0, 40.0), "size_jitter": 0.2,
                 "speed_px": 8.0, "occluders": {"count": 22, "size_px": ((80.0, 200.0), (80.0, 200.0))}},
}


def preset(name: str, **overrides) -> MOTSceneConfig:
    """The :data:`PRESETS` config ``name`` with top-level ``overrides`` (validated)."""
    if name not in PRESETS:
        raise ConfigError(f"{PREFIX}: unknown preset {name!r}; expected one of {sorted(PRESETS)}")
    return MOTSceneConfig.from_dict({**PRESETS[name], **overrides})


# --------------------------------------------------------------------------------------------- geometry
def box_visibility(boxes_xyxy: torch.Tensor, occluders_xyxy: torch.Tensor, width: float, height: float,
                   grid: int = 8, transform: torch.Tensor | None = None) -> torch.Tensor:
    """Visible fraction of each box: the share of ``grid x grid`` sample points (cell centres of the box) that are
    inside the image ``[0, width) x [0, height)`` and inside no occluder (half-open ``[x1, x2) x [y1, y2)``).

    ``boxes_xyxy [..., T, 4]``, ``occluders_xyxy [..., K, 4]`` (same leading shape; ``K`` may be 0) -> ``[..., T]``.
    Vectorised over leading dims x targets x points x occluders. A point ``(x_i, y_j)`` is under occluder ``k`` iff
    its column is inside the occluder's x-range and its row inside its y-range, so the number of occluders over
    every point is one batched product of the per-axis indicators, ``sum_k [x_i in X_k] [y_j in Y_k]``.

    ``transform [..., 2, 3]`` (a camera's world-to-image map ``x -> A[:, :2] x + A[:, 2]``, see :func:`camera_path`):
    the boxes and occluders are in the world; a point is in the image iff its image ``T(x_i, y_j)`` is in
    ``[0, width) x [0, height)``, and under occluder ``k`` as above, in the world (a similarity preserves
    containment). ``None``: the identity (the image is the world), computed as without a transform.
    """
    steps = (torch.arange(grid, dtype=boxes_xyxy.dtype, device=boxes_xyxy.device) + 0.5) / grid
    x1, y1, x2, y2 = boxes_xyxy.unbind(-1)
    px = x1[..., None] + (x2 - x1)[..., None] * steps  # [..., T, G] sample columns
    py = y1[..., None] + (y2 - y1)[..., None] * steps  # [..., T, G] sample rows
    if transform is None:
        visible = (((py >= 0) & (py < height))[..., :, None] & ((px >= 0) & (px < width))[..., None, :])  # [., T, G, G]
    else:
        a = transform[..., None, None, None, :, :]  # [..., 1, 1, 1, 2, 3] over targets x rows x columns
        cx, ry = px[..., None, :], py[..., :, None]  # [..., T, 1, G] columns, [..., T, G, 1] rows
        u = a[..., 0, 0] * cx + a[..., 0, 1] * ry + a[..., 0, 2]  # [..., T, G rows, G cols] image points
        v = a[..., 1, 0] * cx + a[..., 1, 1] * ry + a[..., 1, 2]
        visible = (u >= 0) & (u < width) & (v >= 0) & (v < height)
    if occluders_xyxy.shape[-2]:
        o = occluders_xyxy[..., None, None, :, :]  # [..., 1, 1, K, 4]
        in_x = (px[..., None] >= o[..., 0]) & (px[..., None] < o[..., 2])  # [..., T, G, K]
        in_y = (py[..., None] >= o[..., 1]) & (py[..., None] < o[..., 3])
        over = in_y.to(boxes_xyxy.dtype) @ in_x.to(boxes_xyxy.dtype).transpose(-1, -2)  # [..., T, G rows, G cols]
        visible &= over == 0
    return visible.to(boxes_xyxy.dtype).flatten(-2).mean(-1)


def overlaps_image(boxes_xyxy: torch.Tensor, width: float, height: float) -> torch.Tensor:
    """Whether each box has a positive-area overlap with the image ``[0, width] x [0, height]``."""
    x1, y1, x2, y2 = boxes_xyxy.unbind(-1)
    return (x2 > 0) & (x1 < width) & (y2 > 0) & (y1 < height)


def apply_transform(transform: torch.Tensor, points: torch.Tensor) -> torch.Tensor:
    """``T(x) = A[:, :2] x + A[:, 2]`` of ``points [..., 2]`` by ``transform [..., 2, 3]`` (leading dims
    broadcast)."""
    return (transform[..., :2] @ points[..., None])[..., 0] + transform[..., 2]


def invert_transform(transform: torch.Tensor) -> torch.Tensor:
    """The inverse ``[..., 2, 3]`` of an invertible affine ``[..., 2, 3]``: ``x = M^-1 (y - b)``."""
    m_inv = torch.linalg.inv(transform[..., :2])
    return torch.cat([m_inv, -(m_inv @ transform[..., 2:])], dim=-1)


def transform_boxes(transform: torch.Tensor, boxes_xyxy: torch.Tensor) -> torch.Tensor:
    """The axis-aligned bounding box ``[..., S, 4]`` of the images of each box's 4 corners under ``transform [...,
    2, 3]`` (one per leading index, shared over the ``S`` boxes). The image of a box centred at ``x`` is centred at
    ``T(x)`` exactly (its corners are symmetric about the centre), with sides ``s (|cos theta| w + |sin theta| h)``,
    ``s (|sin theta| w + |cos theta| h)`` for ``T = s R(theta) x + b``."""
    x1, y1, x2, y2 = boxes_xyxy.unbind(-1)
    corners = torch.stack([torch.stack([x1, y1], -1), torch.stack([x2, y1], -1), torch.stack([x2, y2], -1),
                           torch.stack([x1, y2], -1)], dim=-2)  # [..., S, 4, 2]
    img = apply_transform(transform[..., None, None, :, :], corners)
    return torch.cat([img.amin(-2), img.amax(-2)], dim=-1)


def camera_path(normals: torch.Tensor, ego: S.MOTEgo, width: float, height: float) -> torch.Tensor:
    """The camera's world-to-image similarities ``[B, F, 2, 3]`` from standard normals ``[B, F, 4]``.

    The 4 camera velocities ``u_t = (d drift_x, d drift_y, d theta, d log s)`` per frame (pixels/frame,
    pixels/frame, radians/frame, 1/frame) are stationary AR(1) (discrete Ornstein-Uhlenbeck) processes,
    ``u_1 = sigma n_1``, ``u_t = phi u_(t-1) + sqrt(1 - phi^2) sigma n_t`` with ``sigma = (translation_std,
    translation_std, rotation_std, scale_std)`` and ``phi = correlation``, so ``std u_t = sigma`` and
    ``corr(u_t, u_(t+k)) = phi^k`` on every frame. The pose is their sum from the identity,
    ``p_1 = 0``, ``p_t = p_(t-1) + u_t`` (``p = (d_x, d_y, theta, log s)``), and
    ``T_t(x) = s_t R(theta_t) (x - c) + c + d_t`` with ``c = (width, height) / 2``: the image drifts by ``d``,
    rolls by ``theta`` about its centre and zooms by ``s = Z_1 / Z_t`` (a nadir camera's altitude change).
    """
    b, f = normals.shape[:2]
    sigma = torch.tensor([ego.translation_std, ego.translation_std, ego.rotation_std, ego.scale_std],
                         dtype=torch.float64)
    phi = float(ego.correlation)
    innov = math.sqrt(1.0 - phi * phi)
    u = sigma * normals[:, 0]
    pose = torch.zeros(b, f, 4, dtype=torch.float64)
    for t in range(1, f):
        u = phi * u + innov * sigma * normals[:, t]
        pose[:, t] = pose[:, t - 1] + u
    d, theta, scale = pose[..., :2], pose[..., 2], torch.exp(pose[..., 3])
    cos, sin = scale * torch.cos(theta), scale * torch.sin(theta)
    m = torch.stack([torch.stack([cos, -sin], -1), torch.stack([sin, cos], -1)], dim=-2)  # [B, F, 2, 2] s R
    c = torch.tensor([width / 2, height / 2], dtype=torch.float64)
    offset = c + d - (m @ c[:, None])[..., 0]
    return torch.cat([m, offset[..., None]], dim=-1)


def identity_transforms(b: int, f: int) -> torch.Tensor:
    """``[b, f, 2, 3]`` identities (a static camera)."""
    return torch.eye(2, 3, dtype=torch.float64).expand(b, f, 2, 3).clone()


def centre_to_xyxy(centre: torch.Tensor, size: torch.Tensor) -> torch.Tensor:
    """``(cx, cy)`` and ``(w, h)`` ``[..., 2]`` -> ``(x1, y1, x2, y2)`` ``[..., 4]``."""
    return torch.cat([centre - size / 2, centre + size / 2], dim=-1)


def border_entry(u: torch.Tensor, offset: torch.Tensor, size: torch.Tensor, depth: float, width: float,
                 height: float) -> tuple[torch.Tensor, torch.Tensor]:
    """Entry state of a target arriving from the border.

    ``u`` uniform in ``[0, 1)`` picks a point on the perimeter (by arc length: top, right, bottom, left edge);
    the centre sits outside that edge so that the box reaches ``depth`` pixels into the image; the heading is the
    inward normal plus ``offset`` (radians). Returns ``(centre [..., 2], heading [...])``.
    """
    s = u * 2 * (width + height)
    w, h = size[..., 0], size[..., 1]
    top, right, bottom = s < width, (s >= width) & (s < width + height), (s >= width + height) & (s < 2 * width + height)
    # point on the border and inward normal angle (image y points down)
    bx = torch.where(top, s, torch.where(right, torch.full_like(s, width),
                                         torch.where(bottom, 2 * width + height - s, torch.zeros_like(s))))
    by = torch.where(top, torch.zeros_like(s), torch.where(right, s - width,
                                                           torch.where(bottom, torch.full_like(s, height),
                                                                       2 * (width + height) - s)))
    normal = torch.where(top, math.pi / 2, torch.where(right, math.pi, torch.where(bottom, -math.pi / 2, 0.0)))
    half = torch.where(top | bottom, h / 2, w / 2)  # half extent along the normal
    back = half - torch.clamp(2 * half, max=depth)  # centre distance outside the edge
    nx, ny = torch.cos(normal), torch.sin(normal)
    centre = torch.stack([bx - nx * back, by - ny * back], dim=-1)
    return centre, normal + offset


def sequence_seed(seed: int, k: int) -> int:
    """The generator seed of sequence ``k`` of a batch seeded ``seed`` (a hash of the pair: neighbouring seeds do
    not share sequences)."""
    return int(np.random.SeedSequence([int(seed) & 0xFFFFFFFF, int(k)]).generate_state(1, np.uint64)[0] >> 1)


# --------------------------------------------------------------------------------------------- simulation
@dataclass(eq=False)
class SceneBatch:
    """Per-frame ground truth of ``B`` sequences as dense tensors (``F`` frames, ``S = num_targets`` slots; every
    slot holds a target in view in every frame): ``boxes`` ``[B, F, S, 4]`` amodal xyxy (float64), ``ids`` ``[B, F,
    S]`` (>= 1), ``visibility`` ``[B, F, S]``, ``occluders`` ``[B, K, 4]`` xyxy in the world (the image plane of
    frame 1), ``camera`` ``[B, F, 2, 3]`` the world-to-image similarity of each frame, ``x -> A[:, :2] x + A[:,
    2]`` (:func:`camera_path`; identities for a static camera): the truth for a camera-motion compensation. The
    image of occluder ``k`` on frame ``t`` is ``transform_boxes(camera[:, t], occluders)`` (its bounding box)."""

    cfg: MOTSceneConfig
    seed: int
    boxes: torch.Tensor
    ids: torch.Tensor
    visibility: torch.Tensor
    occluders: torch.Tensor
    camera: torch.Tensor | None = None

    def __post_init__(self):
        if self.camera is None:
            self.camera = identity_transforms(*self.boxes.shape[:2])

    def __len__(self) -> int:
        return self.boxes.shape[0]

    def gt_tracks(self, k: int) -> Tracks:
        """Sequence ``k``'s ground truth rows (frame 1-based, by frame then id)."""
        f, s = self.boxes.shape[1:3]
        xyxy = self.boxes[k].reshape(-1, 4).numpy()
        vis = self.visibility[k].reshape(-1).numpy()
        frame = np.repeat(np.arange(1, f + 1), s)
        return Tracks(frame=frame, id=self.ids[k].reshape(-1).numpy(),
                      xywh=np.concatenate([xyxy[:, :2], xyxy[:, 2:] - xyxy[:, :2]], axis=1),
                      score=(vis >= self.cfg.gt_min_visible).astype(np.float64), category=np.ones(f * s, np.int64),
                      visibility=vis).sorted()

    def sequences(self, name: str = "mot") -> list[Sequence]:
        """One :class:`Sequence` per scene, named ``<name>-s<seed>-<k>``, ``detections`` empty, ``camera`` the
        scene's per-frame transforms ``[F, 2, 3]`` (numpy float64; for ``task.association.cmc=truth``)."""
        c = self.cfg
        return [Sequence(name=f"{name}-s{self.seed}-{k:04d}", width=c.width, height=c.height, num_frames=c.frames,
                         gt=self.gt_tracks(k), detections=Tracks.empty(), camera=self.camera[k].numpy().copy())
                for k in range(len(self))]


def _draws(cfg: MOTSceneConfig, gen: torch.Generator) -> dict[str, torch.Tensor]:
    """All random numbers of one sequence, in a fixed order and fixed shapes (uniforms in [0, 1), normals)."""
    f, s, k = cfg.frames, cfg.num_targets, cfg.occluders.count
    u = lambda *shape: torch.rand(*shape, generator=gen, dtype=torch.float64)
    out = {"occ": u(k, 4), "init": u(s, 5), "turn": torch.randn(f, s, generator=gen, dtype=torch.float64),
           "spawn": u(f, s, 4)}
    if ego_on(cfg.ego):  # last, and only when on: the other draws do not depend on it
        out["ego"] = torch.randn(f, 4, generator=gen, dtype=torch.float64)
    return out


def _sizes(cfg: MOTSceneConfig, u: torch.Tensor) -> torch.Tensor:
    """Box sizes ``size_px * (1 + size_jitter * (2u - 1))`` from uniforms ``u [..., 2]``."""
    return torch.tensor(cfg.size_px, dtype=torch.float64) * (1 + cfg.size_jitter * (2 * u - 1))


def simulate_batch(cfg: MOTSceneConfig | Mapping | None, num_sequences: int, seed: int = 0) -> SceneBatch:
    """Simulate ``num_sequences`` scenes (see the module docstring); batched over sequences x targets."""
    cfg = MOTSceneConfig.from_dict(cfg)
    if not isinstance(num_sequences, (int, np.integer)) or isinstance(num_sequences, bool) or num_sequences < 1:
        raise ValueError(f"simulate: num_sequences must be an integer >= 1, got {num_sequences!r}")
    num_sequences = int(num_sequences)
    gens = [torch.Generator().manual_seed(sequence_seed(seed, k)) for k in range(num_sequences)]
    draws = [_draws(cfg, g) for g in gens]
    r = {key: torch.stack([d[key] for d in draws]) for key in draws[0]}  # [B, ...]
    W, H, F, S = float(cfg.width), float(cfg.height), cfg.frames, cfg.num_targets
    B = num_sequences
    # occluders: centre uniform in the image, size uniform in the ranges
    (wl, wh), (hl, hh) = cfg.occluders.size_px
    occ = r["occ"]
    occ_size = torch.stack([wl + (wh - wl) * occ[..., 2], hl + (hh - hl) * occ[..., 3]], dim=-1)
    occluders = centre_to_xyxy(occ[..., :2] * torch.tensor([W, H], dtype=torch.float64), occ_size)
    # frame 1: centres uniform in the image, uniform headings
    init = r["init"]
    centre = init[..., :2] * torch.tensor([W, H], dtype=torch.float64)
    heading = init[..., 2] * 2 * math.pi
    size = _sizes(cfg, init[..., 3:5])
    ids = torch.arange(1, S + 1).expand(B, S).clone()
    next_id = torch.full((B,), S + 1)
    turn = r["turn"] * math.radians(cfg.turn_std_deg)
    spread = math.radians(cfg.entry_spread_deg)
    depth = cfg.speed_px if cfg.speed_px > 0 else 1.0  # an entering box's reach into the image (pixels)
    moving = ego_on(cfg.ego)
    camera = camera_path(r["ego"], cfg.ego, W, H) if moving else identity_transforms(B, F)
    # frame t sees the world through camera[:, t] (roll theta, scale s), the identity on frame 1
    cam_theta = torch.atan2(camera[..., 1, 0], camera[..., 0, 0])  # [B, F]
    cam_scale = torch.hypot(camera[..., 0, 0], camera[..., 1, 0])

    boxes = torch.empty(B, F, S, 4, dtype=torch.float64)
    all_ids = torch.empty(B, F, S, dtype=torch.long)
    visibility = torch.empty(B, F, S, dtype=torch.float64)
    for t in range(F):
        if t:
            heading = heading + turn[:, t]
            centre = centre + cfg.speed_px * torch.stack([torch.cos(heading), torch.sin(heading)], dim=-1)
            world = centre_to_xyxy(centre, size)
            gone = ~overlaps_image(transform_boxes(camera[:, t], world) if moving else world, W, H)  # [B, S]
            if gone.any():
                sp = r["spawn"][:, t]
                new_size = _sizes(cfg, sp[..., 2:4])
                if moving:  # enter at the image's border, by the image box's size; back to the world by T_t^-1
                    ac, as_ = torch.cos(cam_theta[:, t]).abs()[:, None], torch.sin(cam_theta[:, t]).abs()[:, None]
                    w, h = new_size[..., 0], new_size[..., 1]
                    img_size = cam_scale[:, t, None, None] * torch.stack([ac * w + as_ * h, as_ * w + ac * h], -1)
                    img_centre, img_heading = border_entry(sp[..., 0], (2 * sp[..., 1] - 1) * spread, img_size,
                                                           depth, W, H)
                    new_centre = apply_transform(invert_transform(camera[:, t])[:, None], img_centre)
                    new_heading = img_heading - cam_theta[:, t, None]
                else:
                    new_centre, new_heading = border_entry(sp[..., 0], (2 * sp[..., 1] - 1) * spread, new_size,
                                                           depth, W, H)
                centre = torch.where(gone[..., None], new_centre, centre)
                heading = torch.where(gone, new_heading, heading)
                size = torch.where(gone[..., None], new_size, size)
                new_ids = next_id[:, None] + torch.cumsum(gone.long(), dim=1) - 1
                ids = torch.where(gone, new_ids, ids)
                next_id = next_id + gone.sum(1)
        xyxy = centre_to_xyxy(centre, size)
        boxes[:, t] = transform_boxes(camera[:, t], xyxy) if moving else xyxy
        all_ids[:, t] = ids
        visibility[:, t] = box_visibility(xyxy, occluders, W, H, cfg.visibility_grid,
                                          camera[:, t] if moving else None)
    return SceneBatch(cfg=cfg, seed=int(seed), boxes=boxes, ids=all_ids, visibility=visibility, occluders=occluders,
                      camera=camera)


def simulate(cfg: MOTSceneConfig | Mapping | None, num_sequences: int, seed: int = 0,
             name: str = "mot") -> list[Sequence]:
    """``num_sequences`` simulated :class:`Sequence` s (ground truth only; ``detections`` empty: see
    :func:`tracking_rl.mot.detections.detect`). Sequence ``k`` depends only on ``(cfg, seed, k)``."""
    return simulate_batch(cfg, num_sequences, seed).sequences(name)


def occlusion_share(batch: SceneBatch, threshold: float = 0.5) -> float:
    """Share of in-view target-frames with ``visibility < threshold`` (the scene's "object occlusion")."""
    return float((batch.visibility < threshold).double().mean())
