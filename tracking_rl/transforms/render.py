"""``RenderTransform``: the world state -> camera image, instance map and pixel-based visible fraction.

Writes (batch ``[B]``, ``T`` targets, image ``H x W`` from the camera):

* ``"pixels"`` ``uint8 [B, 3, H, W]``, RGB, channels first;
* ``("truth", "instance_map")`` ``uint8 [B, H, W]``: 0 background, ``k + 1`` where target ``k`` is the top-most
  target (targets are drawn in index order, so a later target occludes an earlier one);
* ``("truth", "visible")`` ``[B, T]`` (overwrites the env's box-based value): visible pixels of target ``k`` over
  the analytic area (shoelace formula) of its full projected footprint polygon, inside the image or not;
  0 for a target with a corner behind the camera or a footprint under 1e-6 px^2. Pixel counting is discrete, so
  the ratio is capped at 1.

Drawing is OpenCV C++ (``fillConvexPoly`` / ``fillPoly`` with 4 fractional bits): each stage (background, target
bodies and stripes, discs, noise, the instance map, the pixel counts) is one ``map`` over the calls of the whole
batch, run in C (no Python bytecode per OpenCV call, each frame's drawing order kept); all geometry (projection of
footprints, stripes and discs, colours) is batched beforehand (numpy / torch, the float32 arithmetic of
``tracking_rl.geometry.camera`` and of ``polygon_area`` / ``inset_polygon`` bit for bit; see the note at
``_corners_rel``). The output is pixel-identical to drawing each frame on its own (tests/test_render_exact.py).
A continuous image coordinate ``u`` (the image spans ``[0, W]``, pixel ``i`` covers ``[i, i + 1)``) is drawn
at OpenCV coordinate ``u - 0.5`` (OpenCV's integer coordinates are pixel centres).

Appearance:

* background: ``"texture"`` picks one of ``num_textures`` precomputed smooth-noise ground textures (grass,
  asphalt, sand, soil tints, all of low saturation) and an offset into it from ``("scene", "seed")``; ``"flat"``
  is a uniform grey. The textures are built once at construction (fixed seed), so a frame's background is one copy.
* brightness: a gain in ``[1 - brightness_jitter, 1 + brightness_jitter]`` per scene, a hash of the scene seed
  (constant over an episode, like the light), applied to background and targets alike.
* targets: colour from ``("targets", "appearance")`` (hue, saturation, value, texture phase): hue as given,
  saturation mapped to ``[0.6, 1]`` and value to ``[0.55, 1]`` so targets stand out from the grey-ish ground;
  with ``target_texture`` two darker transverse stripes whose position follows the texture phase.
* occluders (``("occluders", "centre" | "height" | "radius")``, when the env has them): each disc's rim
  (``_RIM`` points at its height) projected and filled over the targets in a dark brown; the pixels it covers
  belong to no target in the instance map and do not count as visible.
* noise: additive zero-mean Gaussian noise of std ``noise_std`` (grey levels, saturating at 0 and 255), read from a
  precomputed noise bank at offsets drawn from ``self.generator`` (the env's generator: seeded runs repeat).

Constructor: ``RenderTransform(camera, world_R=None, world_K=None, *, ...)`` with ``camera`` an
``tracking_rl.geometry.camera.Camera`` (the env's ``env.camera``); ``world_R``/``world_K`` default to ``camera.rotation()`` and
``camera.intrinsics()``, which is what ``envs.world.World`` uses. ``RenderTransform.from_env(env, **kw)`` does this.
``world_R`` is the mounting rotation ``R_BC``. The camera pose is read per frame from the tensordict: the position
``("uav", "position")`` and, for ``camera.mount="body"``, the attitude ``("uav", "attitude")``, which turns the camera
with the airframe (``R_WC[b] = R_WB(att[b]) @ R_BC``, ``tracking_rl.geometry.camera.camera_rotation``); a gimbal
camera (the default) projects every frame with ``world_R`` itself, one ``[3, 3]`` matrix.
"""
from __future__ import annotations

import functools
import operator
from collections import deque
from itertools import repeat

import cv2
import numpy as np
import torch
from numpy.lib.stride_tricks import as_strided
from tensordict import TensorDictBase
from torchrl.data import Bounded, Composite, Unbounded

from tracking_rl.geometry.camera import Camera, camera_rotation
from tracking_rl.transforms.base import ChainTransform

_SHIFT = 4  # fractional bits of the polygon coordinates given to OpenCV
_SCALE = float(1 << _SHIFT)
_PAD = 32  # texture margin: background offsets range over [0, _PAD)
_LEVELS = 5  # brightness levels precomputed per texture
_NOISE_FRAMES = 4  # noise bank length, in frames
_STRIPES = 2
_RIM = 32  # vertices of an occluder disc's outline
_OCCLUDER_RGB = (96, 78, 66)  # table tops: a dark, unsaturated brown
# estimated costs of the pixel counts (``_count``), in microseconds: countNonZero of a box, pixels equal to a value
# in a box, per box pixel; a histogram of a frame's union box, per pixel of it (measured at 128x128 and 640x480)
_COST = (2.0, 4.0, 0.001, 5.0, 0.002)
_call = getattr(operator, "call", None) or (lambda f, *args: f(*args))  # f(*args); operator.call is Python >= 3.11
# base RGB tints of the ground textures (low saturation) and their noise amplitude
_TINTS = [((118, 130, 104), 26), ((122, 122, 124), 18), ((150, 140, 120), 22), ((128, 116, 104), 24)]


def hsv_to_rgb(hsv: torch.Tensor) -> torch.Tensor:
    """``[..., 3]`` hue, saturation, value in [0, 1] -> RGB in [0, 1] (the standard hexcone model)."""
    h, s, v = hsv.unbind(-1)
    n = torch.tensor([5.0, 3.0, 1.0], dtype=hsv.dtype, device=hsv.device)
    k = (n + h.unsqueeze(-1) * 6.0) % 6.0
    return v.unsqueeze(-1) - (v * s).unsqueeze(-1) * torch.minimum(k, 4.0 - k).clamp(0.0, 1.0)


def polygon_area(uv: torch.Tensor) -> torch.Tensor:
    """Shoelace area ``[...]`` of polygons ``uv`` ``[..., N, 2]`` (vertices in order)."""
    x, y = uv[..., 0], uv[..., 1]
    return 0.5 * (x * y.roll(-1, -1) - x.roll(-1, -1) * y).sum(-1).abs()


def inset_polygon(uv: torch.Tensor, area: torch.Tensor) -> torch.Tensor:
    """Move each edge of convex polygons ``uv`` ``[..., N, 2]`` inwards by ``min(0.5, area / (2 perimeter))`` px.

    OpenCV's polygon fill includes the pixels whose centres lie on the boundary, which adds about half a pixel
    around the polygon (a 128 x 64 px rectangle fills 129 x 65 pixels); the half-pixel inset removes that bias,
    so the pixel count of a drawn footprint matches its analytic area. The cap keeps thin slivers from inverting.
    """
    e = uv.roll(-1, -2) - uv  # edge i: vertex i -> i + 1
    length = e.norm(dim=-1, keepdim=True).clamp(min=1e-9)
    x, y = uv[..., 0], uv[..., 1]
    orient = torch.sign((x * y.roll(-1, -1) - x.roll(-1, -1) * y).sum(-1, keepdim=True)).unsqueeze(-1)
    n = orient * torch.stack([-e[..., 1], e[..., 0]], -1) / length  # inward unit normals
    n_prev = n.roll(1, -2)
    d = (0.5 * area / length.squeeze(-1).sum(-1).clamp(min=1e-9)).clamp(max=0.5)[..., None, None]
    denom = (1.0 + (n * n_prev).sum(-1, keepdim=True)).clamp(min=0.1)
    return uv + d * (n + n_prev) / denom


def make_textures(width: int, height: int, num: int, kind: str = "texture", seed: int = 1234) -> np.ndarray:
    """``num`` ground textures ``uint8 [num, height + _PAD, width + _PAD, 3]`` (RGB) of smooth multi-octave noise."""
    h, w = height + _PAD, width + _PAD
    if kind == "flat":
        return np.full((1, h, w, 3), 128, dtype=np.uint8)
    rng = np.random.default_rng(seed)
    out = np.empty((num, h, w, 3), dtype=np.uint8)
    for i in range(num):
        tint, amp = _TINTS[i % len(_TINTS)]
        field = np.zeros((h, w), np.float32)
        for octave, weight in ((4, 0.5), (16, 0.3), (64, 0.2)):
            gh, gw = max(2, h * octave // 256), max(2, w * octave // 256)
            field += weight * cv2.resize(rng.standard_normal((gh, gw)).astype(np.float32), (w, h), interpolation=cv2.INTER_CUBIC)
        field += 0.25 * rng.standard_normal((h, w)).astype(np.float32)  # fine grain
        field /= max(float(field.std()), 1e-6)
        chroma = 0.15 * cv2.resize(rng.standard_normal((4, 4, 3)).astype(np.float32), (w, h), interpolation=cv2.INTER_CUBIC)
        img = np.asarray(tint, np.float32) * (1.0 + chroma * 0.2) + amp * field[..., None]
        out[i] = np.clip(img, 90, 200).astype(np.uint8)
    return out


# ---------------------------------------------------------------------------------------------- geometry kernels
# ``RenderTransform._geometry`` is the arithmetic of ``footprint_corners``, ``project``, ``polygon_area`` and
# ``inset_polygon``, operation for operation: the same IEEE float32 operations on each element in the same order,
# so the same bits. The elementwise part runs in numpy (per call a few microseconds against torch's tens on these
# small arrays), with polygons as vertex-major ``[4, N]`` arrays (a vertex roll is a concatenation). The operations
# whose result could depend on the kernel or the memory layout stay in torch on tensors laid out as those functions
# lay them out: cos / sin, the rotation ``matmul`` (``[B, N, 3] @ [3, 3]``), the edge ``norm`` (over a contiguous
# last dim of 2) and the float remainder. tests/test_render_exact.py checks the output bit for bit.


def _rel_buffer(*shape: int) -> tuple[torch.Tensor, np.ndarray]:
    """``[3, *shape, 4]`` float32 torch buffer for ``points - camera`` (x, y, z planes), and its numpy view."""
    buf = torch.empty(3, *shape, 4)
    return buf, buf.numpy()


def _corners_rel(rel: np.ndarray, cx, cy, c, s, hl, hw, cam: np.ndarray) -> None:
    """Write ``footprint_corners(centre, size, heading) - camera`` into ``rel`` ``[3, ..., 4]``.

    ``cx, cy``: centre, ``c, s``: cos / sin of the heading, ``hl, hw``: half length / width, all ``[...]``; ``cam``
    ``[3, ...]`` broadcasting against them. Corner signs (l, w): (+, +), (+, -), (-, -), (-, +); ``x = cx + c l - s w``
    and ``y = cy + s l + c w`` come down to the four products ``c hl``, ``s hw``, ``s hl``, ``c hw`` (a product with
    ``-h`` is the negated product, ``a + -b`` is ``a - b``).
    """
    a, bq, e, f = c * hl, s * hw, s * hl, c * hw
    xp, xm, yp, ym = cx + a, cx - a, cy + e, cy - e
    x, y = rel[0], rel[1]
    np.subtract(xp, bq, out=x[..., 0]); np.add(xp, bq, out=x[..., 1]); np.add(xm, bq, out=x[..., 2]); np.subtract(xm, bq, out=x[..., 3])
    np.add(yp, f, out=y[..., 0]); np.subtract(yp, f, out=y[..., 1]); np.subtract(ym, f, out=y[..., 2]); np.add(ym, f, out=y[..., 3])
    x -= cam[0][..., None]
    y -= cam[1][..., None]
    rel[2] = (0.0 - cam[2])[..., None]


def _project(buf: torch.Tensor, R: torch.Tensor, k: np.ndarray):
    """``project`` of the points in ``buf`` ``[3, B, ..., V]`` (``points - camera``) with ``R`` ``[3, 3]`` or one per frame
    ``[B, 3, 3]``: ``u, v, z`` as ``[B * ..., V]``."""
    b, v = buf.shape[1], buf.shape[-1]
    rel = buf.permute(*range(1, buf.dim()), 0).reshape(b, buf[0, 0].numel(), 3)  # [B, N, 3] contiguous, as project's
    p_c = (rel @ R).numpy()
    z = p_c[..., 2]
    safe_z = np.where(np.abs(z) > 1e-9, z, np.float32(1e-9))
    u = k[0, 0] * p_c[..., 0] / safe_z + k[0, 2]
    w = k[1, 1] * p_c[..., 1] / safe_z + k[1, 2]
    return u.reshape(-1, v), w.reshape(-1, v), z.reshape(-1, v)


def _roll(a: np.ndarray, shift: int) -> np.ndarray:
    """``roll(a, shift)`` over the vertices of vertex-major ``a`` ``[4, N]``."""
    return np.concatenate((a[-shift:], a[:-shift]))


def _vsum(a: np.ndarray) -> np.ndarray:
    """Sum over the 4 vertices of ``a`` ``[4, N]`` in torch's order for a short contiguous ``sum(-1)`` (sequential)."""
    return a[0] + a[1] + a[2] + a[3]


def _inset(x, y, x1, y1, shoelace, area):
    """``inset_polygon`` on vertex-major polygons: ``x, y`` ``[4, N]``, ``x1, y1`` the next vertices (roll -1),
    ``shoelace`` the signed doubled area ``[N]`` (``(x y1 - x1 y)`` summed), ``area`` ``[N]``. Returns ``x, y``."""
    e = torch.empty(*x.shape, 2)  # [4, N, 2]: the edge vectors as inset_polygon hands them to norm
    ex, ey = np.subtract(x1, x, out=e.numpy()[..., 0]), np.subtract(y1, y, out=e.numpy()[..., 1])
    length = np.maximum(e.norm(dim=-1).numpy(), np.float32(1e-9))
    orient = np.sign(shoelace)
    nx, ny = orient * -ey / length, orient * ex / length
    px, py = _roll(nx, 1), _roll(ny, 1)
    d = np.minimum(0.5 * area / np.maximum(_vsum(length), np.float32(1e-9)), np.float32(0.5))
    denom = np.maximum(1.0 + (nx * px + ny * py), np.float32(0.1))
    return x + d * (nx + px) / denom, y + d * (ny + py) / denom


def _fixed_point(x: np.ndarray) -> np.ndarray:
    """Continuous pixel coordinates ``u`` -> OpenCV's fixed point: ``round((u - 0.5) * 16)`` (clamped to +-1e6 px)."""
    return np.rint(np.clip(x - 0.5, np.float32(-1e6), np.float32(1e6)) * np.float32(_SCALE)).astype(np.int32)


def _polygons(x: np.ndarray, y: np.ndarray, shape) -> np.ndarray:
    """Vertex-major ``[4, N]`` x, y -> OpenCV fixed-point polygons ``int32 [N, 4, 2]`` (C order) reshaped to ``shape``."""
    out = np.empty((x.shape[1], 4, 2), np.int32)  # OpenCV takes a [S, 4, 2] polygon set only contiguous
    out[..., 0], out[..., 1] = _fixed_point(x).T, _fixed_point(y).T
    return out.reshape(shape)


@functools.lru_cache(maxsize=4)
def _unit_circle(device) -> tuple[np.ndarray, np.ndarray]:
    """cos and sin of the ``_RIM`` rim angles ``k 2 pi / _RIM``, per device, read-only."""
    ang = torch.arange(_RIM, device=device) * (2 * torch.pi / _RIM)
    out = torch.cos(ang).cpu().numpy(), torch.sin(ang).cpu().numpy()
    for a in out:
        a.setflags(write=False)
    return out


@functools.lru_cache(maxsize=4)
def _base_textures(width: int, height: int, num_textures: int, background: str) -> np.ndarray:
    """Cached ``make_textures`` (shared by the renderers that differ only in jitter or noise), read-only."""
    out = make_textures(width, height, num_textures, background)
    out.setflags(write=False)
    return out


@functools.lru_cache(maxsize=8)
def _banks(width: int, height: int, num_textures: int, background: str, jitter: float, noise_std: float):
    """Cached, read-only: gain levels, textures at each gain ``[levels * num, H + pad, W + pad, 3]``, noise bank."""
    base = _base_textures(width, height, num_textures, background)
    levels = _LEVELS if jitter > 0 else 1
    gains = tuple(1.0 + jitter * (2.0 * i / (levels - 1) - 1.0) if levels > 1 else 1.0 for i in range(levels))
    flat = base.reshape(-1, base.shape[2] * 3)
    textures = np.concatenate([cv2.convertScaleAbs(flat, alpha=g).reshape(base.shape) for g in gains])
    textures.setflags(write=False)
    noise = None
    if noise_std > 0:
        g = torch.Generator().manual_seed(4321)  # the bank is fixed; which part a frame reads is random
        bank = (torch.randn(height * width * 3 * _NOISE_FRAMES, generator=g) * noise_std).round()
        noise = (bank.clamp(0, 255).to(torch.uint8).numpy(), (-bank).clamp(0, 255).to(torch.uint8).numpy())
        for a in noise:
            a.setflags(write=False)
    return gains, textures, base.shape[0], noise


class RenderTransform(ChainTransform):
    """World state -> ``"pixels"``, ``("truth", "instance_map")`` and pixel-based ``("truth", "visible")``."""

    def __init__(
        self,
        camera: Camera,
        world_R: torch.Tensor | None = None,
        world_K: torch.Tensor | None = None,
        *,
        background: str = "texture",
        brightness_jitter: float = 0.2,
        noise_std: float = 4.0,
        target_texture: bool = True,
        num_textures: int = 8,
    ):
        if background not in ("texture", "flat"):
            raise ValueError(f"RenderTransform.background: expected 'texture' or 'flat', got {background!r}")
        if not 0.0 <= brightness_jitter < 1.0:
            raise ValueError(f"RenderTransform.brightness_jitter: expected a fraction in [0, 1), got {brightness_jitter}")
        if noise_std < 0:
            raise ValueError(f"RenderTransform.noise_std: expected a std >= 0 (grey levels), got {noise_std}")
        if num_textures < 1:
            raise ValueError(f"RenderTransform.num_textures: expected an integer >= 1, got {num_textures}")
        super().__init__(
            in_keys=[("uav", "position"), ("targets", "position"), ("targets", "size"), ("targets", "heading"),
                     ("targets", "appearance"), ("scene", "seed")] + ([("uav", "attitude")] if camera.mount == "body" else []),
            out_keys=["pixels", ("truth", "instance_map"), ("truth", "visible")],
        )
        self.camera = camera
        self.width, self.height = camera.width, camera.height
        self.world_R = (camera.rotation() if world_R is None else world_R).float()
        self.world_K = (camera.intrinsics() if world_K is None else world_K).float()
        self.brightness_jitter = float(brightness_jitter)
        self.noise_std = float(noise_std)
        self.target_texture = bool(target_texture)
        self._gains, self._textures, self._num_base, noise = _banks(
            self.width, self.height, num_textures, background, self.brightness_jitter, self.noise_std)
        self._noise_pos, self._noise_neg = noise if noise is not None else (None, None)

    @classmethod
    def from_env(cls, env, **kwargs) -> "RenderTransform":
        """A renderer for ``env`` (a ``UAVTrackingEnv`` or a ``TransformedEnv`` around one)."""
        base = getattr(env, "base_env", env)
        return cls(base.camera, base.mount_rotation, base.intrinsics, **kwargs)

    # ------------------------------------------------------------------ specs
    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        b = observation_spec.shape
        dev = observation_spec.device
        t = observation_spec["targets", "size"].shape[-2]
        h, w = self.height, self.width
        # uint8 images: Unbounded (the dtype bounds them); a Bounded spec stores full-size low / high tensors, which
        # made building the chain of 64 envs at 640x480 take two minutes
        observation_spec["pixels"] = Unbounded(shape=(*b, 3, h, w), dtype=torch.uint8, device=dev)
        if "truth" not in observation_spec.keys():
            observation_spec["truth"] = Composite(shape=b, device=dev)
        observation_spec["truth", "instance_map"] = Unbounded(shape=(*b, h, w), dtype=torch.uint8, device=dev)
        observation_spec["truth", "visible"] = Bounded(0.0, 1.0, shape=(*b, t), dtype=torch.float32, device=dev)
        return observation_spec

    # ------------------------------------------------------------------ geometry (batched)
    def _geometry(self, td: TensorDictBase):
        """OpenCV polygons of the footprints ``[B, T, 4, 2]`` and stripes ``[B, T, S, 4, 2]`` (or ``None``), the
        analytic areas ``[B, T]`` (torch), which targets to draw ``bool [B, T]`` and the discs (``_occluder_polygons``).
        The arithmetic of the torch functions named at ``_corners_rel``, bit for bit (see the note above it)."""
        cam_t = td.get(("uav", "position")).float().cpu()
        pos_t = td.get(("targets", "position")).float().cpu()
        size_t = td.get(("targets", "size")).float().cpu()
        heading = td.get(("targets", "heading")).float().cpu()
        b, t = pos_t.shape[:2]
        R, k = self._rotation(td), self.world_K.cpu().numpy()
        cam, pos, size = cam_t.numpy().T, pos_t.numpy(), size_t.numpy()  # cam: [3, B]
        c, s = torch.cos(heading).numpy(), torch.sin(heading).numpy()
        buf, rel = _rel_buffer(b, t)
        _corners_rel(rel, pos[..., 0], pos[..., 1], c, s, size[..., 0] / 2, size[..., 1] / 2, cam[:, :, None])
        x, y, z = (np.ascontiguousarray(a.T) for a in _project(buf, R, k))  # [4, B T]
        front = (z[0] > 0) & (z[1] > 0) & (z[2] > 0) & (z[3] > 0)
        x1, y1 = _roll(x, -1), _roll(y, -1)
        shoelace = _vsum(x * y1 - x1 * y)
        area = np.where(front, 0.5 * np.abs(shoelace), np.float32(0.0))
        lo_x, hi_x = np.minimum(np.minimum(x[0], x[1]), np.minimum(x[2], x[3])), np.maximum(np.maximum(x[0], x[1]), np.maximum(x[2], x[3]))
        lo_y, hi_y = np.minimum(np.minimum(y[0], y[1]), np.minimum(y[2], y[3])), np.maximum(np.maximum(y[0], y[1]), np.maximum(y[2], y[3]))
        on_image = (hi_x > 0) & (lo_x < self.width) & (hi_y > 0) & (lo_y < self.height)
        draw = (front & on_image & (area > 1e-6)).reshape(b, t)
        corners = _polygons(*_inset(x, y, x1, y1, shoelace, area), (b, t, 4, 2))
        stripes = None
        if self.target_texture:
            phase = td.get(("targets", "appearance"))[..., 3].float().cpu()
            frac = (((torch.arange(_STRIPES) + phase.unsqueeze(-1)) / _STRIPES) % 1.0).numpy()  # [B, T, S]
            x_local = (0.1 + 0.8 * frac - 0.5) * size[..., :1]
            # footprint_corners(centre, s_size, heading expanded over the stripes): torch's cos / sin of a value do
            # not depend on the layout (vml over contiguous buffers, tails included), so the body's serve
            sbuf, srel = _rel_buffer(b, t, _STRIPES)
            _corners_rel(srel, pos[..., 0:1] + c[..., None] * x_local, pos[..., 1:2] + s[..., None] * x_local,
                         c[..., None], s[..., None], (0.12 * size[..., 0] / 2)[..., None], (0.9 * size[..., 1] / 2)[..., None],
                         cam[:, :, None, None])
            sx, sy, _ = (np.ascontiguousarray(a.T) for a in _project(sbuf, R, k))  # [4, B T S]
            sx1, sy1 = _roll(sx, -1), _roll(sy, -1)
            s_shoelace = _vsum(sx * sy1 - sx1 * sy)
            stripes = _polygons(*_inset(sx, sy, sx1, sy1, s_shoelace, 0.5 * np.abs(s_shoelace)), (b, t, _STRIPES, 4, 2))
        area = torch.from_numpy(area.reshape(b, t)).to(td.get(("targets", "position")).device)
        return corners, stripes, area, draw, self._occluder_polygons(td, cam, R, k)

    def _rotation(self, td: TensorDictBase) -> torch.Tensor:
        """This frame's ``R_WC`` on the CPU: ``world_R`` ``[3, 3]`` for a gimbal, ``[B, 3, 3]`` from ``("uav", "attitude")``
        for a body-fixed camera (``_project``'s ``rel @ R`` then multiplies each frame by its own)."""
        if self.camera.mount == "gimbal":
            return self.world_R.cpu()
        return camera_rotation("body", self.world_R.cpu(), td.get(("uav", "attitude")).float().cpu()).contiguous()

    def _occluder_polygons(self, td: TensorDictBase, cam: np.ndarray, R: torch.Tensor, k: np.ndarray):
        """OpenCV polygons ``[B, Kd, _RIM, 2]`` of the occluder discs' projected rims and their pixel boxes (``_boxes``),
        or ``None`` without discs."""
        occ = td.get("occluders", None)
        if occ is None or occ.get("radius").shape[-1] == 0:
            return None
        centre_t = occ.get("centre")
        centre, height, radius = (a.float().cpu().numpy() for a in (centre_t, occ.get("height"), occ.get("radius")))
        b, kd = radius.shape
        cos_a, sin_a = _unit_circle(centre_t.device)
        buf = torch.empty(3, b, kd, _RIM)
        rel = buf.numpy()  # rim: centre + radius (cos, sin) angle, at the disc's height; minus the camera
        np.subtract(centre[..., 0:1] + radius[..., None] * cos_a, cam[0][:, None, None], out=rel[0])
        np.subtract(centre[..., 1:2] + radius[..., None] * sin_a, cam[1][:, None, None], out=rel[1])
        rel[2] = (height - cam[2][:, None])[..., None]
        u, v = (_fixed_point(a) for a in _project(buf, R, k)[:2])  # [B Kd, _RIM]
        out = np.empty((b, kd, _RIM, 2), np.int32)
        out[..., 0], out[..., 1] = u.reshape(b, kd, _RIM), v.reshape(b, kd, _RIM)
        (lo_u, hi_u), (lo_v, hi_v) = (torch.aminmax(torch.from_numpy(a), dim=-1) for a in (u, v))
        lo, hi = (np.stack([p.numpy(), q.numpy()], -1).reshape(b, kd, 2) for p, q in ((lo_u, lo_v), (hi_u, hi_v)))
        return out, *self._boxes(lo, hi)

    def _boxes(self, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pixel boxes ``[..., 2]`` (``lo`` inclusive, ``hi`` exclusive, clipped to the image) around polygons whose
        fixed-point vertices span ``[lo, hi]``: ``floor(lo) - 1`` to ``ceil(hi) + 1``, which holds every pixel that
        OpenCV fills for them (an empty box: the polygon draws nothing on the image)."""
        return (np.maximum((lo >> _SHIFT) - 1, 0),
                np.minimum(-(-hi >> _SHIFT) + 2, (self.width, self.height)))

    def _colours(self, td: TensorDictBase):
        """Per-frame brightness level ``[B]`` (a hash of the scene seed) and target body / stripe colours ``[B, T, 3]``."""
        app = td.get(("targets", "appearance")).float()
        seed = td.get(("scene", "seed")).long()
        u = ((seed * 1103515245 + 12345) % (2**31)).float() / 2**31
        level = (u * len(self._gains)).long().clamp(max=len(self._gains) - 1)  # [B]
        gain = torch.tensor(self._gains, dtype=torch.float32, device=app.device)[level]
        hsv = torch.stack([app[..., 0], 0.6 + 0.4 * app[..., 1], 0.55 + 0.45 * app[..., 2]], -1)
        rgb = hsv_to_rgb(hsv) * 255.0 * gain[:, None, None]
        body = rgb.clamp(0, 255).round().to(torch.int32)
        dark = (rgb * 0.55).clamp(0, 255).round().to(torch.int32)
        return level.cpu().numpy(), body.cpu().numpy(), dark.cpu().numpy()

    def _texture_windows(self) -> np.ndarray:
        """Read-only view ``[levels * num, _PAD, _PAD, H, W, 3]``: ``[j, oy, ox]`` is texture ``j`` offset by ``(ox, oy)``."""
        tex = self._textures
        s0, s1, s2, s3 = tex.strides
        return as_strided(tex, (tex.shape[0], _PAD, _PAD, self.height, self.width, 3), (s0, s1, s2, s1, s2, s3),
                          writeable=False)

    def _noise_windows(self):
        """Read-only views ``[bank - H W 3 + 1, H, W, 3]`` of the two noise banks: ``[o]`` is the frame at offset ``o``."""
        h, w = self.height, self.width
        return tuple(as_strided(a, (a.size - h * w * 3 + 1, h, w, 3), (1, w * 3, 3, 1), writeable=False)
                     for a in (self._noise_pos, self._noise_neg))

    # ------------------------------------------------------------------ the chain stage
    def compute(self, next_td: TensorDictBase, prev_td: TensorDictBase | None) -> TensorDictBase:
        """Draw the batch with OpenCV, stage by stage over the whole batch.

        Each stage (background copy, target bodies and stripes, discs, noise; target bodies and discs on the
        instance map; the pixel count) is one ``map`` over all frames' calls, exhausted by a ``deque`` in C, so
        there is no Python bytecode per OpenCV call. The frames are independent and every stage keeps each
        frame's drawing order, so the output is the one of a per-frame loop: pixel for pixel (tests/test_render_exact.py).
        """
        if next_td.batch_dims != 1:
            raise ValueError(f"RenderTransform: expected a tensordict with one batch dimension [B], got {next_td.batch_size}")
        b = next_td.batch_size[0]
        h, w = self.height, self.width
        dev = next_td.device
        corners, stripes, area, draw, discs = self._geometry(next_td)
        t = corners.shape[1]
        level, body, dark = self._colours(next_td)
        seed = next_td.get(("scene", "seed")).long().cpu().numpy()
        nb = self._num_base
        img = np.empty((b, h, w, 3), np.uint8)
        inst = np.zeros((b, h, w), np.uint8)
        frames, imaps = list(img), list(inst)
        fill, line, shift = cv2.fillConvexPoly, cv2.LINE_8, repeat(_SHIFT)
        # background: one copy per frame from a window of the texture bank
        windows = self._texture_windows()
        src = zip((level * nb + seed % nb).tolist(), ((seed // (nb * _PAD)) % _PAD).tolist(), ((seed // nb) % _PAD).tolist())
        _run(map(np.copyto, frames, map(windows.__getitem__, src)))
        # targets, in index order within each frame: body then its stripes (image), body (instance map)
        sel = np.flatnonzero(draw.reshape(-1))
        frame_of, target_of = sel // max(t, 1), sel % max(t, 1)
        fi = frame_of.tolist()
        polys = list(corners.reshape(-1, 4, 2)[sel])
        on_frames = list(map(frames.__getitem__, fi))
        if stripes is not None:
            n = len(fi)
            dst, pts, col = [None] * (2 * n), [None] * (2 * n), [None] * (2 * n)
            dst[0::2] = dst[1::2] = on_frames
            pts[0::2], pts[1::2] = polys, list(stripes.reshape(-1, *stripes.shape[2:])[sel])
            col[0::2], col[1::2] = body.reshape(-1, 3)[sel].tolist(), dark.reshape(-1, 3)[sel].tolist()
            _run(map(_call, [fill, cv2.fillPoly] * n, dst, pts, col, repeat(line), shift))
        else:
            _run(map(fill, on_frames, polys, body.reshape(-1, 3)[sel].tolist(), repeat(line), shift))
        _run(map(fill, map(imaps.__getitem__, fi), polys, (target_of + 1).tolist(), repeat(line), shift))
        # pixel boxes [B, T, 2] of the footprints (numpy's reductions over short axes are slow: explicit minima)
        c = [corners[:, :, i] for i in range(4)]
        lo, hi = self._boxes(np.minimum(np.minimum(c[0], c[1]), np.minimum(c[2], c[3])),
                             np.maximum(np.maximum(c[0], c[1]), np.maximum(c[2], c[3])))
        # occluder discs, above every target: drawn last, and they clear the instance map. Skipped: a disc off the
        # image (it draws nothing), and on the instance map one whose box meets no drawn footprint's (it is 0 there)
        if discs is not None:
            discs, d_lo, d_hi = discs
            kd = discs.shape[1]
            on = ((d_hi[..., 0] > d_lo[..., 0]) & (d_hi[..., 1] > d_lo[..., 1])).reshape(-1)  # box on the image
            dsel = np.flatnonzero(on)
            meet = _meet(d_lo[:, :, None], d_hi[:, :, None], lo[:, None], hi[:, None]) & draw[:, None]  # [B, Kd, T]
            isel = np.flatnonzero(on & torch.from_numpy(meet).any(-1).numpy().reshape(-1))
            occ_rgb = [[int(round(min(255.0, c * g))) for c in _OCCLUDER_RGB] for g in self._gains]
            flat = discs.reshape(-1, _RIM, 2)
            _run(map(fill, map(frames.__getitem__, (dsel // kd).tolist()), list(flat[dsel]),
                     map(occ_rgb.__getitem__, level[dsel // kd].tolist()), repeat(line), shift))
            _run(map(fill, map(imaps.__getitem__, (isel // kd).tolist()), list(flat[isel]), repeat(0), repeat(line), shift))
        # noise: saturating add and subtract of the bank's frames at offsets from self.generator
        if self._noise_pos is not None:
            span = self._noise_pos.size - h * w * 3
            off = torch.randint(0, span + 1, (b,), generator=self.generator, device=self.generator.device).tolist()
            pos, neg = self._noise_windows()
            _run(map(cv2.add, frames, map(pos.__getitem__, off), frames))
            _run(map(cv2.subtract, frames, map(neg.__getitem__, off), frames))
        counts = self._count(imaps, lo, hi, draw, sel, frame_of, target_of)
        # channels-first view of the channels-last (HWC) buffer: torch.channels_last memory format, no copy
        pixels = torch.from_numpy(img).permute(0, 3, 1, 2)
        visible_px = torch.from_numpy(counts).to(area.device)
        visible = torch.where(area > 1e-6, visible_px / area.clamp(min=1e-6), torch.zeros_like(area)).clamp(max=1.0)
        out_dev = area.device if dev is None else dev
        next_td.set("pixels", pixels.to(out_dev))
        next_td.set(("truth", "instance_map"), torch.from_numpy(inst).to(out_dev))
        next_td.set(("truth", "visible"), visible.to(device=out_dev, dtype=torch.float32))
        return next_td

    def _count(self, imaps: list, lo: np.ndarray, hi: np.ndarray, draw: np.ndarray, sel: np.ndarray,
               frame_of: np.ndarray, target_of: np.ndarray) -> np.ndarray:
        """Visible pixels ``float32 [B, T]``: the pixels of value ``k + 1`` in the instance map.

        Those are the pixels of target ``k``'s footprint under no later target and no disc (targets are drawn in
        index order, discs last with 0). Each frame takes the cheaper way (``_COST``) of: one histogram of the
        non-zero pixels in the union of its drawn footprints' boxes (``lo``, ``hi`` ``[B, T, 2]``), or one count
        per drawn target over its box: ``countNonZero`` where no other drawn target's box meets it (only ``k + 1``
        and 0 can lie there), else the pixels equal to ``k + 1``. The counts are exact integers.
        """
        b, t = draw.shape
        w, h = self.width, self.height
        counts = np.zeros((b, t), np.float32)
        if len(sel) == 0:
            return counts
        meet = _meet(lo[:, :, None], hi[:, :, None], lo[:, None], hi[:, None]) & draw[:, :, None] & draw[:, None]
        meet[:, np.arange(t), np.arange(t)] = False  # [B, T, T]
        shared = torch.from_numpy(meet).any(-1).numpy().reshape(-1)[sel]  # (numpy's any over a short axis is slow)
        # the union of a frame's drawn boxes, [B, 2] each (empty for a frame with nothing drawn)
        u_lo = torch.from_numpy(np.where(draw[..., None], lo, (w, h))).amin(1).numpy()
        u_hi = torch.from_numpy(np.where(draw[..., None], hi, 0)).amax(1).numpy()
        u_px = np.maximum(u_hi - u_lo, 0).prod(-1)
        lo, hi = lo.reshape(-1, 2)[sel], hi.reshape(-1, 2)[sel]
        ext = np.maximum(hi - lo, 0)
        px = ext[:, 0] * ext[:, 1]
        c_cnz, c_eq, c_px, c_hist, c_hpx = _COST
        roi_cost = np.bincount(frame_of, np.where(shared, c_eq, c_cnz) + c_px * px, b)
        whole = (roi_cost > c_hist + c_hpx * u_px) & (u_px > 0) & (u_px < 2**24)  # float32 bins: exact below 2**24
        full = np.flatnonzero(whole)
        if len(full):
            m = list(map(operator.getitem, map(imaps.__getitem__, full.tolist()),
                         zip(map(slice, u_lo[full, 1].tolist(), u_hi[full, 1].tolist()),
                             map(slice, u_lo[full, 0].tolist(), u_hi[full, 0].tolist()))))
            hists = map(cv2.calcHist, zip(m), repeat([0]), m, repeat([t]), repeat([1, t + 1]))
            counts[full] = np.stack(list(hists))[:, :, 0]
        for pick, fn in ((~shared, cv2.countNonZero), (shared, None)):
            j = np.flatnonzero(pick & ~whole[frame_of] & (px > 0))
            if not len(j):
                continue
            rois = map(operator.getitem, map(imaps.__getitem__, frame_of[j].tolist()),
                       zip(map(slice, lo[j, 1].tolist(), hi[j, 1].tolist()), map(slice, lo[j, 0].tolist(), hi[j, 0].tolist())))
            n = map(fn, rois) if fn is not None else map(np.count_nonzero, map(np.equal, rois, (target_of[j] + 1).tolist()))
            counts[frame_of[j], target_of[j]] = np.fromiter(n, np.float32, len(j))
        return counts


def _meet(lo_a: np.ndarray, hi_a: np.ndarray, lo_b: np.ndarray, hi_b: np.ndarray) -> np.ndarray:
    """Whether pixel boxes ``[..., 2]`` (``lo`` inclusive, ``hi`` exclusive) overlap, broadcast over ``...``."""
    return ((lo_a[..., 0] < hi_b[..., 0]) & (hi_a[..., 0] > lo_b[..., 0]) &
            (lo_a[..., 1] < hi_b[..., 1]) & (hi_a[..., 1] > lo_b[..., 1]))


def _run(calls) -> None:
    """Exhaust an iterator (of OpenCV calls) in C."""
    deque(calls, maxlen=0)
