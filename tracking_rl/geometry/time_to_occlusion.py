"""Time to occlusion: when a ground target enters a disc's shadow, exactly (:func:`time_to_occlusion`) and by the
thesis's two formulas (:func:`thesis_time_to_occlusion_linear`, Case 1; :func:`thesis_time_to_occlusion_accel`,
Case 2); pure, batched torch functions.

After the thesis seed (``shared/seeds/occlusion_avoidance_aerial_tracking_thesis.txt``, sections 3.2-3.5), with
each formula re-derived here (the seed has sign and x/y typos). Conventions and the shadow:
:mod:`tracking_rl.geometry.shadow`.

Moving camera at constant altitude: ``S(t) = k O + (1 - k) C_xy(t)``, so the shadow moves with velocity
``(1 - k) v_c = -h / (z_c - h) v_c``: *opposite* to the UAV, and slower than it when ``h < z_c / 2``.
With the target ``p(t) = p0 + v t + a t^2 / 2`` the relative position is
``d(t) = d0 + w t + a t^2 / 2`` with ``d0 = p0 - S(0)``, ``w = v - (1 - k) v_c``, and the target is
occluded iff ``f(t) = |d(t)|^2 - (k r)^2 < 0``; ``f`` is a quartic
``|a|^2/4 t^4 + (a.w) t^3 + (|w|^2 + a.d0) t^2 + 2 (d0.w) t + |d0|^2 - R^2`` (a quadratic when
``a = 0``).

Typos of the thesis's Case 2 fixed by :func:`thesis_time_to_occlusion_accel`: eq. 3.14a ``x_Occ - r`` ->
``x_Occ1 - r``; eq. 3.14b ``lambda`` -> ``lambda_1`` and its z-coefficient ``s phi c phi`` -> ``s psi s theta c phi - c psi s phi`` (entry (2, 3) of
``R_WC = Rz(psi) Ry(theta) Rx(phi)``; we use the matrix itself, so eq. 3.14's trigonometry never enters);
"substituting it in 3.15b and 3.15c" -> 3.15a and 3.15b; eq. 3.16b and 3.18b ``y_L = ^W x_C - ...`` ->
``^W y_C - ...``; the text after eq. 3.12 ``a = (x_occ2 - x_occ1) / (y_occ2 - y_occ1)`` -> the sign of
eq. 3.12 / 3.18k, ``(x_occ1 - x_occ2) / (y_occ2 - y_occ1)``; eq. 3.18g (and 3.18i, 3.18j) drop the minus of
eq. 3.18d's ``x - y [...]``: ``a = -(g1 - g1*) / (g2 - g2*)``; eq. 3.18j also has ``s theta c psi`` for
``s phi s theta c psi`` and ``c phi s theta c phi`` for ``c phi s theta c psi``; eq. 3.18i needs
``alpha = alpha*`` (true here: both points at height ``h``, ``alpha = h - z_c``); eq. 3.18l's ``z_c`` term
lacks ``1 / alpha`` (it reads length^3 against length^2); eq. 3.18m is garbled (denominator sign,
``x_occ2 y_occ2``) and is not used ("3.18b represents b" means 3.18m / 3.18h); eq. 3.6's
``^C M_dot = a`` is ``^C M_ddot = a``; the roots labelled "(2.101)" are the "3.10a" the text cites.
"""
from __future__ import annotations

import math

import torch

from tracking_rl.geometry.camera import R_WC_DOWN, rotate
from tracking_rl.geometry.roots import first_entry_time, first_root_from_inside
from tracking_rl.geometry.shadow import check_above, check_level_flight, disc_shadow

__all__ = ["time_to_occlusion", "thesis_time_to_occlusion_linear", "thesis_time_to_occlusion_accel"]


def _reduce(values: torch.Tensor, reduce: bool, how: str) -> torch.Tensor:
    if not reduce:
        return values
    if how == "any":
        return values.any(dim=-1) if values.shape[-1] else torch.zeros(values.shape[:-1], dtype=torch.bool, device=values.device)
    pad = torch.full(values.shape[:-1] + (1,), math.inf, dtype=values.dtype, device=values.device)
    return torch.cat([values, pad], dim=-1).amin(dim=-1)


def time_to_occlusion(
    p0, v, a, cam_p0, cam_v, disc_centre, disc_height, disc_radius, horizon: float = 10.0, reduce: bool = True
) -> torch.Tensor:
    """Exact first time the ground target enters a disc's shadow (occlusion), within ``horizon`` seconds.

    Target ``p(t) = p0 + v t + a t^2 / 2`` (``[..., 2]`` each; ``a`` may be zero: constant velocity, the
    thesis's Case 1; ``a != 0``: Case 2), camera ``C(t) = cam_p0 + cam_v t`` (``[..., 3]``, constant
    altitude: ``cam_v[..., 2]`` must be 0, else ``ValueError``; a ``[..., 2]`` ``cam_v`` is taken as
    horizontal). Discs on a trailing axis ``K``. Solves ``f(t) = |d0 + w t + a t^2/2|^2 - R^2 = 0`` for the
    first entry (module docstring, 'Moving camera'; ``a = 0`` reduces to the smaller root of
    ``|d0 + w t|^2 = R^2``), by :func:`first_entry_time` (float64; in closed form where ``a = 0``, else
    bracketed and bisected to machine precision).
    Returns ``t [...]`` (or ``[..., K]``): 0 if already occluded, ``inf`` if no entry in ``[0, horizon]``.
    """
    check_level_flight(cam_v)
    dtype = torch.promote_types(p0.dtype, cam_p0.dtype)
    f64 = lambda x: torch.as_tensor(x).to(torch.float64)  # noqa: E731
    p0, v, a, cam_p0, cam_v = f64(p0), f64(v), f64(a), f64(cam_p0), f64(cam_v)
    h, r = f64(disc_height), f64(disc_radius)
    ox, oy = f64(disc_centre).unbind(-1)  # [..., K]
    col = lambda x, i: x[..., i : i + 1]  # noqa: E731  [..., 1], against the disc axis K
    # component by component (x and y), the arithmetic of disc_shadow and of the dot products written out:
    # S(0) = C_xy + (O - C_xy) k, R = r k, d0 = p0 - S(0), w = v - (1 - k) v_c
    z = col(cam_p0, 2)
    check_above(z, h)
    k = z / (z - h)
    cx, cy = col(cam_p0, 0), col(cam_p0, 1)
    d0x = col(p0, 0) - (cx + (ox - cx) * k)
    d0y = col(p0, 1) - (cy + (oy - cy) * k)
    m = 1 - k
    wx = col(v, 0) - m * col(cam_v, 0)
    wy = col(v, 1) - m * col(cam_v, 1)
    big_r = r * k
    ax, ay = col(a, 0), col(a, 1)
    c0 = (d0x * d0x + d0y * d0y) - big_r * big_r
    t = first_entry_time(
        (ax * ax + ay * ay) / 4,  # |a|^2 / 4
        ax * wx + ay * wy,  # a.w
        (wx * wx + wy * wy) + (ax * d0x + ay * d0y),  # |w|^2 + a.d0
        2 * (d0x * wx + d0y * wy),  # 2 d0.w
        c0,  # |d0|^2 - R^2: < 0 inside the shadow at t = 0
        float(horizon),
    )
    return _reduce(t, reduce, "min").to(dtype)


def thesis_time_to_occlusion_linear(
    target_xy, target_v, cam_pos, disc_centre, disc_height, disc_radius, rot_wc=None, border_dir=None
) -> torch.Tensor:
    """The thesis's Case 1 formula, eq. 3.5: ``t_Occ = ||M - lambda Occ_bar|| / ||v_M||`` (camera frame).

    One disc per element (no ``K`` axis). ``Occ_bar`` is a single border point of the occluder,
    ``O + r * border_dir`` at height ``h``; expressed in the camera frame (``rot_wc``: ``R_WC``, default
    nadir ``tracking_rl.geometry.camera.R_WC_DOWN``) it is scaled by ``lambda`` so that its world z is 0 (eq. 3.3-3.4:
    ``0 = z_c + lambda (R_WC Occ_bar^C)_z``; the seed's eq. 3.5 denominator has the sign flipped;
    nadir camera: ``lambda = z_c / (z_c - h)``), giving the shadow point ``L``; then eq. 3.1
    ``t = ||M - L|| / ||v_M||``. Typos fixed: eq. 3.2c's ``(x_Occ - r, y_Occ - r)`` is not on the rim
    (it is ``r sqrt 2`` from the centre, diagonally); by default ``border_dir`` is the unit vector from
    ``O`` towards the target (so ``L`` is the shadow point nearest the target); pass
    ``border_dir=(-1, -1)`` for the literal eq. 3.2c.

    Where it differs from :func:`time_to_occlusion`: it is a distance over a speed, blind to the direction
    of motion (a target moving away or passing beside the shadow still gets a finite time); it aims at a
    single shadow point, so it is exact only when the target heads straight at that point
    (default: at the shadow centre); it ignores the UAV's motion (the shadow moves at ``-h/(z_c-h) v_c``)
    and acceleration; it never returns ``inf`` and gives ``||M - L|| / ||v||`` (not 0) when already
    occluded (the tests pin these cases down).
    """
    dtype = torch.promote_types(target_xy.dtype, cam_pos.dtype)
    rot = (R_WC_DOWN if rot_wc is None else rot_wc).to(dtype)
    check_above(cam_pos[..., 2], disc_height)
    if border_dir is None:
        diff = target_xy - disc_centre
        border_dir = diff / diff.norm(dim=-1, keepdim=True).clamp(min=1e-12)
    border_dir = torch.as_tensor(border_dir, dtype=dtype)
    occ_w_xy = disc_centre + disc_radius.unsqueeze(-1) * border_dir
    occ_w = torch.cat([occ_w_xy, disc_height.unsqueeze(-1).expand(occ_w_xy.shape[:-1] + (1,))], -1)
    occ_c = rotate(occ_w - cam_pos, rot, inverse=True)  # R_WC^T (Occ_W - C_W)
    lam = -cam_pos[..., 2] / rotate(occ_c, rot)[..., 2]  # eq. 3.4b with the sign fixed
    l_c = lam.unsqueeze(-1) * occ_c  # eq. 3.3b
    m_w = torch.cat([target_xy, torch.zeros_like(target_xy[..., :1])], -1)
    m_c = rotate(m_w - cam_pos, rot, inverse=True)
    return (m_c - l_c).norm(dim=-1) / target_v.norm(dim=-1)


def thesis_time_to_occlusion_accel(
    target_xy, target_v, target_a, cam_pos, disc_centre, disc_height, disc_radius, rot_wc=None, border_dir=None
) -> torch.Tensor:
    """The thesis's Case 2 formula (section 3.5, eq. 3.6-3.18): first crossing of a straight shadow border line.

    One disc per element (no ``K`` axis); everything broadcasts. Target ``M(t) = M + v t + a t^2 / 2`` on the
    ground, world xy (``target_xy``, ``target_v``, ``target_a``, ``[..., 2]``; eq. 3.7; the thesis measures
    them in the camera frame, eq. 3.6, we take them already rotated to the world frame, where eq. 3.8 lives).

    1. Border points (eq. 3.2c, 3.14): ``Occ_{1,2} = O + r (u +- u_perp)`` at height ``h``, ``u = border_dir``
       normalised, ``u_perp = (-u_y, u_x)``: the ends of the side of the disc's circumscribing square that
       faces ``u``, a segment tangent to the rim at ``O + r u`` (the thesis's ``(x_Occ - r, y_Occ - r)`` is
       such a corner: ``border_dir=(-1, 0)`` gives the literal ``Occ_1 = (x_Occ - r, y_Occ - r)``,
       ``Occ_2 = (x_Occ - r, y_Occ + r)``). Default ``u``: from the shadow centre ``S`` to the target, so
       that the line below is the tangent to the shadow disc at its point nearest the target.
    2. Shadows (eq. 3.13-3.18b): ``^C Occ_i = R_WC^T (Occ_i - C)`` (``rot_wc``: ``R_WC``, default nadir
       ``tracking_rl.geometry.camera.R_WC_DOWN``); ``beta = (R_WC ^C Occ_i)_xy``, ``alpha = (R_WC ^C Occ_i)_z``,
       ``gamma = beta / alpha`` (eq. 3.18e-f), ``lambda_i = -z_c / alpha`` (eq. 3.15c) and
       ``L_i = C_xy - z_c gamma`` (eq. 3.16, 3.18a-b).
    3. Line ``(d)`` through ``L1, L2`` (eq. 3.18d): ``x + a y + b = 0`` with ``a = -(g1 - g1*) / (g2 - g2*)``,
       ``b = [y_c (g1 - g1*) + x_c (g2* - g2) + z_c (g1* g2 - g1 g2*)] / (g2 - g2*)`` (``g = gamma``).
    4. Eq. 3.8-3.9: ``0 = [x + a y + b] + t [v_x + a v_y] + t^2 [a_x + a a_y] / 2``; ``t_occ`` is its
       smallest positive root (eq. 3.10, ``(-B +- sqrt(B^2 - 2 A c)) / A``), ``inf`` if it has none.

    Numerics (same roots): eq. 3.8a is multiplied through by ``(g2 - g2*)``, so a line parallel to x (where
    ``x + a y + b = 0`` cannot represent it, ``a`` -> inf) still works; the roots are taken in the
    cancellation-free form (``first_root_from_inside``), and ``A = 0`` (no acceleration, or acceleration
    along the line) gives the linear root ``-c / B``.

    Modelling assumptions (where it differs from :func:`time_to_occlusion`): the shadow is the half-plane
    beyond the straight line ``(d)``, not the disc, so a target passing beside the shadow still crosses
    the (infinite) line and gets a finite time where the exact one is ``inf``; the disc lies inside that
    half-plane, so with a static camera the result never exceeds the exact one and equals it when the
    target enters at the tangent point (e.g. heading straight at the shadow centre, with any acceleration
    along that line); the camera is static (section 3.4's assumption, the line is where it is now: the UAV's
    motion, which drags the shadow at ``-h / (z_c - h) v_c``, is ignored); the occluder is fixed and
    horizontal. Not in the thesis: a target already on the shadow side of (or on) the line gets 0 (the
    thesis's smallest positive root would then be the time it leaves the half-plane); with the default
    ``u`` that is exactly when it is already in the shadow disc. No horizon (``inf`` only when the line is
    never reached). Raises ``ValueError`` if a camera is at or below a disc.
    """
    dtype = torch.promote_types(target_xy.dtype, cam_pos.dtype)
    rot = (R_WC_DOWN if rot_wc is None else torch.as_tensor(rot_wc)).to(dtype)
    as_t = lambda x: torch.as_tensor(x).to(dtype)  # noqa: E731
    target_xy, target_v, target_a, cam_pos = as_t(target_xy), as_t(target_v), as_t(target_a), as_t(cam_pos)
    disc_centre, disc_height, disc_radius = as_t(disc_centre), as_t(disc_height), as_t(disc_radius)
    shadow_centre, line_x, line_y, line_0 = _shadow_border_line(
        target_xy, cam_pos, disc_centre, disc_height, disc_radius, rot, border_dir)
    side = lambda p: line_x * p[..., 0] + line_y * p[..., 1] + line_0  # noqa: E731
    # orient so that the shadow side (that of the shadow centre) is negative
    sign = torch.where(side(shadow_centre) > 0, -1.0, 1.0).to(dtype)
    c = sign * side(target_xy)  # eq. 3.9b: [x + a y + b]
    b_lin = sign * (line_x * target_v[..., 0] + line_y * target_v[..., 1])  # [v_x + a v_y]
    a_quad = sign * (line_x * target_a[..., 0] + line_y * target_a[..., 1])  # [a_x + a a_y]
    c, b_lin, a_quad = torch.broadcast_tensors(c, b_lin, a_quad)
    # eq. 3.10: smallest positive root of (A/2) t^2 + B t + c = 0, from the free side (c > 0)
    t = first_root_from_inside(-a_quad / 2, -b_lin, -c)
    return torch.where(c <= 0, torch.zeros_like(t), t)


def _border_gamma(occ_xy, disc_height, cam_pos, rot):
    """Eq. 3.14-3.16, 3.18e-f: ``gamma = beta / alpha`` ``[..., 2]`` of the border point ``occ_xy`` at height ``h``,
    with ``(beta_1, beta_2, alpha) = R_WC ^C Occ`` and ``^C Occ = R_WC^T (Occ_W - C_W)``."""
    occ_w = torch.cat([occ_xy, disc_height.unsqueeze(-1).expand(occ_xy.shape[:-1] + (1,))], -1)
    occ_c = rotate(occ_w - cam_pos, rot, inverse=True)  # ^C Occ = R_WC^T (Occ_W - C_W)
    w = rotate(occ_c, rot)  # R_WC ^C Occ: (beta_1, beta_2, alpha)
    return w[..., :2] / w[..., 2:]


def _shadow_border_line(target_xy, cam_pos, disc_centre, disc_height, disc_radius, rot, border_dir):
    """Steps 1-3 of :func:`thesis_time_to_occlusion_accel`: the shadow centre ``S`` and the line ``(d)`` through the
    shadows ``L1, L2`` of the border points ``O + r (u +- u_perp)``, as eq. 3.18d multiplied by ``(g2 - g2*)``:
    ``line_x x + line_y y + line_0 = 0`` with ``line_x = g2 - g2*``, ``line_y = -(g1 - g1*)``,
    ``line_0 = y_c (g1 - g1*) + x_c (g2* - g2) + z_c (g1* g2 - g1 g2*)``. Raises ``ValueError`` if a camera is at
    or below a disc."""
    dtype = target_xy.dtype
    shadow_centre, _ = disc_shadow(cam_pos, disc_centre, disc_height, disc_radius)  # checks z_c > h
    u = target_xy - shadow_centre if border_dir is None else torch.as_tensor(border_dir, dtype=dtype)
    u = u / u.norm(dim=-1, keepdim=True).clamp(min=1e-12)
    u_perp = torch.stack([-u[..., 1], u[..., 0]], -1)
    r = disc_radius.unsqueeze(-1)
    cam_xy, z_c = cam_pos[..., :2], cam_pos[..., 2]
    g = _border_gamma(disc_centre + r * (u + u_perp), disc_height, cam_pos, rot)
    gs = _border_gamma(disc_centre + r * (u - u_perp), disc_height, cam_pos, rot)
    g1, g2, g1s, g2s = g[..., 0], g[..., 1], gs[..., 0], gs[..., 1]
    # eq. 3.18d times (g2 - g2*): line_x x + line_y y + line_0 = 0
    line_x = g2 - g2s
    line_y = -(g1 - g1s)
    line_0 = cam_xy[..., 1] * (g1 - g1s) + cam_xy[..., 0] * (g2s - g2) + z_c * (g1s * g2 - g1 * g2s)
    return shadow_centre, line_x, line_y, line_0
