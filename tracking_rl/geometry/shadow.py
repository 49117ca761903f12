"""The shadow test: the ground shadow of a horizontal disc seen from the camera centre, and whether the line of
sight to a ground point crosses a disc; pure, batched torch functions.

Conventions (as ``tracking_rl.geometry.camera``): world z up, ground ``z = 0``. A camera rotation ``rot_wc`` is
``[3, 3]`` or one per element ``[..., 3, 3]`` broadcasting against the points' leading dimensions (a body-fixed
camera, ``camera.mount=body``). Shadows and occlusion depend on the camera centre only, not on its orientation
(central projection from ``C``), so ``disc_shadow``, ``is_occluded`` and ``time_to_occlusion`` take no rotation. Occluders are horizontal discs
(table tops) of centre ``O`` (xy), height ``0 < h`` and radius ``r``. The target is a point on the
ground. Every function broadcasts over leading dimensions; functions taking several occluders expect
them on a trailing axis ``K`` (``disc_centre [..., K, 2]``, ``disc_height [..., K]``,
``disc_radius [..., K]``; ``K`` may be 0) and reduce over it unless ``reduce=False``.

Derivations
-----------
Shadow (central projection from ``C``): the ray from ``C = (C_xy, z_c)`` through a disc point
``Q = (q, h)`` meets ``z = 0`` at ``C + (Q - C) * z_c / (z_c - h)``; writing ``k = z_c / (z_c - h)``
the disc maps to the disc of centre ``S = C_xy + k (O - C_xy) = k O + (1 - k) C_xy`` and radius
``k r`` (a homothety of centre ``C_xy`` and ratio ``k > 1``). Requires ``z_c > h``.

Occlusion: the segment from the ground point ``P`` to ``C`` crosses the plane ``z = h`` at
``P + (C - P) h / z_c`` (fraction ``h / z_c`` of the way up); that point lies in the disc iff
``|P (1 - h/z_c) + C_xy h/z_c - O| < r`` iff (multiply by ``k``) ``|P - S| < k r``.

Preconditions of the model, checked here for its users: the camera above every disc (``check_above``) and, for a
moving camera, level flight (``check_level_flight``).
"""
from __future__ import annotations

import torch

__all__ = ["disc_shadow", "is_occluded"]


def check_above(cam_z: torch.Tensor, disc_height: torch.Tensor) -> None:
    """Raise ``ValueError`` unless every camera altitude ``cam_z`` exceeds every disc height (``z_c > h``)."""
    if disc_height.numel() and cam_z.numel() and bool((cam_z <= disc_height).any()):
        raise ValueError(
            "camera below an occluder: every camera altitude must exceed every disc height "
            "(z_c > h), the shadow of a disc at or above the camera is undefined"
        )


def check_level_flight(cam_v: torch.Tensor) -> None:
    """Raise ``ValueError`` unless a ``[..., 3]`` camera velocity ``cam_v`` has a zero z-component."""
    if cam_v.shape[-1] == 3 and bool((cam_v[..., 2] != 0).any()):
        raise ValueError("camera velocity must have a zero z-component (constant altitude is assumed)")


def disc_shadow(cam_pos: torch.Tensor, disc_centre: torch.Tensor, disc_height: torch.Tensor, disc_radius: torch.Tensor):
    """Ground shadow of a horizontal disc seen from the camera centre (module docstring, 'Shadow').

    ``cam_pos [..., 3]``, ``disc_centre [..., 2]``, ``disc_height [...]``, ``disc_radius [...]``
    (broadcast together). Returns ``shadow_centre [..., 2] = C_xy + (O - C_xy) k`` and
    ``shadow_radius [...] = r k`` with ``k = z_c / (z_c - h)``: the ground point ``L`` of the thesis's
    eq. 3.3-3.5 (``L = C + lambda (Occ - C)``, ``lambda = z_c / (z_c - h)`` for the nadir camera) for every
    rim point at once. Raises ``ValueError`` if a camera is at or below a disc (``z_c <= h``).
    """
    z = cam_pos[..., 2]
    check_above(z, disc_height)
    k = z / (z - disc_height)
    c_xy = cam_pos[..., :2]
    centre = c_xy + (disc_centre - c_xy) * k.unsqueeze(-1)
    return centre, disc_radius * k


def is_occluded(target_xy, cam_pos, disc_centre, disc_height, disc_radius, reduce: bool = True) -> torch.Tensor:
    """Whether the line of sight from the ground point ``target_xy [..., 2]`` to ``cam_pos [..., 3]`` crosses a disc.

    Discs on a trailing axis ``K`` (module docstring). Segment-vs-disc is equivalent to
    ``|P - S| < k r`` (module docstring, 'Occlusion'), the point strictly inside the shadow disc.
    Returns ``[...]`` (any disc) or ``[..., K]`` with ``reduce=False``; ``K = 0`` gives all ``False``.
    """
    centre, radius = disc_shadow(cam_pos.unsqueeze(-2), disc_centre, disc_height, disc_radius)
    # the disc axis first (``[K, ...]``), so that the elementwise work runs along the targets' trailing axes
    # (many sample points per disc in ``World.occluded_fraction``); the same arithmetic as
    # ``((target - centre) ** 2).sum(-1) < radius ** 2``, bit for bit
    nb = max(target_xy.dim() - 1, centre.dim() - 2, radius.dim() - 1)
    cx, cy, r2 = (_disc_axis_first(x, nb) for x in (centre[..., 0], centre[..., 1], radius * radius))
    dx = target_xy[..., 0] - cx
    dy = target_xy[..., 1] - cy
    dx.mul_(dx)
    dx.add_(dy.mul_(dy))
    inside = dx < r2  # [K, ...]
    if not reduce:
        return inside.movedim(0, -1)
    k = inside.shape[0]
    if k == 0:
        return torch.zeros(inside.shape[1:], dtype=torch.bool, device=inside.device)
    if k > 16:
        return inside.any(0)
    out = inside[0]
    for i in range(1, k):  # a few discs: cheaper than a reduction over the leading axis
        out = out | inside[i]
    return out


def _disc_axis_first(x: torch.Tensor, batch_dims: int) -> torch.Tensor:
    """``x [..., K]`` -> ``[K, 1, ..., 1, ...]`` with ``batch_dims`` dimensions after ``K`` (right-aligned)."""
    x = x.movedim(-1, 0)
    return x.reshape(x.shape[:1] + (1,) * (batch_dims - (x.dim() - 1)) + x.shape[1:])
