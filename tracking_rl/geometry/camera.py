"""Pinhole camera looking down from the UAV: pure, batched geometry.

Frames
------
World ``W``: x east, y north, z up; the ground is ``z = 0``.
Camera ``C`` (OpenCV convention): x to the image right, y to the image bottom, z along the optical axis.
With all mounting angles zero the camera looks straight down, the image's right is world +x and the
image's top is world +y: ``R_WC0 = [[1, 0, 0], [0, -1, 0], [0, 0, -1]]`` (columns are the camera axes
in world coordinates). Mounting angles rotate the camera about its own axes,
``R_BC = R_WC0 @ Rz(yaw) @ Ry(pitch) @ Rx(roll)`` (intrinsic z-y-x, as the thesis seed's eq. 3.1
parameterises the camera orientation by Euler angles ``phi, theta, psi``): ``Camera.rotation()``.
Body ``B``: the airframe's axes, x forward (the nose), y left, z up; at zero attitude they are the world's
(nose east). The UAV's attitude ``(roll, pitch, yaw)`` (radians, ``World.uav_att``) gives
``R_WB = Rz(yaw) @ Ry(pitch) @ Rx(roll)`` (:func:`attitude_rotation`): roll about body x, then pitch about
body y, then yaw about z. With y left and z up, positive roll lowers the right side (the left side goes up) and
positive pitch lowers the nose: ``R_WB e_x = (cos p, 0, -sin p)`` at zero roll and yaw.

Mounting (``Camera.mount``)
---------------------------
* ``"gimbal"`` (default): the camera is stabilised, the attitude does not turn it: ``R_WC = R_BC`` for every
  environment, one constant ``[3, 3]`` matrix (the mounting angles are then relative to the world).
* ``"body"``: the camera is fixed to the airframe and turns with it: ``R_WC[b] = R_WB(att[b]) @ R_BC`` per
  environment, ``[B, 3, 3]`` (:func:`camera_rotation`). At zero attitude ``R_WB = I`` exactly, so both mounts
  give the same matrix, bit for bit.

Signs, for a nadir mounting (``R_BC = R_WC0``) at altitude ``z`` above a ground point ``P`` directly below:
``p_C = R_BC^T R_WB^T (P - C)`` with ``P - C = (0, 0, -z)``. Pitch ``p``: ``Ry(-p) (0, 0, -z) = (z sin p, 0,
-z cos p)``, so ``p_C = (z sin p, 0, z cos p)`` and ``u = c_x + f_x tan p``: a nose-down pitch moves the point
below the UAV to the image right (the optical axis ``R_WB (0, 0, -1) = (-sin p, 0, -cos p)`` swings back, west).
Roll ``r``: ``Rx(-r) (0, 0, -z) = (0, -z sin r, -z cos r)``, ``p_C = (0, z sin r, z cos r)`` and
``v = c_y + f_y tan r``: a right-side-down roll moves it to the image bottom.

Every function that takes a rotation ``rot_wc`` accepts one ``[3, 3]`` matrix for all points or a batch
``[..., 3, 3]`` that broadcasts against the leading dimensions of the points (those of ``cam_pos``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import torch


def rotation_xyz(roll: float, pitch: float, yaw: float) -> torch.Tensor:
    """``Rz(yaw) @ Ry(pitch) @ Rx(roll)`` (radians), a 3x3 rotation matrix."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    rx = torch.tensor([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    ry = torch.tensor([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rz = torch.tensor([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    return rz @ ry @ rx


R_WC_DOWN = torch.tensor([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])

#: ``Camera.mount``: a stabilised camera (the attitude does not turn it) or one fixed to the airframe
MOUNTS = ("gimbal", "body")


def attitude_rotation(att: torch.Tensor) -> torch.Tensor:
    """``R_WB = Rz(yaw) @ Ry(pitch) @ Rx(roll)`` ``[..., 3, 3]`` of attitudes ``att`` ``[..., 3]`` (roll, pitch, yaw
    in radians): the batched :func:`rotation_xyz`, written out entry by entry. Zero angles give the identity exactly."""
    cr, cp, cy = torch.cos(att).unbind(-1)
    sr, sp, sy = torch.sin(att).unbind(-1)
    rows = (
        (cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr),
        (sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr),
        (-sp, cp * sr, cp * cr),
    )
    return torch.stack([torch.stack(r, -1) for r in rows], -2)


@dataclass(frozen=True)
class Camera:
    """Intrinsics and mounting of the downward camera.

    ``fx``/``fy`` default to the focal length that gives the horizontal field of view ``hfov_deg``
    with square pixels; ``cx``/``cy`` default to the image centre.
    """

    width: int = 640
    height: int = 480
    hfov_deg: float = 90.0
    fx: float | None = None
    fy: float | None = None
    cx: float | None = None
    cy: float | None = None
    roll_deg: float = 0.0
    pitch_deg: float = 0.0
    yaw_deg: float = 0.0
    mount: str = "gimbal"

    def __post_init__(self):
        if self.mount not in MOUNTS:
            raise ValueError(f"camera.mount: expected one of {MOUNTS}, got {self.mount!r}")
        if self.width <= 0 or self.height <= 0:
            raise ValueError(f"camera.width/height must be positive integers, got {self.width}x{self.height}")
        if not 0.0 < self.hfov_deg < 180.0:
            raise ValueError(f"camera.hfov_deg must lie in (0, 180), got {self.hfov_deg}")
        for key in ("fx", "fy"):
            value = getattr(self, key)
            if value is not None and value <= 0:
                raise ValueError(f"camera.{key} must be positive, got {value}")

    @property
    def focal_x(self) -> float:
        return self.fx if self.fx is not None else (self.width / 2) / math.tan(math.radians(self.hfov_deg) / 2)

    @property
    def focal_y(self) -> float:
        return self.fy if self.fy is not None else self.focal_x

    @property
    def centre(self) -> tuple[float, float]:
        return (self.width / 2 if self.cx is None else self.cx, self.height / 2 if self.cy is None else self.cy)

    def intrinsics(self) -> torch.Tensor:
        """The 3x3 matrix ``K``."""
        cx, cy = self.centre
        return torch.tensor([[self.focal_x, 0.0, cx], [0.0, self.focal_y, cy], [0.0, 0.0, 1.0]])

    def rotation(self) -> torch.Tensor:
        """The mounting rotation ``R_BC`` ``[3, 3]`` (module docstring): for ``mount="gimbal"`` it is ``R_WC`` itself,
        for ``"body"`` the camera's axes in the body frame (:func:`camera_rotation` turns it by the attitude)."""
        mount = rotation_xyz(math.radians(self.roll_deg), math.radians(self.pitch_deg), math.radians(self.yaw_deg))
        return R_WC_DOWN @ mount


def camera_rotation(mount: str, rot_bc: torch.Tensor, att: torch.Tensor | None = None) -> torch.Tensor:
    """The current ``R_WC``: ``rot_bc`` ``[3, 3]`` itself for ``mount="gimbal"`` (whatever the attitude), and
    ``R_WB(att) @ rot_bc`` ``[..., 3, 3]`` for ``"body"`` (``att`` ``[..., 3]`` roll, pitch, yaw in radians)."""
    if mount == "gimbal":
        return rot_bc
    if mount != "body":
        raise ValueError(f"camera.mount: expected one of {MOUNTS}, got {mount!r}")
    return attitude_rotation(att) @ rot_bc.to(att)


def rotate(vec: torch.Tensor, rot: torch.Tensor, inverse: bool = False) -> torch.Tensor:
    """``rot @ vec`` (``inverse``: ``rot^T @ vec``) for row vectors ``vec`` ``[..., 3]`` and ``rot`` ``[3, 3]`` or
    ``[..., 3, 3]`` broadcasting against ``vec``'s leading dimensions. A ``[3, 3]`` rotation is one matmul
    (``vec @ rot^T``, resp. ``vec @ rot``), the arithmetic the callers always used."""
    if rot.dim() == 2:
        return vec @ (rot if inverse else rot.T)
    return (vec.unsqueeze(-2) @ (rot if inverse else rot.mT)).squeeze(-2)


def project(points_w: torch.Tensor, cam_pos: torch.Tensor, rot_wc: torch.Tensor, k: torch.Tensor):
    """Pinhole projection ``s [u, v, 1]^T = K R_WC^T (P_W - C_W)``.

    ``points_w``: ``[..., N, 3]`` world points; ``cam_pos``: ``[..., 3]``; ``k``: ``[3, 3]``; ``rot_wc``: ``[3, 3]`` or
    ``[..., 3, 3]`` (per camera, broadcasting against ``cam_pos``'s leading dimensions).
    Returns ``uv`` ``[..., N, 2]`` in pixels and the depth ``z_C`` ``[..., N]`` (points with ``z_C <= 0``
    are behind the camera; their ``uv`` is meaningless and callers must mask them).
    """
    rel = points_w - cam_pos.unsqueeze(-2)
    p_c = rel @ rot_wc.to(rel)  # (R^T rel^T)^T = rel R; [..., N, 3] @ [..., 3, 3] per camera
    z = p_c[..., 2]
    safe_z = torch.where(z.abs() > 1e-9, z, torch.full_like(z, 1e-9))
    k = k.to(rel)
    u = k[0, 0] * p_c[..., 0] / safe_z + k[0, 2]
    v = k[1, 1] * p_c[..., 1] / safe_z + k[1, 2]
    return torch.stack([u, v], dim=-1), z


def footprint_corners(centre_xy: torch.Tensor, size_lw: torch.Tensor, heading: torch.Tensor) -> torch.Tensor:
    """Corners ``[..., 4, 3]`` (on ``z = 0``) of a ground rectangle of length/width ``size_lw`` rotated by ``heading``."""
    c, s = torch.cos(heading), torch.sin(heading)
    hl, hw = size_lw[..., 0] / 2, size_lw[..., 1] / 2
    signs = torch.tensor([[1.0, 1.0], [1.0, -1.0], [-1.0, -1.0], [-1.0, 1.0]], dtype=centre_xy.dtype, device=centre_xy.device)
    lx = signs[:, 0] * hl.unsqueeze(-1)  # [..., 4]
    ly = signs[:, 1] * hw.unsqueeze(-1)
    x = centre_xy[..., 0:1] + c.unsqueeze(-1) * lx - s.unsqueeze(-1) * ly
    y = centre_xy[..., 1:2] + s.unsqueeze(-1) * lx + c.unsqueeze(-1) * ly
    return torch.stack([x, y, torch.zeros_like(x)], dim=-1)


def project_boxes(corners_uv: torch.Tensor, in_front: torch.Tensor, width: int, height: int):
    """Axis-aligned boxes of projected footprints, and the fraction of each box inside the image.

    ``corners_uv``: ``[..., T, 4, 2]``; ``in_front``: ``[..., T, 4]`` (corner depth > 0).
    Returns ``boxes`` ``[..., T, 4]`` as unclipped ``x1, y1, x2, y2`` pixels, ``clipped`` (the same boxes
    clipped to the image) and ``inside`` ``[..., T]``: clipped area / unclipped area, 0 for a target with a
    corner behind the camera.
    """
    lo = corners_uv.amin(dim=-2)
    hi = corners_uv.amax(dim=-2)
    boxes = torch.cat([lo, hi], dim=-1)
    limits = torch.tensor([width, height, width, height], dtype=boxes.dtype, device=boxes.device)
    clipped = torch.minimum(boxes.clamp(min=0.0), limits)
    area = (boxes[..., 2] - boxes[..., 0]) * (boxes[..., 3] - boxes[..., 1])
    carea = (clipped[..., 2] - clipped[..., 0]) * (clipped[..., 3] - clipped[..., 1])
    inside = torch.where(in_front.all(dim=-1) & (area > 0), carea / area.clamp(min=1e-9), torch.zeros_like(area))
    return boxes, clipped, inside


def backproject_to_ground(uv: torch.Tensor, cam_pos: torch.Tensor, rot_wc: torch.Tensor, k: torch.Tensor) -> torch.Tensor:
    """Ground point ``[..., 3]`` (``z = 0``) seen at pixel ``uv`` ``[..., 2]`` from a camera at ``cam_pos`` ``[..., 3]``.

    The ray ``d_W = R_WC K^{-1} [u, v, 1]^T`` from ``C_W`` meets the ground at ``C_W + t d_W`` with
    ``t = -z_C / d_z``; rays that do not point down give NaN. ``rot_wc``: ``[3, 3]`` or ``[..., 3, 3]``
    broadcasting against ``uv``'s leading dimensions.
    """
    k = k.to(uv)
    x = (uv[..., 0] - k[0, 2]) / k[0, 0]
    y = (uv[..., 1] - k[1, 2]) / k[1, 1]
    ray_c = torch.stack([x, y, torch.ones_like(x)], dim=-1)
    ray_w = rotate(ray_c, rot_wc.to(uv))
    t = -cam_pos[..., 2] / ray_w[..., 2]
    t = torch.where(ray_w[..., 2] < 0, t, torch.full_like(t, float("nan")))
    return cam_pos + t.unsqueeze(-1) * ray_w
