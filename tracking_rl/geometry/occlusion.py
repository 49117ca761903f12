"""Occlusion and field-of-view timing for a downward camera: pure, batched torch functions.

Groundwork for occlusion-aware tracking, after the thesis seed (``shared/seeds/
occlusion_avoidance_aerial_tracking_thesis.txt``, sections 3.2-3.5 and chapter 5, Eq. 2), with each
formula re-derived here (the seed has sign and x/y typos).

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

Moving camera at constant altitude: ``S(t) = k O + (1 - k) C_xy(t)``, so the shadow moves with velocity
``(1 - k) v_c = -h / (z_c - h) v_c``: *opposite* to the UAV, and slower than it when ``h < z_c / 2``.
With the target ``p(t) = p0 + v t + a t^2 / 2`` the relative position is
``d(t) = d0 + w t + a t^2 / 2`` with ``d0 = p0 - S(0)``, ``w = v - (1 - k) v_c``, and the target is
occluded iff ``f(t) = |d(t)|^2 - (k r)^2 < 0``; ``f`` is a quartic
``|a|^2/4 t^4 + (a.w) t^3 + (|w|^2 + a.d0) t^2 + 2 (d0.w) t + |d0|^2 - R^2`` (a quadratic when
``a = 0``).
"""
from __future__ import annotations

import math

import torch

from tracking_rl.geometry.camera import R_WC_DOWN, Camera, backproject_to_ground, rotate

__all__ = [
    "disc_shadow",
    "is_occluded",
    "time_to_occlusion",
    "thesis_time_to_occlusion_linear",
    "thesis_time_to_occlusion_accel",
    "time_to_exit_fov",
    "depth_from_box_height",
    "ground_point_from_box",
]


def _check_above(cam_z: torch.Tensor, disc_height: torch.Tensor) -> None:
    if disc_height.numel() and cam_z.numel() and bool((cam_z <= disc_height).any()):
        raise ValueError(
            "camera below an occluder: every camera altitude must exceed every disc height "
            "(z_c > h), the shadow of a disc at or above the camera is undefined"
        )


def _check_level_flight(cam_v: torch.Tensor) -> None:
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
    _check_above(z, disc_height)
    k = z / (z - disc_height)
    c_xy = cam_pos[..., :2]
    centre = c_xy + (disc_centre - c_xy) * k.unsqueeze(-1)
    return centre, disc_radius * k


def _reduce(values: torch.Tensor, reduce: bool, how: str) -> torch.Tensor:
    if not reduce:
        return values
    if how == "any":
        return values.any(dim=-1) if values.shape[-1] else torch.zeros(values.shape[:-1], dtype=torch.bool, device=values.device)
    pad = torch.full(values.shape[:-1] + (1,), math.inf, dtype=values.dtype, device=values.device)
    return torch.cat([values, pad], dim=-1).amin(dim=-1)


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


def _first_entry_time(c4, c3, c2, c1, c0, horizon: float, grid: int = 33) -> torch.Tensor:
    """First ``t`` in ``[0, horizon]`` with ``f(t) = c4 t^4 + c3 t^3 + c2 t^2 + c1 t + c0 <= 0``, ``inf`` if none.

    Float64 coefficients, broadcast together; returns their broadcast shape. Where ``f`` is a quadratic
    (``c4 = c3 = 0``: the target's acceleration is zero) the root is taken in closed form
    (:func:`_first_entry_quadratic`, no iteration); the other elements (a true quartic) go through
    :func:`_first_entry_general`, those elements only (one host sync to find them, none of the rest).
    """
    shape = torch.broadcast_shapes(c4.shape, c3.shape, c2.shape, c1.shape, c0.shape)
    t = _first_entry_quadratic(c2.expand(shape), c1.expand(shape), c0.expand(shape), horizon)
    # the quartic elements, less those already inside (c0 < 0: t = 0 whatever the degree)
    general = (((c4 != 0) | (c3 != 0)) & ~(c0 < 0)).expand(shape).reshape(-1).nonzero().squeeze(-1)
    if general.numel():
        flat = torch.stack([x.expand(shape).reshape(-1)[general] for x in (c4, c3, c2, c1, c0)], -1)
        t = t.reshape(-1).index_put((general,), _first_entry_general(flat, horizon, grid)).reshape(shape)
    return t


def _first_entry_quadratic(c2: torch.Tensor, c1: torch.Tensor, c0: torch.Tensor, horizon: float) -> torch.Tensor:
    """First ``t`` in ``[0, horizon]`` with ``c2 t^2 + c1 t + c0 <= 0``, ``inf`` if none: closed form, batched.

    ``0`` where ``c0 <= 0`` (already inside). Else (``f(0) > 0``) it is the smallest positive real root, which
    exists iff the roots are real (``c1^2 >= 4 c2 c0``; a double root is a tangency: the target touches the
    shadow, ``f = 0``, counted as an entry as ``f <= 0`` says) and, for ``c2 > 0``, ``c1 < 0`` (both roots
    positive, product ``c0 / c2 > 0``, sum ``-c1 / c2 > 0``); for ``c2 <= 0`` one root is positive whenever the
    roots are real (``c2 = 0``: the linear root ``-c0 / c1`` for ``c1 < 0``; ``c2 = c1 = 0``, e.g. ``w = 0``:
    none). Cancellation-free: with ``q = -(c1 + sign(c1) sqrt(disc)) / 2`` the roots are ``c0 / q`` and
    ``q / c2``; for ``c1 < 0``, ``q = (-c1 + sqrt(disc)) / 2 > 0`` and the smaller root is ``c0 / q``. Roots after
    ``horizon`` give ``inf``; NaN coefficients give ``inf``.
    """
    disc = c1 * c1 - 4.0 * c2 * c0
    sq = disc.clamp(min=0.0).sqrt()
    q = -0.5 * (c1 + torch.where(c1 >= 0, sq, -sq))
    # c1 < 0: q > 0 and c0 / q is the smaller positive root for c2 >= 0 (c2 = 0: c0 / q = -c0 / c1, the linear
    # root); c2 < 0 and c1 >= 0: q <= 0, the positive root is q / c2 (c0 / q < 0)
    t = torch.where(c1 < 0, c0 / q, q / torch.where(c2 != 0, c2, torch.ones_like(c2)))
    ok = (disc >= 0) & ((c1 < 0) | (c2 < 0)) & (t <= horizon)
    t = torch.where(ok, t, torch.full_like(t, math.inf))
    return torch.where(c0 <= 0, torch.zeros_like(t), t)


def _first_entry_general(flat: torch.Tensor, horizon: float, grid: int = 33) -> torch.Tensor:
    """:func:`_first_entry_time` for rows ``flat [n, 5]`` (float64, ``n > 0``) of any degree, by bracketing.

    Candidates: real parts of the quartic's roots (float64 companion-matrix eigenvalues, used only where
    the leading coefficient is not negligible), the roots of the quadratic part, and a uniform grid; all are
    sorted with their midpoints, ``f`` is evaluated on that sequence and the first sign change to ``<= 0``
    is bracketed and bisected to machine precision. Every real root of ``f`` in ``[0, horizon]`` lies
    (approximately) among the candidates, so every interval where ``f < 0`` contains a midpoint or
    candidate: short dips between grid points are not missed. Each row is independent of the others.
    """
    n = flat.shape[0]
    c4, c3, c2, c1, c0 = flat.unbind(-1)
    scale = flat.abs().amax(-1).clamp(min=1e-300)
    quartic = c4.abs() > 1e-12 * scale
    lead = torch.where(quartic, c4, torch.ones_like(c4))
    comp = torch.zeros(n, 4, 4, dtype=torch.float64, device=flat.device)
    comp[:, 1:, :3] = torch.eye(3, dtype=torch.float64, device=flat.device)
    comp[:, 0, :] = -torch.stack([c3, c2, c1, c0], -1) / lead.unsqueeze(-1)
    comp = torch.where(quartic[:, None, None], comp, torch.zeros_like(comp))
    roots4 = torch.linalg.eigvals(comp).real
    roots4 = torch.where(quartic.unsqueeze(-1), roots4, torch.zeros_like(roots4))
    # quadratic part c2 t^2 + c1 t + c0, vertex included
    disc = (c1**2 - 4 * c2 * c0).clamp(min=0.0)
    q = -0.5 * (c1 + torch.where(c1 >= 0, 1.0, -1.0) * disc.sqrt())
    safe = lambda x: torch.where(x.abs() > 1e-300, x, torch.ones_like(x))  # noqa: E731
    r2 = torch.stack([
        torch.where(c2.abs() > 1e-300, q / safe(c2), torch.zeros_like(q)),
        torch.where(q.abs() > 1e-300, c0 / safe(q), torch.zeros_like(q)),
        torch.where(c2.abs() > 1e-300, -c1 / (2 * safe(c2)), torch.zeros_like(q)),
    ], -1)
    roots2 = torch.where(quartic.unsqueeze(-1), torch.zeros_like(r2), r2)
    ts = torch.linspace(0.0, horizon, grid, dtype=torch.float64, device=flat.device).expand(n, grid)
    cand = torch.cat([ts, roots4, roots2], -1)
    cand = torch.nan_to_num(cand, nan=0.0).clamp(0.0, horizon).sort(-1).values
    mids = 0.5 * (cand[:, 1:] + cand[:, :-1])
    pts = torch.stack([cand[:, :-1], mids], -1).reshape(n, -1)
    pts = torch.cat([pts, cand[:, -1:]], -1)
    def f(t, k):
        return (((k[0] * t + k[1]) * t + k[2]) * t + k[3]) * t + k[4]

    k = [col.unsqueeze(-1) for col in (c4, c3, c2, c1, c0)]
    neg = f(pts, k) <= 0
    found = neg.any(-1)
    t = torch.full((n,), math.inf, dtype=torch.float64, device=flat.device)
    rows = found.nonzero().squeeze(-1)  # bisect only the rows that have an entry (each row on its own)
    if rows.numel():
        neg, pts, k = neg[rows], pts[rows], [x[rows] for x in k]
        j = neg.int().argmax(-1).clamp(min=1)
        hi = pts.gather(-1, j.unsqueeze(-1))
        lo = pts.gather(-1, (j - 1).unsqueeze(-1))
        for _ in range(64):
            mid = 0.5 * (lo + hi)
            m_neg = f(mid, k) <= 0
            hi = torch.where(m_neg, mid, hi)
            lo = torch.where(m_neg, lo, mid)
        t[rows] = hi.squeeze(-1)
    return t


def time_to_occlusion(
    p0, v, a, cam_p0, cam_v, disc_centre, disc_height, disc_radius, horizon: float = 10.0, reduce: bool = True
) -> torch.Tensor:
    """Exact first time the ground target enters a disc's shadow (occlusion), within ``horizon`` seconds.

    Target ``p(t) = p0 + v t + a t^2 / 2`` (``[..., 2]`` each; ``a`` may be zero: constant velocity, the
    thesis's Case 1; ``a != 0``: Case 2), camera ``C(t) = cam_p0 + cam_v t`` (``[..., 3]``, constant
    altitude: ``cam_v[..., 2]`` must be 0, else ``ValueError``; a ``[..., 2]`` ``cam_v`` is taken as
    horizontal). Discs on a trailing axis ``K``. Solves ``f(t) = |d0 + w t + a t^2/2|^2 - R^2 = 0`` for the
    first entry (module docstring, 'Moving camera'; ``a = 0`` reduces to the smaller root of
    ``|d0 + w t|^2 = R^2``), by :func:`_first_entry_time` (float64; in closed form where ``a = 0``, else
    bracketed and bisected to machine precision).
    Returns ``t [...]`` (or ``[..., K]``): 0 if already occluded, ``inf`` if no entry in ``[0, horizon]``.
    """
    _check_level_flight(cam_v)
    dtype = torch.promote_types(p0.dtype, cam_p0.dtype)
    f64 = lambda x: torch.as_tensor(x).to(torch.float64)  # noqa: E731
    p0, v, a, cam_p0, cam_v = f64(p0), f64(v), f64(a), f64(cam_p0), f64(cam_v)
    h, r = f64(disc_height), f64(disc_radius)
    ox, oy = f64(disc_centre).unbind(-1)  # [..., K]
    col = lambda x, i: x[..., i : i + 1]  # noqa: E731  [..., 1], against the disc axis K
    # component by component (x and y), the arithmetic of disc_shadow and of the dot products written out:
    # S(0) = C_xy + (O - C_xy) k, R = r k, d0 = p0 - S(0), w = v - (1 - k) v_c
    z = col(cam_p0, 2)
    _check_above(z, h)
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
    t = _first_entry_time(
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
    _check_above(cam_pos[..., 2], disc_height)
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

    Typos fixed: eq. 3.14a ``x_Occ - r`` -> ``x_Occ1 - r``; eq. 3.14b ``lambda`` -> ``lambda_1`` and its
    z-coefficient ``s phi c phi`` -> ``s psi s theta c phi - c psi s phi`` (entry (2, 3) of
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
    Numerics (same roots): eq. 3.8a is multiplied through by ``(g2 - g2*)``, so a line parallel to x (where
    ``x + a y + b = 0`` cannot represent it, ``a`` -> inf) still works; the roots are taken in the
    cancellation-free form (``_first_root_from_inside``), and ``A = 0`` (no acceleration, or acceleration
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
    shadow_centre, _ = disc_shadow(cam_pos, disc_centre, disc_height, disc_radius)  # checks z_c > h
    u = target_xy - shadow_centre if border_dir is None else torch.as_tensor(border_dir, dtype=dtype)
    u = u / u.norm(dim=-1, keepdim=True).clamp(min=1e-12)
    u_perp = torch.stack([-u[..., 1], u[..., 0]], -1)
    r = disc_radius.unsqueeze(-1)
    cam_xy, z_c = cam_pos[..., :2], cam_pos[..., 2]

    def gamma(occ_xy):  # eq. 3.14-3.16, 3.18e-f: gamma = beta / alpha of one border point
        occ_w = torch.cat([occ_xy, disc_height.unsqueeze(-1).expand(occ_xy.shape[:-1] + (1,))], -1)
        occ_c = rotate(occ_w - cam_pos, rot, inverse=True)  # ^C Occ = R_WC^T (Occ_W - C_W)
        w = rotate(occ_c, rot)  # R_WC ^C Occ: (beta_1, beta_2, alpha)
        return w[..., :2] / w[..., 2:]

    g = gamma(disc_centre + r * (u + u_perp))
    gs = gamma(disc_centre + r * (u - u_perp))
    g1, g2, g1s, g2s = g[..., 0], g[..., 1], gs[..., 0], gs[..., 1]
    # eq. 3.18d times (g2 - g2*): line_x x + line_y y + line_0 = 0
    line_x = g2 - g2s
    line_y = -(g1 - g1s)
    line_0 = cam_xy[..., 1] * (g1 - g1s) + cam_xy[..., 0] * (g2s - g2) + z_c * (g1s * g2 - g1 * g2s)
    side = lambda p: line_x * p[..., 0] + line_y * p[..., 1] + line_0  # noqa: E731
    # orient so that the shadow side (that of the shadow centre) is negative
    sign = torch.where(side(shadow_centre) > 0, -1.0, 1.0).to(dtype)
    c = sign * side(target_xy)  # eq. 3.9b: [x + a y + b]
    b_lin = sign * (line_x * target_v[..., 0] + line_y * target_v[..., 1])  # [v_x + a v_y]
    a_quad = sign * (line_x * target_a[..., 0] + line_y * target_a[..., 1])  # [a_x + a a_y]
    c, b_lin, a_quad = torch.broadcast_tensors(c, b_lin, a_quad)
    # eq. 3.10: smallest positive root of (A/2) t^2 + B t + c = 0, from the free side (c > 0)
    t = _first_root_from_inside(-a_quad / 2, -b_lin, -c)
    return torch.where(c <= 0, torch.zeros_like(t), t)


def _first_root_from_inside(qa, qb, qc, quadratic: bool = True) -> torch.Tensor:
    """Smallest ``t > 0`` with ``qa t^2 + qb t + qc = 0`` given ``qc < 0`` (inside); ``inf`` if none.

    ``quadratic=False`` promises ``qa == 0`` everywhere (no acceleration) and skips the quadratic branch,
    which ``qa == 0`` never selects: the same result.
    """
    inf = torch.full_like(qc, math.inf)
    safe = lambda x: torch.where(x != 0, x, torch.ones_like(x))  # noqa: E731
    if not quadratic:
        return torch.where(qb > 0, -qc / safe(qb), inf)
    disc = qb**2 - 4 * qa * qc
    real = disc >= 0
    sq = disc.clamp(min=0).sqrt()
    q = -0.5 * (qb + torch.where(qb >= 0, sq, -sq))
    r1 = torch.where(qa != 0, q / safe(qa), inf)
    r2 = torch.where(q != 0, qc / safe(q), inf)
    r1 = torch.where(real & (r1 > 0), r1, inf)
    r2 = torch.where(real & (r2 > 0), r2, inf)
    quad = torch.minimum(r1, r2)
    lin = torch.where(qb > 0, -qc / safe(qb), inf)
    return torch.where(qa == 0, lin, quad)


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
    t_hi = _first_root_from_inside(a / 2, rv, e0 - hi, quadratic)
    t_lo = _first_root_from_inside(-a / 2, -rv, lo - e0, quadratic)
    t = torch.minimum(t_hi, t_lo).amin(-1)
    t = torch.where(t <= horizon, t, torch.full_like(t, math.inf))
    return torch.where(outside, torch.zeros_like(t), t)


def _relative_motion(p0, v, a, cam_pos, cam_v):
    """The camera's altitude and the target's offset, relative velocity and acceleration from the camera (level flight
    only; the camera above the ground), broadcast together: ``(z, e0, rv, a)``."""
    _check_level_flight(cam_v)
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
    a ``g_i`` from inside (``_first_root_from_inside`` on ``-g_i``); 0 if some ``g_i(0) <= 0`` (outside or on an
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
    t = _first_root_from_inside(-g2, -g1, -g0, bool(a.any())).amin(-1)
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
