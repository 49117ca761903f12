"""``TargetEstimateTransform``: a batched Kalman filter over the tracked target's back-projected detections.

Each step the tracked target's detection (``("ibvs", "box" | "found")``, as the IBVS state picks it) is
back-projected to the ground from the camera pose (``geometry.fov.ground_point_from_box``)
and fed to a constant-velocity or constant-acceleration Kalman filter (``tracking_rl.estimation.kalman``); with
no detection (missed, hidden by an occluder) the filter only predicts. The measurement noise is
``meas_std_px`` pixels at the target's depth: ``sigma = meas_std_px * z_c / f``.

Writes ``("estimate", "mean")`` ``[n]``, ``("estimate", "cov")`` ``[n, n]``, ``("estimate", "ready")`` ``[1]``
(a detection has initialised the filter), ``("estimate", "position" | "velocity" | "acceleration")`` ``[2]``
(metres, m/s, m/s^2 on the ground; acceleration zero for ``"cv"``). Stateless: the filter's state travels in
the tensordict, so partial resets and checkpoints need no care.
"""
from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torchrl.data import Categorical, Unbounded

from tracking_rl.geometry.camera import Camera, camera_rotation
from tracking_rl.estimation import kalman
from tracking_rl.geometry.fov import ground_point_from_box
from tracking_rl.transforms.base import ChainTransform
from tracking_rl.transforms.detections import ensure_group


class TargetEstimateTransform(ChainTransform):
    def __init__(self, camera: Camera, dt: float, *, model: str, accel_std: float, meas_std_px: float,
                 init_vel_std: float, init_acc_std: float):
        super().__init__(in_keys=[("ibvs", "box"), ("ibvs", "found"), ("uav", "position")]
                         + ([("uav", "attitude")] if camera.mount == "body" else []),
                         out_keys=[("estimate", "mean")])
        self.n = kalman.state_dim(model)
        if meas_std_px <= 0:
            raise ValueError(f"task.kalman.meas_std_px: expected a positive pixel std, got {meas_std_px}")
        self.camera, self.dt, self.model = camera, float(dt), model
        self.F = kalman.transition(model, dt)
        self.Q = kalman.process_noise(model, dt, accel_std)
        self.H = kalman.measurement_matrix(model)
        self.meas_std_px, self.init_vel_std, self.init_acc_std = float(meas_std_px), float(init_vel_std), float(init_acc_std)
        self.R_wc, self.K_cam = camera.rotation(), camera.intrinsics()  # built once, not every step

    def transform_observation_spec(self, observation_spec):
        b, dev, n = observation_spec.shape, observation_spec.device, self.n
        group = ensure_group(observation_spec, "estimate")
        group["mean"] = Unbounded(shape=(*b, n), device=dev)
        group["cov"] = Unbounded(shape=(*b, n, n), device=dev)
        group["ready"] = Categorical(2, shape=(*b, 1), dtype=torch.bool, device=dev)
        for key in ("position", "velocity", "acceleration"):
            group[key] = Unbounded(shape=(*b, 2), device=dev)
        return observation_spec

    def measurement(self, td: TensorDictBase):
        """Ground position ``[B, 2]`` of the tracked target's detection, whether there is one, and its std (m)."""
        box, found = td.get(("ibvs", "box")), td.get(("ibvs", "found")).squeeze(-1)
        cam = td.get(("uav", "position"))
        rot = self.R_wc  # the current R_WC: the mounting's for a gimbal, turned by the attitude for a body-fixed camera
        if self.camera.mount == "body":
            rot = camera_rotation("body", rot, td.get(("uav", "attitude")).to(cam))
        ground = ground_point_from_box(box, cam, self.camera, rot_wc=rot, k=self.K_cam)[..., :2]
        found = found & torch.isfinite(ground).all(-1)
        ground = torch.where(found.unsqueeze(-1), ground, torch.zeros_like(ground))
        return ground, found, self.meas_std_px * cam[..., 2] / self.camera.focal_y

    def compute(self, td: TensorDictBase, prev_td: TensorDictBase | None) -> TensorDictBase:
        z, found, std = self.measurement(td)
        b, dev, dtype = z.shape[0], z.device, z.dtype
        R = torch.diag_embed((std**2).unsqueeze(-1).expand(b, 2))
        x0, p0 = kalman.initial_state(z, self.model, pos_std=1.0, vel_std=self.init_vel_std, acc_std=self.init_acc_std)
        p0[:, 0, 0] = p0[:, 1, 1] = std**2  # the first measurement's own noise
        if prev_td is None:
            x, P, ready = x0, p0, found
        else:
            x, P = prev_td.get(("estimate", "mean")), prev_td.get(("estimate", "cov"))
            ready_prev = prev_td.get(("estimate", "ready")).squeeze(-1)
            F, Q, H = self.F.to(dev, dtype), self.Q.to(dev, dtype), self.H.to(dev, dtype)
            x, P = kalman.predict(x, P, F, Q)
            x, P = kalman.update(x, P, z, H, R, found & ready_prev)
            start = found & ~ready_prev
            x = torch.where(start.unsqueeze(-1), x0, x)
            P = torch.where(start[:, None, None], p0, P)
            ready = ready_prev | found
        none = ~ready
        x = torch.where(none.unsqueeze(-1), torch.zeros_like(x), x)
        P = torch.where(none[:, None, None], p0, P)
        td.set(("estimate", "mean"), x)
        td.set(("estimate", "cov"), P)
        td.set(("estimate", "ready"), ready.unsqueeze(-1))
        td.set(("estimate", "position"), x[..., 0:2])
        td.set(("estimate", "velocity"), x[..., 2:4])
        td.set(("estimate", "acceleration"), x[..., 4:6] if self.n == 6 else torch.zeros_like(z))
        return td
