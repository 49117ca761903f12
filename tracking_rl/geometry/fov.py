"""Field-of-view exit and monocular depth for a camera over the ground: the first time a ground target leaves the
image's footprint, the depth of a box by triangle similarity and a box's ground point; pure, batched torch functions.

Conventions (world z up, ground ``z = 0``, rotations ``R_WC``): :mod:`tracking_rl.geometry.camera`. Depth follows the
thesis seed (``shared/seeds/occlusion_avoidance_aerial_tracking_thesis.txt``, chapter 5, Eq. 2).
"""
from __future__ import annotations

import math

import torch

from tracking_rl.geometry.camera import Camera, backproject_to_ground
from tracking_rl.geometry.roots import first_root_from_inside
from tracking_rl.geometry.shadow import check_level_flight

__all__ = ["time_to_exit_fov", "depth_from_box_height", "ground_point_from_box"]


def time_to_exit_fov(p0, v, a, cam_pos, cam_v, camera: Camera, horizon: float = 10.0, rot_wc=None) -> torch.Tensor:
    """First time the target's ground point leaves the image's ground footprint.

    Without ``rot_wc`` (a nadir camera) ``camera`` must have zero mounting angles (else ``ValueError``): the
    footprint is then the rectangle
    ``x - C_x in [-c_x, W - c_x] z / f_x``, ``y - C_y in [-(H - c_y), c_y] z / f_y`` (image right = +x,
    image top = +y), i.e. half-sizes ``z (W/2) / f_x`` and ``z (H/2) / f_y`` for a centred principal point.
    Constant altitude (``cam_v[..., 2] == 0``, else ``ValueError``). The relative position
    ``e(t) = p0 - C_xy + (v - v_c) t + a t^2 / 2`` crosses each of the four sides at the first positive root
    of a per-axis quadratic; the answer is the smallest, 0 if already outside, ``inf`` if after ``horizon``.

    With ``rot_wc`` (``R_WC``, ``[3, 3]`` or ``[..., 3, 3]``: any mounting, a body-fixed camera's current one, held
    constant over the horizon) see :func:`_time_to_exit_fov_tilted`.
    """
    if rot_wc is not None:
        return _time_to_exit_fov_tilted(p0, v, a, cam_pos, cam_v, camera, horizon, rot_wc)
    if camera.roll_deg or camera.pitch_deg or camera.yaw_deg:
        raise ValueError("time_to_exit_fov needs a downward camera with zero mounting angles")
    z, e0, rv, a = _relative_motion(p0, v, a, cam_pos, cam_v)
    cx, cy = camera.centre
    fx, fy = camera.focal_x, camera.focal_y
    z = z.expand(e0.shape[:-1])
    lo = torch.stack([-cx * z / fx, -(camera.height - cy) * z / fy], -1)
    hi = torch.stack([(camera.width - cx) * z / fx, cy * z / fy], -1)
    outside = ((e0 <= lo) | (e0 >= hi)).any(-1)
    # upper side: e - hi = 0 from below; lower side: lo - e = 0 from below
    quadratic = bool(a.any())  # constant velocity (a = 0): the linear roots only
    t_hi = first_root_from_inside(a / 2, rv, e0 - hi, quadratic)
    t_lo = first_root_from_inside(-a / 2, -rv, lo - e0, quadratic)
    t = torch.minimum(t_hi, t_lo).amin(-1)
    t = torch.where(t <= horizon, t, torch.full_like(t, math.inf))
    return torch.where(outside, torch.zeros_like(t), t)


def _relative_motion(p0, v, a, cam_pos, cam_v):
    """The camera's altitude and the target's offset, relative velocity and acceleration from the camera (level flight
    only; the camera above the ground), broadcast together: ``(z, e0, rv, a)``."""
    check_level_flight(cam_v)
    z = cam_pos[..., 2]
    if bool((z <= 0).any()):
        raise ValueError("camera must be above the ground (z > 0)")
    e0 = p0 - cam_pos[..., :2]
    rv = v - cam_v[..., :2]
    e0, rv, a = torch.broadcast_tensors(e0, rv, torch.as_tensor(a, dtype=e0.dtype))
    return z, e0, rv, a


def _time_to_exit_fov_tilted(p0, v, a, cam_pos, cam_v, camera: Camera, horizon: float, rot_wc) -> torch.Tensor:
    """:func:`time_to_exit_fov` for a camera of any orientation ``rot_wc`` (constant over the horizon).

    A point of camera coordinates ``p_C = (x, y, z)`` projects inside the image iff ``0 <= u <= W`` and
    ``0 <= v <= H`` with ``u = f_x x / z + c_x``, ``v = f_y y / z + c_y`` and ``z > 0``; multiplied by ``z``: the four
    half-spaces ``n_i . p_C >= 0`` with ``n = (f_x, 0, c_x)``, ``(-f_x, 0, W - c_x)``, ``(0, f_y, c_y)``,
    ``(0, -f_y, H - c_y)`` (their sum over each pair is ``(0, 0, W) . p_C``, so together they imply ``z >= 0``: the
    depth condition needs no fifth side). With ``p_C = R_WC^T rel`` they are ``m_i . rel >= 0``, ``m_i = R_WC n_i``,
    planes through the camera centre; a ground target's ``rel(t) = (e(t), -z_c)``, ``e(t) = e0 + (v - v_c) t +
    a t^2 / 2``, gives ``g_i(t) = m_i,xy . e(t) - m_i,z z_c``, a quadratic in ``t``. Exit: the first positive root of
    a ``g_i`` from inside (``first_root_from_inside`` on ``-g_i``); 0 if some ``g_i(0) <= 0`` (outside or on an
    edge); ``inf`` after ``horizon``. The nadir case (``R_WC0``: ``m_1 = (f_x, 0, -c_x)``, ``g_1 = f_x e_x + c_x
    z_c``) is the rectangle of :func:`time_to_exit_fov`.
    """
    z, e0, rv, a = _relative_motion(p0, v, a, cam_pos, cam_v)
    cx, cy = camera.centre
    fx, fy = camera.focal_x, camera.focal_y
    w, h = camera.width, camera.height
    rot = torch.as_tensor(rot_wc).to(p0.dtype)
    n = torch.tensor([[fx, 0.0, cx], [-fx, 0.0, w - cx], [0.0, fy, cy], [0.0, -fy, h - cy]], dtype=p0.dtype, device=p0.device)
    m = n @ rot.transpose(-1, -2)  # [..., 4, 3]: m_i = R_WC n_i
    mxy = m[..., :2]
    g0 = (mxy * e0.unsqueeze(-2)).sum(-1) - m[..., 2] * z.unsqueeze(-1)  # [..., 4]
    g1 = (mxy * rv.unsqueeze(-2)).sum(-1)
    g2 = 0.5 * (mxy * a.unsqueeze(-2)).sum(-1)
    g0, g1, g2 = torch.broadcast_tensors(g0, g1, g2)
    outside = (g0 <= 0).any(-1)
    t = first_root_from_inside(-g2, -g1, -g0, bool(a.any())).amin(-1)
    t = torch.where(t <= horizon, t, torch.full_like(t, math.inf))
    return torch.where(outside, torch.zeros_like(t), t)


def depth_from_box_height(pixel_height, target_height, focal):
    """Triangle similarity (thesis ch. 5, Eq. 2): ``D = H F / P``.

    ``H``: the target's metric extent perpendicular to the optical axis along the image's vertical axis
    (for our nadir camera: its ground extent along world y), ``P``: its box height in pixels, ``F``: the
    focal length in pixels (``Camera.focal_y``); ``D`` is the depth along the optical axis. Exact for an
    extent perpendicular to the axis (a pinhole maps it to ``F H / D`` pixels). Batched, broadcasting. It needs no
    rotation: a tilted camera (a mounting pitch, or a body-fixed camera on a tilted airframe) sees the ground extent
    foreshortened, so ``D`` is then biased high by about ``1 / cos`` of the tilt between the optical axis and the
    ground normal (the thesis's known-size assumption, like the heading bias).
    """
    return target_height * focal / pixel_height


def ground_point_from_box(box_xyxy, cam_pos, camera: Camera, anchor: str = "centre", rot_wc=None, k=None) -> torch.Tensor:
    """Ground point ``[..., 3]`` of a box ``[..., 4]`` (``x1, y1, x2, y2`` pixels) via ``backproject_to_ground``.

    ``anchor="centre"`` (default) back-projects the box centre: right for our downward camera, where a
    ground footprint's projection is a similarity of it, so the centre of the box of a centrally
    symmetric footprint (a rectangle, any heading) is the image of the footprint centre. ``"bottom"``
    back-projects the bottom-centre ``((x1 + x2)/2, y2)``, the foot of an upright target for a camera
    looking forward. ``rot_wc`` / ``k``: ``camera.rotation()`` / ``camera.intrinsics()``, if the caller has them;
    ``rot_wc`` may be the current per-element rotation ``[..., 3, 3]`` of a body-fixed camera (for a tilted camera
    the box centre is the footprint centre's image only approximately: perspective is not a similarity).
    """
    u = 0.5 * (box_xyxy[..., 0] + box_xyxy[..., 2])
    if anchor == "centre":
        v = 0.5 * (box_xyxy[..., 1] + box_xyxy[..., 3])
    elif anchor == "bottom":
        v = box_xyxy[..., 3]
    else:
        raise ValueError(f"anchor must be 'centre' or 'bottom', got {anchor!r}")
    rot_wc = camera.rotation() if rot_wc is None else rot_wc
    k = camera.intrinsics() if k is None else k
    return backproject_to_ground(torch.stack([u, v], -1), cam_pos, rot_wc, k)
