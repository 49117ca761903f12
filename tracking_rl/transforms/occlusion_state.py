"""``OcclusionStateTransform``: the IBVS state plus occlusion-aware features, each switchable for ablation.

``observation = [s_ibvs (6, seed drl_ibvs eq. 8; +2 with task.state_attitude, +3 with task.state_command, +1 with
task.state_found, +1 with task.state_altitude: tracking_rl.transforms.ibvs_state), features...]`` (then, with
``task.history``, the history frames: tracking_rl.transforms.history) with ``features`` any of (in this order):

* ``"estimate"`` (3): the Kalman estimate's image error ``(e_x, e_y)`` (the estimated ground position
  projected into the image, normalised as eq. 8) and ``1`` while the target is not detected (0 otherwise): what
  keeps a policy on the target while it is hidden;
* ``"t_occ"`` (3): the urgency ``1 - min(t_occ, H) / H`` of the exact time to occlusion (thesis sec. 3.4-3.5,
  :func:`tracking_rl.geometry.time_to_occlusion.time_to_occlusion`, from the Kalman position, velocity and acceleration
  and the UAV's own position and velocity) over the horizon ``H``, and the target's position relative to the
  shadow of the disc it meets first (nearest shadow if none), in shadow radii, clipped to ``+-REL_CLIP`` and
  scaled to ``[-1, 1]``: which way to move so that the shadow misses it. ``formula="thesis"`` takes ``t_occ``
  from the thesis's own formulas instead (eq. 3.5 for the constant-velocity filter, eq. 3.10 for the
  constant-acceleration one; :func:`~tracking_rl.geometry.time_to_occlusion.thesis_time_to_occlusion_linear` and
  ``..._accel``, chosen by ``accel_case``: the Kalman model is ``ca``), which ignore the UAV's motion and treat the shadow's border as a point or a straight line);
* ``"t_exit"`` (1): the urgency of the time until the target leaves the field of view
  (:func:`~tracking_rl.geometry.fov.time_to_exit_fov`; for a camera with mounting angles or a body-fixed one,
  its tilted form with the current rotation, held over the horizon);
* ``"depth"`` (1): ``log(D / depth_ref)`` with ``D = H_t F / P`` by triangle similarity (thesis ch. 5, Eq. 2;
  :func:`~tracking_rl.geometry.fov.depth_from_box_height`), ``P`` the detection's box height in pixels and
  ``H_t`` an assumed target extent (``target_extent_m``): the thesis's known-size assumption, so it is biased
  by the target's heading; 0 without a detection.

The camera's orientation is the current one of each frame: the mounting rotation for a gimbal (``camera.mount``),
turned by ``("uav", "attitude")`` for a body-fixed camera (``tracking_rl.geometry.camera.camera_rotation``); it
enters the image error, ``t_exit`` and the thesis formulas (the exact ``t_occ`` and the shadows depend on the camera
centre only). Every feature is 0 until the Kalman filter has a first detection. Also writes ``("occlusion", "t_occ" |
"t_exit" | "depth")`` ``[1]`` (seconds, capped at ``H``; metres) for inspection.
"""
from __future__ import annotations

import math

import torch
from tensordict import TensorDictBase
from torchrl.data import Unbounded

from tracking_rl.geometry.camera import Camera, camera_rotation, project
from tracking_rl.geometry.fov import depth_from_box_height, time_to_exit_fov
from tracking_rl.geometry.time_to_occlusion import (
    thesis_time_to_occlusion_accel,
    thesis_time_to_occlusion_linear,
    time_to_occlusion,
)
from tracking_rl.transforms.base import ChainTransform
from tracking_rl.transforms.detections import ensure_group

FEATURES = {"estimate": 3, "t_occ": 3, "t_exit": 1, "depth": 1}
FORMULAS = ("exact", "thesis")
REL_CLIP = 4.0


def urgency(t: torch.Tensor, horizon: float) -> torch.Tensor:
    """``1 - min(t, H) / H``: 1 when the event is now, 0 when it is ``H`` seconds away or more (or never)."""
    return 1.0 - t.clamp(min=0.0, max=horizon) / horizon


class OcclusionStateTransform(ChainTransform):
    def __init__(self, camera: Camera, *, features, horizon_s: float, target_extent_m: float, depth_ref: float,
                 formula: str, accel_case: bool = False, base_dim: int = 6):
        body = camera.mount == "body"
        super().__init__(in_keys=["observation", ("estimate", "mean")] + ([("uav", "attitude")] if body else []),
                         out_keys=["observation"])
        features = tuple(features)
        bad = [f for f in features if f not in FEATURES]
        if bad or len(set(features)) != len(features):
            raise ValueError(f"task.features: expected distinct names from {tuple(FEATURES)}, got {list(features)}")
        if formula not in FORMULAS:
            raise ValueError(f"task.t_occ_formula: expected one of {FORMULAS}, got {formula!r}")
        self.formula, self.accel_case = formula, bool(accel_case)
        self.base_dim = int(base_dim)  # the IBVS state's length (tracking_rl.transforms.ibvs_state.state_dim)
        if horizon_s <= 0 or target_extent_m <= 0 or depth_ref <= 0:
            raise ValueError("task.horizon_s, task.target_extent_m and task.depth_ref must be positive, got "
                             f"{horizon_s}, {target_extent_m}, {depth_ref}")
        order = [f for f in FEATURES if f in features]  # a fixed order: the observation layout never depends on it
        self.features, self.camera, self.horizon = tuple(order), camera, float(horizon_s)
        self.target_extent, self.depth_ref = float(target_extent_m), float(depth_ref)
        self.R, self.K = camera.rotation(), camera.intrinsics()
        # a nadir gimbal camera takes time_to_exit_fov's rectangle; any other its tilted form with the current R_WC
        self._tilted = body or bool(camera.roll_deg or camera.pitch_deg or camera.yaw_deg)

    @property
    def obs_dim(self) -> int:
        return self.base_dim + sum(FEATURES[f] for f in self.features)

    def transform_observation_spec(self, observation_spec):
        b, dev = observation_spec.shape, observation_spec.device
        observation_spec["observation"] = Unbounded(shape=(*b, self.obs_dim), device=dev)
        group = ensure_group(observation_spec, "occlusion")
        for key in ("t_occ", "t_exit", "depth"):
            group[key] = Unbounded(shape=(*b, 1), device=dev)
        return observation_spec

    # ------------------------------------------------------------------ features
    def _rotation(self, td: TensorDictBase, like: torch.Tensor) -> torch.Tensor:
        """This frame's ``R_WC``: ``[3, 3]`` for a gimbal, ``[B, 3, 3]`` for a body-fixed camera."""
        if self.camera.mount == "gimbal":
            return self.R.to(like)
        return camera_rotation("body", self.R, td.get(("uav", "attitude")).to(like))

    def _image_error(self, pos: torch.Tensor, cam: torch.Tensor, rot: torch.Tensor) -> torch.Tensor:
        ground = torch.cat([pos, torch.zeros_like(pos[..., :1])], -1).unsqueeze(-2)
        uv, depth = project(ground, cam, rot, self.K.to(pos))
        uv = uv.squeeze(-2)
        w, h = self.camera.width, self.camera.height
        err = torch.stack([(uv[..., 0] - w / 2) / (w / 2), (uv[..., 1] - h / 2) / (h / 2)], -1)
        return err.masked_fill_(~(depth > 0), 0.0).clamp_(-REL_CLIP, REL_CLIP)

    def _t_occ(self, td, pos, vel, acc, cam, cam_v, rot):
        centre, height = td.get(("occluders", "centre")), td.get(("occluders", "height"))
        radius = td.get(("occluders", "radius"))
        b = pos.shape[0]
        if radius.shape[-1] == 0:
            return torch.full((b,), math.inf, device=pos.device), torch.zeros_like(pos)
        if self.formula == "exact":
            t = time_to_occlusion(pos, vel, acc, cam, cam_v, centre, height, radius, horizon=self.horizon, reduce=False)
        else:
            p, v, a, c = pos.unsqueeze(-2), vel.unsqueeze(-2), acc.unsqueeze(-2), cam.unsqueeze(-2)
            r = rot if rot.dim() == 2 else rot.unsqueeze(-3)  # [B, 1, 3, 3] against the disc axis
            if self.accel_case:  # the thesis's Case 2 for a constant-acceleration estimate, Case 1 otherwise
                t = thesis_time_to_occlusion_accel(p, v, a, c, centre, height, radius, rot_wc=r)
            else:
                t = thesis_time_to_occlusion_linear(p, v, c, centre, height, radius, rot_wc=r)
            t = torch.nan_to_num(t, nan=math.inf)  # eq. 3.5 at zero speed: 0 / 0
        # the shadows (disc_shadow's arithmetic; the camera-above check was done by the t_occ functions)
        c = cam.unsqueeze(-2)
        z = c[..., 2]
        k = z / (z - height)
        c_xy = c[..., :2]
        s_centre = c_xy + (centre - c_xy) * k.unsqueeze(-1)
        rel = (pos.unsqueeze(-2) - s_centre) / (radius * k).unsqueeze(-1)  # [B, K, 2] in shadow radii
        # earliest entry, else the nearest shadow
        first = torch.where(torch.isfinite(t), t, rel.norm(dim=-1).add_(self.horizon))
        j = first.argmin(-1)
        rel_j = rel.gather(1, j.view(b, 1, 1).expand(b, 1, 2)).squeeze(1)
        return t.amin(-1), rel_j.clamp_(-REL_CLIP, REL_CLIP).div_(REL_CLIP)

    def compute(self, td: TensorDictBase, prev_td: TensorDictBase | None) -> TensorDictBase:
        feats = self.features
        ready = td.get(("estimate", "ready")).squeeze(-1)
        pos, vel = td.get(("estimate", "position")), td.get(("estimate", "velocity"))
        acc = td.get(("estimate", "acceleration"))
        cam = td.get(("uav", "position"))
        # horizontal velocity only ([B, 2], which the formulas take as level flight): the vertical rate changes the
        # shadow only slowly
        cam_v = td.get(("uav", "velocity"))[..., :2]
        b, dev = pos.shape[0], pos.device
        rot = self._rotation(td, pos)
        out = [td.get("observation")[..., :self.base_dim]]
        inf = None
        if "t_occ" not in feats or "t_exit" not in feats:
            inf = torch.full((b,), math.inf, device=dev)
        t_occ = t_exit = inf
        if "estimate" in feats or "depth" in feats:
            found = td.get(("ibvs", "found")).squeeze(-1)
        if "estimate" in feats:
            out += [self._image_error(pos, cam, rot), (~found).unsqueeze(-1)]
        if "t_occ" in feats:
            t_occ, rel = self._t_occ(td, pos, vel, acc, cam, cam_v, rot)
            out += [urgency(t_occ, self.horizon).unsqueeze(-1), rel]
        if "t_exit" in feats:
            t_exit = time_to_exit_fov(pos, vel, acc, cam, cam_v, self.camera, horizon=self.horizon,
                                      rot_wc=rot if self._tilted else None)
            out.append(urgency(t_exit, self.horizon).unsqueeze(-1))
        if "depth" in feats:
            box = td.get(("ibvs", "box"))
            p = (box[..., 3] - box[..., 1]).clamp_(min=1.0)
            depth = depth_from_box_height(p, self.target_extent, self.camera.focal_y).masked_fill_(~found, 0.0)
            out.append(torch.log(depth.clamp(min=1e-3).div_(self.depth_ref)).masked_fill_(~found, 0.0).unsqueeze(-1))
        else:
            depth = torch.zeros(b, device=dev)
        obs = torch.cat([o.to(torch.float32) for o in out], -1)
        obs[:, self.base_dim:].masked_fill_(~ready.unsqueeze(-1), 0.0)
        td.set("observation", obs)
        for key, value in (("t_occ", t_occ.clamp(max=self.horizon)), ("t_exit", t_exit.clamp(max=self.horizon)),
                           ("depth", depth)):
            td.set(("occlusion", key), value.to(torch.float32).unsqueeze(-1))
        return td
