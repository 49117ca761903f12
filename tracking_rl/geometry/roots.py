"""First roots of low-degree polynomials in time: the first entry of ``f(t) <= 0`` on ``[0, horizon]`` (a quartic,
in closed form where it is a quadratic) and the first exit from inside a quadratic's negative side; batched torch.
"""
from __future__ import annotations

import math

import torch

__all__ = ["first_entry_time", "first_entry_quadratic", "first_entry_general", "first_root_from_inside"]


def first_entry_time(c4, c3, c2, c1, c0, horizon: float, grid: int = 33) -> torch.Tensor:
    """First ``t`` in ``[0, horizon]`` with ``f(t) = c4 t^4 + c3 t^3 + c2 t^2 + c1 t + c0 <= 0``, ``inf`` if none.

    Float64 coefficients, broadcast together; returns their broadcast shape. Where ``f`` is a quadratic
    (``c4 = c3 = 0``: the target's acceleration is zero) the root is taken in closed form
    (:func:`first_entry_quadratic`, no iteration); the other elements (a true quartic) go through
    :func:`first_entry_general`, those elements only (one host sync to find them, none of the rest).
    """
    shape = torch.broadcast_shapes(c4.shape, c3.shape, c2.shape, c1.shape, c0.shape)
    t = first_entry_quadratic(c2.expand(shape), c1.expand(shape), c0.expand(shape), horizon)
    # the quartic elements, less those already inside (c0 < 0: t = 0 whatever the degree)
    general = (((c4 != 0) | (c3 != 0)) & ~(c0 < 0)).expand(shape).reshape(-1).nonzero().squeeze(-1)
    if general.numel():
        flat = torch.stack([x.expand(shape).reshape(-1)[general] for x in (c4, c3, c2, c1, c0)], -1)
        t = t.reshape(-1).index_put((general,), first_entry_general(flat, horizon, grid)).reshape(shape)
    return t


def first_entry_quadratic(c2: torch.Tensor, c1: torch.Tensor, c0: torch.Tensor, horizon: float) -> torch.Tensor:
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


def first_entry_general(flat: torch.Tensor, horizon: float, grid: int = 33) -> torch.Tensor:
    """:func:`first_entry_time` for rows ``flat [n, 5]`` (float64, ``n > 0``) of any degree, by bracketing.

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


def first_root_from_inside(qa, qb, qc, quadratic: bool = True) -> torch.Tensor:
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
