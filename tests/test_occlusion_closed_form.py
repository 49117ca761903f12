"""The constant-velocity time to occlusion in closed form against a brute-force scan, and the per-element split.

``time_to_occlusion`` solves ``f(t) = c2 t^2 + c1 t + c0 <= 0`` in closed form where the target's acceleration is
zero and keeps the bracketing quartic solver (``first_entry_general``) for the other elements only. Here: the
closed form against a fine time grid on random cases and on the edge cases (inside at t = 0, on the boundary,
no root, tangency, w = 0, the horizon cap, NaN), against the bracketing solver (which handled every element
before), mixed batches, and ``is_occluded``'s broadcasting.
"""
import math

import pytest
import torch

from tracking_rl.geometry.roots import first_entry_general, first_entry_quadratic, first_entry_time
from tracking_rl.geometry.shadow import is_occluded
from tracking_rl.geometry.time_to_occlusion import time_to_occlusion

D = torch.float64
HORIZON = 4.0
DT = 1e-3
INF = math.inf


def scan_first(c2, c1, c0, horizon=HORIZON, dt=DT):
    """Brute force: the first grid time ``k dt`` in ``[0, horizon]`` with ``f(k dt) <= 0``; ``inf`` if none."""
    n = c0.shape[0]
    first = torch.full((n,), INF, dtype=D)
    steps = int(round(horizon / dt))
    for start in range(0, steps + 1, 1000):
        t = torch.arange(start, min(start + 1000, steps + 1), dtype=D).unsqueeze(-1) * dt  # [T, 1]
        neg = (c2 * t + c1) * t + c0 <= 0  # [T, n]
        cand = (start + neg.int().argmax(0)).to(D) * dt
        first = torch.where(torch.isinf(first) & neg.any(0), cand, first)
    return first


def random_quadratics(n, seed):
    """Coefficients of ``|d0 + w t|^2 - R^2`` for random geometry (``a = 0``): ``c2 = |w|^2``, ``c1 = 2 d0.w``."""
    g = torch.Generator().manual_seed(seed)
    u = lambda *shape: torch.rand(*shape, generator=g, dtype=D)  # noqa: E731
    d0 = u(n, 2) * 16 - 8
    big_r = 0.3 + 3 * u(n)
    w = -d0 / (0.5 + 6 * u(n, 1)) + (u(n, 2) * 3 - 1.5)  # roughly towards the shadow: many entries
    w[: n // 20] = 0.0  # w == 0: static relative to the shadow
    return (w * w).sum(-1), 2 * (d0 * w).sum(-1), (d0 * d0).sum(-1) - big_r**2


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_closed_form_matches_a_fine_time_scan(seed):
    c2, c1, c0 = random_quadratics(10000, seed)
    t = first_entry_quadratic(c2, c1, c0, HORIZON)
    brute = scan_first(c2, c1, c0)
    fin = torch.isfinite(brute)
    assert 0.2 < fin.double().mean() < 0.9 and (c0 < 0).any() and (c2 == 0).any()  # both outcomes, insiders, w = 0
    # the scan's first blocked grid point k dt: the exact entry lies in ((k - 1) dt, k dt]
    assert ((t <= brute + 1e-12) & (t > brute - DT - 1e-12))[fin].all()
    assert (t[c0 <= 0] == 0).all()
    # never blocked on the grid: inf, or an entry in the last step before the horizon, or a dip into the shadow
    # shorter than a step (the second root, c0 / (c2 t1), within a step of the first)
    miss = ~fin & torch.isfinite(t)
    assert miss.sum() <= 3
    tm = t[miss]
    assert ((tm > HORIZON - DT) | (c0[miss] / (c2[miss] * tm) - tm < DT)).all()
    assert torch.isinf(t[~fin & ~miss]).all()
    # the root: f(t) = 0 up to rounding, and f > 0 just before it
    ok = fin & (t > 0)
    f = lambda tt: (c2[ok] * tt + c1[ok]) * tt + c0[ok]  # noqa: E731
    scale = c2[ok] * t[ok] ** 2 + c1[ok].abs() * t[ok] + c0[ok].abs()
    assert (f(t[ok]).abs() <= 1e-12 * scale).all()
    assert (f(t[ok] * (1 - 1e-6)) > 0).all()


def test_closed_form_edge_cases():
    rows = [  # (c2, c1, c0, expected): f = c2 t^2 + c1 t + c0, horizon 4
        (1.0, 0.0, -1.0, 0.0),  # inside at t = 0
        (1.0, -4.0, 0.0, 0.0),  # on the boundary, entering
        (1.0, 4.0, 0.0, 0.0),  # on the boundary, leaving: f(0) = 0 <= 0 still counts
        (0.0, 0.0, 0.0, 0.0),  # on the boundary, at rest
        (0.0, 0.0, 1.0, INF),  # w == 0 outside: never
        (0.0, 0.0, -1.0, 0.0),  # w == 0 inside
        (1.0, -2.0, 2.0, INF),  # no real root: passes beside the shadow
        (1.0, -6.0, 9.0, 3.0),  # tangency: (t - 3)^2, touches at t = 3
        (1.0, -4.0, 3.0, 1.0),  # roots 1 and 3: the first
        (1.0, 4.0, 3.0, INF),  # roots -1 and -3: moving away
        (1.0, -10.0, 24.0, 4.0),  # roots 4 and 6: the entry at the horizon itself, kept
        (1.0, -10.0, 21.0, 3.0),  # roots 3 and 7
        (1.0, -10.0, 16.0, 2.0),  # roots 2 and 8
        (1.0, -(4.0 + 5.0), 4.0 * 5.0, 4.0),  # roots 4 and 5: the same
        (1.0, -(4.1 + 5.0), 4.1 * 5.0, INF),  # roots 4.1 and 5: after the horizon
        (0.0, -2.0, 4.0, 2.0),  # a linear f (c2 = 0): -2 t + 4
        (0.0, -1.0, 8.0, INF),  # linear, root 8 > horizon
        (-1.0, 0.0, 4.0, 2.0),  # c2 < 0: one positive root
        (-1.0, 3.0, 4.0, 4.0),  # c2 < 0, c1 > 0: roots -1 and 4
        (float("nan"), -1.0, 1.0, INF),
        (1.0, float("nan"), 1.0, INF),
        (1.0, -4.0, float("nan"), INF),
    ]
    c2, c1, c0, expected = (torch.tensor(col, dtype=D) for col in zip(*rows))
    t = first_entry_quadratic(c2, c1, c0, HORIZON)
    assert torch.allclose(t, expected, rtol=0, atol=1e-12), torch.stack([t, expected], -1)
    assert (t[[0, 1, 2, 3, 5]] == 0).all()
    # the bracketing solver (the quartic path, which handled these before) agrees, the degenerate f(0) = 0 rows aside
    keep = [i for i in range(len(rows)) if i not in (1, 2, 3) and not any(math.isnan(x) for x in rows[i][:3])]
    flat = torch.stack([torch.zeros_like(c2), torch.zeros_like(c2), c2, c1, c0], -1)[keep]
    general = first_entry_general(flat, HORIZON)
    general = torch.where(flat[:, 4] < 0, torch.zeros_like(general), general)
    # (to sqrt(eps) at the tangency, where the evaluated f <= 0 in a band of that width around the double root:
    # bisection finds 3 - 3e-8, the closed form 3)
    assert torch.allclose(general, t[keep], rtol=0, atol=1e-7)


def test_closed_form_agrees_with_the_bracketing_solver():
    c2, c1, c0 = random_quadratics(50000, 7)
    t = first_entry_quadratic(c2, c1, c0, HORIZON)
    out = c0 > 0
    flat = torch.stack([torch.zeros_like(c2), torch.zeros_like(c2), c2, c1, c0], -1)[out]
    general = first_entry_general(flat, HORIZON)
    assert torch.equal(torch.isinf(general), torch.isinf(t[out]))
    fin = torch.isfinite(general)
    assert (general[fin] - t[out][fin]).abs().max() < 1e-11
    # in float32 (what the environment keeps) they are the same numbers
    assert torch.equal(general[fin].float(), t[out][fin].float()) or (
        (general[fin].float() != t[out][fin].float()).sum() <= 2
    )


def test_only_accelerating_elements_take_the_quartic_path():
    g = torch.Generator().manual_seed(3)
    u = lambda *shape: torch.rand(*shape, generator=g, dtype=D)  # noqa: E731
    n, k = 3000, 3
    p0, v = u(n, 2) * 20 - 10, u(n, 2) * 4 - 2
    a = u(n, 2) * 2 - 1
    a[::2] = 0.0  # half constant velocity
    a[1::4, 1] = 0.0  # some with a single zero component (still quartic)
    cam = torch.cat([u(n, 2) * 4 - 2, 8 + 4 * u(n, 1)], -1)
    cam_v = torch.cat([u(n, 2) * 2 - 1, torch.zeros(n, 1, dtype=D)], -1)
    centre, h, r = u(n, k, 2) * 8 - 4, 1 + 3 * u(n, k), 0.5 + 1.5 * u(n, k)
    t = time_to_occlusion(p0, v, a, cam, cam_v, centre, h, r, horizon=HORIZON, reduce=False)
    assert t.shape == (n, k)
    # row by row, alone: the same numbers (no element depends on the others or on which path they share)
    for i in range(0, n, 97):
        alone = time_to_occlusion(p0[i:i + 1], v[i:i + 1], a[i:i + 1], cam[i:i + 1], cam_v[i:i + 1], centre[i:i + 1],
                                  h[i:i + 1], r[i:i + 1], horizon=HORIZON, reduce=False)
        assert torch.equal(alone, t[i:i + 1])
    # the whole batch at a = 0 against the bracketing solver (the old path for every element)
    z = torch.zeros_like(a)
    t0 = time_to_occlusion(p0, v, z, cam, cam_v, centre, h, r, horizon=HORIZON, reduce=False)
    assert torch.equal(t0[::2], t[::2])
    # the components as the module docstring writes them
    s = cam[:, None, :2] + (centre - cam[:, None, :2]) * (cam[:, None, 2:] / (cam[:, None, 2:] - h[..., None]))
    kk = cam[:, None, 2] / (cam[:, None, 2] - h)
    d0 = p0[:, None] - s
    w = v[:, None] - (1 - kk)[..., None] * cam_v[:, None, :2]
    c2, c1, c0 = (w * w).sum(-1), 2 * (d0 * w).sum(-1), (d0 * d0).sum(-1) - (r * kk) ** 2
    zero = torch.zeros_like(c2)
    flat = torch.stack([zero, zero, c2, c1, c0], -1).reshape(-1, 5)
    general = first_entry_general(flat, HORIZON).reshape(n, k)
    general = torch.where(c0 < 0, torch.zeros_like(general), general)
    assert torch.equal(torch.isinf(general), torch.isinf(t0))
    fin = torch.isfinite(general)
    assert (general[fin] - t0[fin]).abs().max() < 1e-9
    # first_entry_time broadcasts its coefficients
    out = first_entry_time(zero[:, :1], zero[:1, :1], c2, c1, c0, HORIZON)
    assert torch.equal(out, first_entry_quadratic(c2, c1, c0, HORIZON))


@pytest.mark.parametrize("shapes", [
    ((64, 1, 50, 2), (64, 1, 1, 3), (64, 1, 1, 3, 2), (64, 1, 1, 3)),  # the world's sample grid
    ((7, 2), (3,), (4, 2), (4,)),  # unbatched camera and discs
    ((5, 7, 2), (7, 3), (7, 4, 2), (7, 4)),
    ((2,), (6, 3), (6, 1, 2), (6, 1)),
    ((3, 20, 2), (3, 1, 3), (3, 1, 20, 2), (3, 1, 20)),  # more discs than the unrolled loop takes
    ((9, 2), (9, 3), (9, 0, 2), (9, 0)),  # no discs
])
def test_is_occluded_broadcasts_like_the_direct_test(shapes):
    tshape, cshape, dshape, rshape = shapes
    g = torch.Generator().manual_seed(len(tshape) + dshape[-2])
    u = lambda *shape: torch.rand(*shape, generator=g)  # noqa: E731
    pts = u(*tshape) * 8 - 4
    cam = u(*cshape)
    cam[..., 2] = 8 + 4 * cam[..., 2]
    centre, h, r = u(*dshape) * 4 - 2, 1 + 3 * u(*dshape[:-1]), 0.5 + 2 * u(*rshape)
    # direct: the segment from the ground point to the camera crosses z = h inside the disc
    s = (h / cam[..., 2:3]).unsqueeze(-1)
    cam_xy = cam[..., :2].unsqueeze(-2)
    q = pts.unsqueeze(-2) + (cam_xy - pts.unsqueeze(-2)) * s
    direct = ((q - centre) ** 2).sum(-1) < r**2
    per = is_occluded(pts, cam, centre, h, r, reduce=False)
    assert per.shape == direct.shape
    # the shadow test equals the segment test up to rounding at the rim: compare away from it
    margin = (((q - centre) ** 2).sum(-1) - r**2).abs() > 1e-4
    assert torch.equal(per[margin], direct[margin])
    red = is_occluded(pts, cam, centre, h, r)
    assert red.shape == direct.shape[:-1] and torch.equal(red, per.any(-1))
