"""``RenderTransform``: the world state -> camera image, instance map and pixel-based visible fraction.

Writes (batch ``[B]``, ``T`` targets, image ``H x W`` from the camera):

* ``"pixels"`` ``uint8 [B, 3, H, W]``, RGB, channels first;
* ``("truth", "instance_map")`` ``uint8 [B, H, W]``: 0 background, ``k + 1`` where target ``k`` is the top-most
  target (targets are drawn in index order, so a later target occludes an earlier one);
* ``("truth", "visible")`` ``[B, T]`` (overwrites the env's box-based value): visible pixels of target ``k`` over
  the analytic area (shoelace formula) of its full projected footprint polygon, inside the image or not;
  0 for a target with a corner behind the camera or a footprint under 1e-6 px^2. Pixel counting is discrete, so
  the ratio is capped at 1.

Drawing is OpenCV C++ (``fillConvexPoly`` / ``fillPoly`` with 4 fractional bits) per frame in a plain Python loop
over the batch; all geometry (projection of footprints and stripes, colours) is batched torch code beforehand.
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
"""
from __future__ import annotations

import functools
import time

import cv2
import numpy as np
import torch
from tensordict import TensorDictBase
from torchrl.data import Bounded, Composite, Unbounded

from envs.uav_env import UAVTrackingEnv
from tracking_rl.geometry.camera import Camera, footprint_corners, project
from tracking_rl.transforms.base import ChainTransform

_SHIFT = 4  # fractional bits of the polygon coordinates given to OpenCV
_SCALE = float(1 << _SHIFT)
_PAD = 32  # texture margin: background offsets range over [0, _PAD)
_LEVELS = 5  # brightness levels precomputed per texture
_NOISE_FRAMES = 4  # noise bank length, in frames
_STRIPES = 2
_RIM = 32  # vertices of an occluder disc's outline
_OCCLUDER_RGB = (96, 78, 66)  # table tops: a dark, unsaturated brown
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


@functools.lru_cache(maxsize=8)
def _banks(width: int, height: int, num_textures: int, background: str, jitter: float, noise_std: float):
    """Cached, read-only: gain levels, textures at each gain ``[levels * num, H + pad, W + pad, 3]``, noise bank."""
    base = make_textures(width, height, num_textures, background)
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
                     ("targets", "appearance"), ("scene", "seed")],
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
        return cls(base.camera, base.rotation, base.intrinsics, **kwargs)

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
        cam_pos = td.get(("uav", "position")).float()
        pos = td.get(("targets", "position")).float()
        size = td.get(("targets", "size")).float()
        heading = td.get(("targets", "heading")).float()
        b, t = pos.shape[:2]
        R, K = self.world_R.to(pos.device), self.world_K.to(pos.device)
        uv, z = project(footprint_corners(pos, size, heading).reshape(b, t * 4, 3), cam_pos, R, K)
        uv, z = uv.reshape(b, t, 4, 2), z.reshape(b, t, 4)
        front = (z > 0).all(-1)
        area = torch.where(front, polygon_area(uv), torch.zeros_like(uv[..., 0, 0]))
        lo, hi = uv.amin(-2), uv.amax(-2)
        on_image = (hi[..., 0] > 0) & (lo[..., 0] < self.width) & (hi[..., 1] > 0) & (lo[..., 1] < self.height)
        draw = front & on_image & (area > 1e-6)
        uv = inset_polygon(uv, area)
        stripes = None
        if self.target_texture:
            phase = td.get(("targets", "appearance"))[..., 3].float()
            frac = ((torch.arange(_STRIPES, device=pos.device) + phase.unsqueeze(-1)) / _STRIPES) % 1.0  # [B, T, S]
            x_local = (0.1 + 0.8 * frac - 0.5) * size[..., :1]
            direction = torch.stack([torch.cos(heading), torch.sin(heading)], -1).unsqueeze(-2)
            centre = pos.unsqueeze(-2) + direction * x_local.unsqueeze(-1)
            s_size = torch.stack([0.12 * size[..., 0], 0.9 * size[..., 1]], -1).unsqueeze(-2).expand(b, t, _STRIPES, 2)
            s_corners = footprint_corners(centre, s_size, heading.unsqueeze(-1).expand(b, t, _STRIPES))
            suv, _ = project(s_corners.reshape(b, t * _STRIPES * 4, 3), cam_pos, R, K)
            suv = suv.reshape(b, t, _STRIPES, 4, 2)
            stripes = self._to_cv(inset_polygon(suv, polygon_area(suv)))
        return self._to_cv(uv), stripes, area, draw, self._occluder_polygons(td, cam_pos, R, K)

    def _occluder_polygons(self, td: TensorDictBase, cam_pos, R, K):
        """OpenCV polygons ``[B, Kd, _RIM, 2]`` of the occluder discs' projected rims, or ``None`` without discs."""
        if "occluders" not in td.keys() or td.get(("occluders", "radius")).shape[-1] == 0:
            return None
        centre = td.get(("occluders", "centre")).float()
        height = td.get(("occluders", "height")).float()
        radius = td.get(("occluders", "radius")).float()
        b, kd = radius.shape
        ang = torch.arange(_RIM, device=centre.device) * (2 * torch.pi / _RIM)
        rim = centre.unsqueeze(-2) + radius[..., None, None] * torch.stack([torch.cos(ang), torch.sin(ang)], -1)
        rim = torch.cat([rim, height[..., None, None].expand(b, kd, _RIM, 1)], -1)
        uv, _ = project(rim.reshape(b, kd * _RIM, 3), cam_pos, R, K)
        return self._to_cv(uv.reshape(b, kd, _RIM, 2))

    @staticmethod
    def _to_cv(uv: torch.Tensor) -> np.ndarray:
        return ((uv - 0.5).clamp(-1e6, 1e6) * _SCALE).round().to(torch.int32).numpy()

    def _colours(self, td: TensorDictBase):
        """Per-frame brightness level (a hash of the scene seed) and the target body / stripe colours, as lists."""
        app = td.get(("targets", "appearance")).float()
        seed = td.get(("scene", "seed")).long()
        u = ((seed * 1103515245 + 12345) % (2**31)).float() / 2**31
        level = (u * len(self._gains)).long().clamp(max=len(self._gains) - 1)  # [B]
        gain = torch.tensor(self._gains, dtype=torch.float32, device=app.device)[level]
        hsv = torch.stack([app[..., 0], 0.6 + 0.4 * app[..., 1], 0.55 + 0.45 * app[..., 2]], -1)
        rgb = hsv_to_rgb(hsv) * 255.0 * gain[:, None, None]
        body = rgb.clamp(0, 255).round().to(torch.int32)
        dark = (rgb * 0.55).clamp(0, 255).round().to(torch.int32)
        return level.numpy().tolist(), body.numpy().tolist(), dark.numpy().tolist()

    def _count_boxes(self, uv_cv: np.ndarray, draw: torch.Tensor):
        """Integer ROIs ``[B, T, 4]`` (x0, y0, x1, y1) around each footprint, and whether it overlaps another drawn one."""
        uv = torch.from_numpy(uv_cv).float() / _SCALE
        lo = uv.amin(-2).floor().long() - 1
        hi = uv.amax(-2).ceil().long() + 2
        lim = torch.tensor([self.width, self.height])
        lo, hi = lo.clamp(min=0), torch.minimum(hi.clamp(min=0), lim)
        roi = torch.cat([lo, hi], -1)
        ov = ((lo.unsqueeze(-2) < hi.unsqueeze(-3)) & (hi.unsqueeze(-2) > lo.unsqueeze(-3))).all(-1)  # [B, T, T]
        ov &= draw.unsqueeze(-1) & draw.unsqueeze(-2)
        ov &= ~torch.eye(draw.shape[-1], dtype=torch.bool)
        return roi.numpy().tolist(), ov.any(-1).numpy().tolist()

    # ------------------------------------------------------------------ the chain stage
    def compute(self, next_td: TensorDictBase, prev_td: TensorDictBase | None) -> TensorDictBase:
        if next_td.batch_dims != 1:
            raise ValueError(f"RenderTransform: expected a tensordict with one batch dimension [B], got {next_td.batch_size}")
        b = next_td.batch_size[0]
        h, w, n = self.height, self.width, self.height * self.width * 3
        dev = next_td.device
        corners, stripes, area, draw, discs = self._geometry(next_td)
        t = corners.shape[1]
        occ_rgb = None
        if discs is not None:
            occ_rgb = [[int(round(min(255.0, c * g))) for c in _OCCLUDER_RGB] for g in self._gains]
        levels, body, dark = self._colours(next_td)
        rois, shared = self._count_boxes(corners, draw.cpu())
        seeds = next_td.get(("scene", "seed")).long().cpu().numpy().tolist()
        draw_lists = [[k for k in range(t) if row[k]] for row in draw.cpu().numpy().tolist()]
        noise_off = None
        if self._noise_pos is not None:
            span = self._noise_pos.size - n
            noise_off = torch.randint(0, span + 1, (b,), generator=self.generator, device=self.generator.device).tolist()
        img = np.empty((b, h, w, 3), np.uint8)
        inst = np.zeros((b, h, w), np.uint8)
        counts = np.zeros((b, t), np.float32)
        cov = np.zeros((b, h, w), np.uint8)
        tex, nb = self._textures, self._num_base
        fill, fill_poly, line, count = cv2.fillConvexPoly, cv2.fillPoly, cv2.LINE_8, cv2.countNonZero
        for i in range(b):
            s = seeds[i]
            ox, oy = (s // nb) % _PAD, (s // (nb * _PAD)) % _PAD
            frame, imap = img[i], inst[i]
            frame[...] = tex[levels[i] * nb + s % nb, oy:oy + h, ox:ox + w]
            ks = draw_lists[i]
            if ks:
                cb, cd, poly = body[i], dark[i], corners[i]
                for k in ks:
                    fill(frame, poly[k], cb[k], line, _SHIFT)
                    if stripes is not None:
                        fill_poly(frame, stripes[i, k], cd[k], line, _SHIFT)
                    fill(imap, poly[k], k + 1, line, _SHIFT)
            if discs is not None:  # above every target: drawn last, and they clear the instance map
                for disc in discs[i]:
                    fill(frame, disc, occ_rgb[levels[i]], line, _SHIFT)
                    fill(imap, disc, 0, line, _SHIFT)
            if ks:
                row, c = rois[i], counts[i]
                if discs is not None or any(shared[i][k] for k in ks):
                    # visible pixels of k = new pixels it adds to a coverage mask drawn from the top down
                    cover = cov[i]
                    if discs is not None:
                        for disc in discs[i]:
                            fill(cover, disc, 1, line, _SHIFT)
                    for k in reversed(ks):
                        x0, y0, x1, y1 = row[k]
                        if x1 > x0 and y1 > y0:
                            sub = cover[y0:y1, x0:x1]
                            before = count(sub)
                            fill(cover, poly[k], 1, line, _SHIFT)
                            c[k] = count(sub) - before
                else:
                    for k in ks:
                        x0, y0, x1, y1 = row[k]
                        if x1 > x0 and y1 > y0:
                            c[k] = count(imap[y0:y1, x0:x1])
            if noise_off is not None:
                o = noise_off[i]
                cv2.add(frame, self._noise_pos[o:o + n].reshape(h, w, 3), frame)
                cv2.subtract(frame, self._noise_neg[o:o + n].reshape(h, w, 3), frame)
        # channels-first view of the channels-last (HWC) buffer: torch.channels_last memory format, no copy
        pixels = torch.from_numpy(img).permute(0, 3, 1, 2)
        visible_px = torch.from_numpy(counts).to(area.device)
        visible = torch.where(area > 1e-6, visible_px / area.clamp(min=1e-6), torch.zeros_like(area)).clamp(max=1.0)
        out_dev = area.device if dev is None else dev
        next_td.set("pixels", pixels.to(out_dev))
        next_td.set(("truth", "instance_map"), torch.from_numpy(inst).to(out_dev))
        next_td.set(("truth", "visible"), visible.to(device=out_dev, dtype=torch.float32))
        return next_td


def bench_render(width: int = 128, height: int = 128, num_targets: int = 10, num_frames: int = 4096, batch: int = 256) -> float:
    """Frames per second of ``RenderTransform`` (defaults: texture, noise, stripes) on a ``UAVTrackingEnv`` scene.

    The scene is ``batch`` envs with ``num_targets`` targets at ``width x height``; the transform is timed over
    ``num_frames`` frames (whole batches, after one warm-up), including geometry and the tensordict writes.
    Run: ``python -c "from tracking_rl.transforms.render import bench_render as b; print(b(128, 128, 10, 8192))"``.
    """
    batch = max(1, min(batch, num_frames))
    env = UAVTrackingEnv({"num_envs": batch, "targets": {"num": num_targets},
                          "camera": {"width": width, "height": height}}, seed=0)
    td = env.reset()
    render = RenderTransform.from_env(env)
    render.generator = env.generator
    render.forward(td.clone())
    reps = max(1, num_frames // batch)
    start = time.perf_counter()
    for _ in range(reps):
        render.forward(td.clone())
    return reps * batch / (time.perf_counter() - start)
