"""Classical, non-privileged controllers for the ``ibvs`` and ``occlusion`` tasks: ``pid`` and ``ibvs``.

Unlike the scripted references (``tracking_rl.agents.scripted``) they read only what an onboard controller has:
the IBVS state the chain writes (``("ibvs", "error")`` ``[e_x, e_y, e_a]``, ``("ibvs", "rate")``,
``("ibvs", "found")``, ``tracking_rl.transforms.ibvs_state``) and the UAV's altitude ``("uav", "position")[..., 2]``
(an altimeter), and output the DDPG family's ``[-1, 1]`` action (``NormalizedActionTransform``). The gains and
limits are ``controller.*`` (``tracking_rl/core/schema.py``, ``ControllerConfig``).

Features. The box centre in normalised image coordinates relative to the image centre the errors use,
``x = e_x (W/2) / f_x``, ``y = e_y (H/2) / f_y`` (``x = (u - c_x) / f_x`` up to the constant ``(W/2 - c_x) / f_x``,
zero for a centred principal point), and the area feature ``s_a = sqrt(A / A_d) = e_a + 1`` (desired value 1).
Depth of the target: ``Z = z / (-d_z)`` with ``z`` the altitude above the ground and ``d = R_WC [x, y, 1]`` the
viewing ray in the world (``Z = z`` for the nadir camera).

Signs (``geometry.camera``: OpenCV camera frame, x to the image right, y to the image bottom, z along the optical
axis; looking straight down, image right = world +x and image top = world +y, ``R_WC = diag(1, -1, -1)``). A
camera translating along its +x sees a ground point move to the image left (``dx/dt = -v_x / Z``); along its +y,
up the image; along its +z (towards the ground) the box grows (``ds_a/dt = s_a v_z / Z``). Hence both laws command
a camera-frame velocity ``v_c`` with ``v_cx`` of the sign of ``e_x``, ``v_cy`` of the sign of ``e_y`` and ``v_cz``
of the opposite sign of ``e_a``, and send ``R_WC v_c`` to the world: for the nadir camera
``(v_x, v_y, v_z)_W = (+v_cx, -v_cy, -v_cz)``, i.e. a target right of centre -> fly east (+x), below centre ->
fly south (-y), box too large (too low) -> climb (+z).

``pid`` (per axis, the altitude-scheduled PID): ``u = Z (k_p e + k_i I + k_d de/dt)`` for ``e`` in ``(x, y, e_a)``,
``v_c = (u_x, u_y, -u_a)``. Multiplying by the depth makes the lateral loop the same at every altitude
(``dx/dt = -v_cx / Z = -(k_p x + ...)``: the gains are rates in 1/s). The derivative is the chain's measured rate
(``("ibvs", "rate")``, converted like the errors; no derivative kick). Output limits: ``|u_x|, |u_y| <= v_max_xy``,
``|u_a| <= v_max_z``. Anti-windup by conditional integration (clamping): the integral ``I += e dt`` is not updated
on an axis whose output is saturated with the error pushing it further into saturation, nor while the target is
not found, and it is always clamped to ``|I| <= i_limit`` (normalised error x s). The integral is per env state in
the TensorDict, ``("controller", "integral")`` ``[3]``: :func:`action_adapter` adds a ``TensorDictPrimer`` to the
task's chain, so the environment carries it through ``step`` / ``step_mdp`` and zeroes it where an episode resets
(partial resets of a batched env included); the policy reads it and writes the next value in its place.

``ibvs`` (Chaumette & Hutchinson 2006, "Visual servo control part I", eq. 3-4 and 11-13, with the area feature
of Chaumette 2004, "Image moments"): ``v_c = -lambda L^+ e`` with ``e = (x, y, s_a - 1)`` and the interaction
matrix of the point and of the area of a planar object parallel to the image plane at depth ``Z``::

    L = [[-1/Z,    0, x/Z,     x y, -(1 + x^2),    y],
         [   0, -1/Z, y/Z, 1 + y^2,      -x y,    -x],
         [   0,    0, s_a/Z, 1.5 s_a y, -1.5 s_a x,  0]]

(``d sqrt(a) = da / (2 sqrt(a))`` applied to ``L_a = [0, 0, 2a/Z, 3a y, -3a x, 0]``). The UAV takes no angular
velocity command and its camera is gimbal-stabilised (``geometry.camera``): ``omega = 0``, so the rotational
columns multiply zero and drop out of ``de/dt = L_v v + L_omega omega`` exactly; the law inverts the 3x3
translational block ``L_v`` (upper triangular, invertible for ``Z, s_a > 0``: ``L^+ = L_v^{-1}``), which in the
ideal case gives ``de/dt = -lambda e``, an exponential decay at rate ``lambda``. Limits: the triangular system is
solved from its last row, so ``v_cz = -lambda Z e_a / s_a`` is limited to ``v_max_z`` first and the lateral rows
``v_cx = x v_cz + lambda Z x`` (``y`` alike) use the limited value: the lateral errors still decay at ``lambda``
while the altitude saturates (scaling the whole vector instead, which keeps IBVS's straight-line feature
trajectory, let the vertical bound slow the lateral axes: 3.35 s median convergence against 1.6 s on the
validation episodes); the world command ``R_WC v_c`` is then divided by the action bounds and clipped per axis.

De-rotation (``controller.ibvs.derotate``; off by default, on in ``preset=realistic|hard``): a body-fixed camera
(``env.camera.mount=body``) tilts with the UAV, so the features then move with the attitude as much as with the
target (Hamel and Mahony's point for UAV IBVS). With it on, the policy also reads the attitude estimate
``("sensing", "attitude")`` (roll, pitch, yaw of the frame the features come from,
``tracking_rl.transforms.sensing``), forms the estimated camera rotation ``R_WC_est = R_WB(est) R_BC``
(``geometry.camera.attitude_rotation``; ``R_BC`` the mounting rotation, ``UAVTrackingEnv.mount_rotation``) and
re-projects the features into the virtual, level camera ``R_WC0 = R_BC``: ``p = R_WC0^T R_WC_est [x, y, 1]``
(with ``env.camera.mount=gimbal`` the camera is level whatever the airframe does: nothing to de-rotate, the key
changes nothing),
``(x, y) <- (p_x / p_z, p_y / p_z)``, ``s_a <- s_a / p_z`` (the depth ratio of the two views; first order: the
foreshortening of the box is neglected). The law then runs in the virtual camera, whose ``omega`` is zero.
"""
from __future__ import annotations

import torch
from tensordict.nn import TensorDictModule
from torch import nn
from torchrl.data import Composite, Unbounded
from torchrl.envs import Compose, TensorDictPrimer

from tracking_rl.geometry.camera import attitude_rotation
from tracking_rl.transforms.scale_action import NormalizedActionTransform

POLICIES = ("pid", "ibvs")
#: the PID's integrator, one per env and axis (x, y, e_a), carried by the environment (TensorDictPrimer)
INTEGRAL = ("controller", "integral")
ATTITUDE = ("sensing", "attitude")
IN_KEYS = [("ibvs", "error"), ("ibvs", "rate"), ("ibvs", "found"), ("uav", "position")]


class Camera(nn.Module):
    """What both laws need of the camera: the normalisation of the errors, the rotation and the depth."""

    def __init__(self, width: int, height: int, intrinsics: torch.Tensor, rotation: torch.Tensor):
        super().__init__()
        k = intrinsics.double()
        # normalised image coordinates per unit of e_x, e_y: (W/2) / f_x, (H/2) / f_y
        self.register_buffer("scale", torch.tensor([width / 2 / float(k[0, 0]), height / 2 / float(k[1, 1])]))
        self.register_buffer("rot", rotation.clone().float())  # R_WC

    def features(self, error: torch.Tensor, rate: torch.Tensor):
        """``(x, y, s_a - 1)`` and its rate from the chain's ``e = (e_x, e_y, e_a)`` and ``de/dt``."""
        s = torch.cat([self.scale.to(error), torch.ones(1, dtype=error.dtype, device=error.device)])
        return error * s, rate * s

    def depth(self, xy: torch.Tensor, altitude: torch.Tensor) -> torch.Tensor:
        """Depth ``Z`` ``[...]`` of the ground point seen at ``xy`` from ``altitude`` (``z / -d_z``)."""
        ray = torch.cat([xy, torch.ones_like(xy[..., :1])], -1) @ self.rot.to(xy).T
        return altitude / (-ray[..., 2]).clamp(min=1e-3)

    def to_world(self, v_c: torch.Tensor) -> torch.Tensor:
        return v_c @ self.rot.to(v_c).T


class PIDPolicy(nn.Module):
    """The altitude-scheduled per-axis PID of the module docstring; ``kp``, ``ki``, ``kd`` ``[3]`` (x, y, e_a)."""

    def __init__(self, camera: Camera, v_max: tuple[float, float, float], dt: float, kp, ki, kd, i_limit: float):
        super().__init__()
        self.camera, self.dt, self.i_limit = camera, float(dt), float(i_limit)
        for name, value in (("kp", kp), ("ki", ki), ("kd", kd), ("v_max", v_max)):
            self.register_buffer(name, torch.as_tensor(value, dtype=torch.float32).reshape(3))
        # camera-frame sign of each axis' output: v_c = (u_x, u_y, -u_a)
        self.register_buffer("sign", torch.tensor([1.0, 1.0, -1.0]))

    def forward(self, error, rate, found, position, integral):
        e, de = self.camera.features(error, rate)
        z = self.camera.depth(e[..., :2], position[..., 2]).unsqueeze(-1)
        v_max = self.v_max.to(e)
        # the output the current integral gives: where it is saturated and the error pushes further, hold I
        raw = z * (self.kp * e + self.ki * integral + self.kd * de)
        pushing = (raw.abs() >= v_max) & (torch.sign(e) == torch.sign(raw))
        step = torch.where(found & ~pushing, e * self.dt, torch.zeros_like(e))
        integral = (integral + step).clamp(-self.i_limit, self.i_limit)
        u = (z * (self.kp * e + self.ki * integral + self.kd * de)).clamp(-v_max, v_max)
        v_w = self.camera.to_world(u * self.sign)
        action = (v_w / v_max).clamp(-1.0, 1.0)  # a no-op clamp for the nadir camera (R_WC a signed permutation)
        return action, integral


class IBVSPolicy(nn.Module):
    """``v_c = -lambda L_v^{-1} e`` (module docstring), with the optional attitude de-rotation."""

    def __init__(self, camera: Camera, v_max: tuple[float, float, float], gain: float, derotate: bool = False):
        super().__init__()
        self.camera, self.gain, self.derotate = camera, float(gain), bool(derotate)
        self.register_buffer("v_max", torch.as_tensor(v_max, dtype=torch.float32).reshape(3))

    def forward(self, error, rate, found, position, attitude=None):
        e, _ = self.camera.features(error, rate)
        x, y, s_a = e[..., 0], e[..., 1], e[..., 2] + 1.0
        if self.derotate:
            rot = self.camera.rot.to(e)
            x, y, s_a = derotate(x, y, s_a, attitude_rotation(attitude.to(e)) @ rot, rot)
        z = self.camera.depth(torch.stack([x, y], -1), position[..., 2])
        e = torch.stack([x, y, s_a - 1.0], -1)
        v_c = ibvs_law(x, y, s_a.clamp(min=1e-3), z, e, self.gain, vz_max=float(self.v_max[2]))
        return (self.camera.to_world(v_c) / self.v_max.to(v_c)).clamp(-1.0, 1.0)


def interaction_matrix(x, y, s_a, z) -> torch.Tensor:
    """``L`` ``[..., 3, 6]`` of the features ``(x, y, s_a)`` (point and sqrt-area, planar target parallel to the
    image plane at depth ``z``), columns ``(v_x, v_y, v_z, w_x, w_y, w_z)`` of the camera's velocity."""
    zero, one = torch.zeros_like(x), torch.ones_like(x)
    rows = [
        [-one / z, zero, x / z, x * y, -(1 + x * x), y],
        [zero, -one / z, y / z, 1 + y * y, -x * y, -x],
        [zero, zero, s_a / z, 1.5 * s_a * y, -1.5 * s_a * x, zero],
    ]
    return torch.stack([torch.stack(r, -1) for r in rows], -2)


def solve_translational(x, y, s_a, z, e) -> torch.Tensor:
    """``L_v^{-1} e`` for the upper-triangular translational block of :func:`interaction_matrix`:
    ``v_z = Z e_3 / s_a``, ``v_x = x v_z - Z e_1``, ``v_y = y v_z - Z e_2``."""
    v_z = z * e[..., 2] / s_a
    return torch.stack([x * v_z - z * e[..., 0], y * v_z - z * e[..., 1], v_z], -1)


def ibvs_law(x, y, s_a, z, e, gain: float, vz_max: float = float("inf")) -> torch.Tensor:
    """``v_c = -gain L_v^{-1} e`` (:func:`solve_translational`), its optical-axis component limited to
    ``vz_max`` before the lateral ones are solved: ``v_x = x v_z + gain Z e_1`` (and ``y``) with the limited
    ``v_z``, so the lateral errors keep decaying at ``gain`` while the vertical axis saturates."""
    v_z = (-gain * z * e[..., 2] / s_a).clamp(-vz_max, vz_max)
    return torch.stack([x * v_z + gain * z * e[..., 0], y * v_z + gain * z * e[..., 1], v_z], -1)


def derotate(x, y, s_a, r_wc_est: torch.Tensor, r_wc_level: torch.Tensor):
    """The features ``(x, y, s_a)`` seen by a camera at the estimated rotation ``r_wc_est`` ``[..., 3, 3]``,
    re-projected into the level camera ``r_wc_level`` ``[3, 3]`` (module docstring)."""
    ray = torch.stack([x, y, torch.ones_like(x)], -1)
    rel = r_wc_level.to(ray).T @ r_wc_est.to(ray)  # R_C0C: the estimated camera's axes in the level camera
    p = (rel @ ray.unsqueeze(-1)).squeeze(-1)
    pz = p[..., 2].clamp(min=1e-3)
    return p[..., 0] / pz, p[..., 1] / pz, s_a / pz


def action_adapter(levels=None) -> Compose:
    """The DDPG family's ``NormalizedActionTransform`` and the primer of the PID's integrator
    ``("controller", "integral")`` (zero at every reset; the ``ibvs`` law ignores it)."""
    primer = TensorDictPrimer(Composite(controller=Composite(integral=Unbounded(shape=(3,)))), reset_key="_reset", expand_specs=True)
    return Compose(NormalizedActionTransform(), primer)


def classical_policy(name: str, cfg, base) -> TensorDictModule:
    """``pid`` or ``ibvs`` for ``cfg`` (``controller.*``) and the simulator ``base`` (an ``envs.UAVTrackingEnv``):
    its camera (``.intrinsics`` and ``.mount_rotation``, the rotation ``R_WC`` of a level airframe's camera), its
    step ``cfg.dt`` and its action bounds (the output limits), on a task built with :func:`action_adapter`."""
    if name not in POLICIES:
        raise ValueError(f"policy: expected one of {POLICIES}, got {name!r}")
    camera = Camera(base.camera.width, base.camera.height, base.intrinsics, base.mount_rotation)
    v_max, dt = base.action_bounds, base.cfg.dt
    if name == "pid":
        p = cfg.controller.pid
        gains = {k: [float(p[axis][k]) for axis in ("x", "y", "z")] for k in ("kp", "ki", "kd")}
        module = PIDPolicy(camera, v_max, dt, i_limit=float(p.i_limit), **gains)
        return TensorDictModule(module, in_keys=[*IN_KEYS, INTEGRAL], out_keys=["action", INTEGRAL])
    c = cfg.controller.ibvs
    derotate = bool(c.derotate) and base.cfg.camera.mount == "body"  # a gimbal's camera does not turn with the airframe
    module = IBVSPolicy(camera, v_max, gain=float(c.gain), derotate=derotate)
    return TensorDictModule(module, in_keys=IN_KEYS + ([ATTITUDE] if derotate else []), out_keys=["action"])
