"""Occlusion / field-of-view geometry against brute force (direct line-of-sight tests, fine time steps)."""
import math

import pytest
import torch

from tracking_rl.geometry.camera import Camera, footprint_corners, project, project_boxes
from tracking_rl.geometry.fov import depth_from_box_height, ground_point_from_box, time_to_exit_fov
from tracking_rl.geometry.shadow import disc_shadow, is_occluded
from tracking_rl.geometry.time_to_occlusion import (
    thesis_time_to_occlusion_accel,
    thesis_time_to_occlusion_linear,
    time_to_occlusion,
)

D = torch.float64
DT = 1e-3
HORIZON = 4.0


def los_blocked(p_xy, cam, centre, h, r):
    """Direct segment-vs-disc test: the segment (p, 0) -> cam crosses z = h at fraction h / z_c."""
    s = (h / cam[..., 2]).unsqueeze(-1)
    q = p_xy + (cam[..., :2] - p_xy) * s
    return ((q - centre) ** 2).sum(-1) < r**2


def random_configs(n, seed, accel, cam_moving):
    g = torch.Generator().manual_seed(seed)
    u = lambda *shape: torch.rand(*shape, generator=g, dtype=D)  # noqa: E731
    cam = torch.cat([u(n, 2) * 6 - 3, 6 + 10 * u(n, 1)], -1)
    h = cam[:, 2] * (0.1 + 0.6 * u(n))
    r = 0.3 + 1.5 * u(n)
    centre = u(n, 2) * 6 - 3
    p0 = u(n, 2) * 20 - 10
    # aim roughly at the occluder so that a good share of the runs does get occluded
    v = (centre - p0) / (1 + 4 * u(n, 1)) + (u(n, 2) * 4 - 2)
    a = (u(n, 2) * 4 - 2) if accel else torch.zeros(n, 2, dtype=D)
    cam_v = torch.cat([u(n, 2) * 4 - 2, torch.zeros(n, 1, dtype=D)], -1) if cam_moving else torch.zeros(n, 3, dtype=D)
    return p0, v, a, cam, cam_v, centre, h, r


def brute_time(p0, v, a, cam, cam_v, centre, h, r):
    n = p0.shape[0]
    first = torch.full((n,), math.inf, dtype=D)
    steps = int(round(HORIZON / DT))
    for start in range(0, steps + 1, 500):
        t = torch.arange(start, min(start + 500, steps + 1), dtype=D).unsqueeze(-1) * DT  # [T, 1]
        p = p0 + v * t.unsqueeze(-1) + 0.5 * a * t.unsqueeze(-1) ** 2
        c = cam + cam_v * t.unsqueeze(-1)
        blocked = los_blocked(p, c, centre, h, r)  # [T, n]
        any_b = blocked.any(0)
        idx = blocked.int().argmax(0).to(D)
        cand = (start + idx) * DT
        first = torch.where(torch.isinf(first) & any_b, cand, first)
        if not torch.isinf(first).any():
            break
    return first


@pytest.mark.parametrize(
    "accel,cam_moving,seed", [(False, False, 0), (False, True, 1), (True, False, 2), (True, True, 3)]
)
def test_time_to_occlusion_matches_brute_force(accel, cam_moving, seed):
    cfg = random_configs(3000, seed, accel, cam_moving)
    p0, v, a, cam, cam_v, centre, h, r = cfg
    exact = time_to_occlusion(p0, v, a, cam, cam_v, centre[:, None], h[:, None], r[:, None], horizon=HORIZON)
    brute = brute_time(*cfg)
    assert exact.shape == (3000,)
    finite = torch.isfinite(brute)
    assert 0.2 < finite.double().mean() < 0.95  # the sample exercises both outcomes
    # brute found the first blocked step k*DT: the exact entry lies in ((k-1) DT, k DT]
    ok = (exact <= brute + 1e-9) & (exact > brute - DT - 1e-9)
    ok |= (brute == 0) & (exact == 0)
    assert ok[finite].all(), (exact[finite][~ok[finite]][:5], brute[finite][~ok[finite]][:5])
    # brute never blocked: exact is inf, or an entry shorter than a step / after the last step
    miss = ~finite & torch.isfinite(exact)
    if miss.any():
        assert miss.sum() <= 3
        te = exact[miss]
        args = [x[miss] for x in cfg]
        # at (just after) the exact entry the line of sight is blocked by the direct test
        t2 = (te + 1e-7)[:, None]
        p2 = args[0] + args[1] * t2 + 0.5 * args[2] * t2**2
        assert los_blocked(p2, args[3] + args[4] * t2, args[5], args[6], args[7]).all()


def test_is_occluded_matches_direct_line_of_sight():
    p0, _, _, cam, _, centre, h, r = random_configs(5000, 7, False, False)
    pts = centre + (torch.rand(5000, 2, generator=torch.Generator().manual_seed(8), dtype=D) * 8 - 4)
    direct = los_blocked(pts, cam, centre, h, r)
    ours = is_occluded(pts, cam, centre[:, None], h[:, None], r[:, None])
    assert 0.05 < direct.double().mean() < 0.95
    assert torch.equal(direct, ours)
    sc, sr = disc_shadow(cam, centre, h, r)
    k = cam[:, 2] / (cam[:, 2] - h)
    assert torch.allclose(sr, r * k) and torch.allclose(sc, cam[:, :2] + (centre - cam[:, :2]) * k[:, None])


def test_several_discs_take_the_earliest_and_empty_gives_inf():
    p0 = torch.tensor([[-10.0, 0.0]], dtype=D)
    v = torch.tensor([[1.0, 0.0]], dtype=D)
    a = torch.zeros(1, 2, dtype=D)
    cam = torch.tensor([[0.0, 0.0, 10.0]], dtype=D)
    cv = torch.zeros(1, 3, dtype=D)
    centres = torch.tensor([[[5.0, 0.0], [-4.0, 0.0]]], dtype=D)
    hs = torch.tensor([[5.0, 5.0]], dtype=D)
    rs = torch.tensor([[1.0, 1.0]], dtype=D)
    # shadows: centre 2*O, radius 2 -> entries at x = 8 (t = 18) and x = -10 (already touching: t = 0+)
    per = time_to_occlusion(p0, v, a, cam, cv, centres, hs, rs, horizon=30, reduce=False)
    assert torch.allclose(per, torch.tensor([[18.0, 0.0]], dtype=D), atol=1e-9)
    empty = time_to_occlusion(p0.expand(4, 2), v, a, cam, cv, torch.zeros(4, 0, 2, dtype=D),
                              torch.zeros(4, 0, dtype=D), torch.zeros(4, 0, dtype=D))
    assert empty.shape == (4,) and torch.isinf(empty).all()
    assert is_occluded(p0.expand(4, 2), cam, torch.zeros(4, 0, 2, dtype=D), torch.zeros(4, 0, dtype=D),
                       torch.zeros(4, 0, dtype=D)).shape == (4,)


def test_edge_cases():
    cam = torch.tensor([[0.0, 0.0, 10.0]], dtype=D)
    cv = torch.zeros(1, 3, dtype=D)
    disc = (torch.tensor([[[1.0, 1.0]]], dtype=D), torch.tensor([[4.0]], dtype=D), torch.tensor([[1.0]], dtype=D))
    z2 = torch.zeros(1, 2, dtype=D)
    # under the occluder at t = 0
    under = torch.tensor([[1.0, 1.0]], dtype=D)
    assert time_to_occlusion(under, torch.tensor([[3.0, 0.0]], dtype=D), z2, cam, cv, *disc).item() == 0.0
    # at rest outside
    assert math.isinf(time_to_occlusion(torch.tensor([[8.0, 8.0]], dtype=D), z2, z2, cam, cv, *disc).item())
    # camera at/below the occluder
    with pytest.raises(ValueError, match="camera below an occluder"):
        time_to_occlusion(under, z2, z2, torch.tensor([[0.0, 0.0, 4.0]], dtype=D), cv, *disc)
    with pytest.raises(ValueError, match="camera below an occluder"):
        disc_shadow(torch.tensor([0.0, 0.0, 3.0]), torch.zeros(2), torch.tensor(5.0), torch.tensor(1.0))
    with pytest.raises(ValueError, match="constant altitude"):
        time_to_occlusion(under, z2, z2, cam, torch.tensor([[0.0, 0.0, 1.0]], dtype=D), *disc)


def test_shadow_moves_opposite_to_the_uav():
    # static target at the origin, disc at the origin h = 5, camera at height 10 moving +x at 1 m/s:
    # shadow centre = -1 * C_x(t), radius 2: the target (at x = 0) is inside until |C_x| = 2 -> it is
    # occluded now; start the camera at x = -5: shadow centre at +5, moves -x at 1 m/s, entry at t = 3
    t = time_to_occlusion(torch.zeros(1, 2, dtype=D), torch.zeros(1, 2, dtype=D), torch.zeros(1, 2, dtype=D),
                          torch.tensor([[-5.0, 0.0, 10.0]], dtype=D), torch.tensor([[1.0, 0.0, 0.0]], dtype=D),
                          torch.zeros(1, 1, 2, dtype=D), torch.tensor([[5.0]], dtype=D), torch.tensor([[1.0]], dtype=D))
    assert abs(t.item() - 3.0) < 1e-9


def test_thesis_case1_agrees_where_its_assumptions_hold_and_not_elsewhere():
    g = torch.Generator().manual_seed(11)
    n = 500
    cam = torch.cat([torch.rand(n, 2, generator=g, dtype=D) * 4 - 2, 8 + 4 * torch.rand(n, 1, generator=g, dtype=D)], -1)
    h = 1 + 3 * torch.rand(n, generator=g, dtype=D)
    r = 0.5 + torch.rand(n, generator=g, dtype=D)
    centre = torch.rand(n, 2, generator=g, dtype=D) * 4 - 2
    s, _ = disc_shadow(cam, centre, h, r)
    ang = torch.rand(n, generator=g, dtype=D) * 2 * math.pi
    dirn = torch.stack([ang.cos(), ang.sin()], -1)
    p0 = s + dirn * (6 + 4 * torch.rand(n, 1, generator=g, dtype=D))
    v = -dirn * (0.5 + 2 * torch.rand(n, 1, generator=g, dtype=D))  # heading straight at the shadow centre
    z = torch.zeros(n, 2, dtype=D)
    static = torch.zeros(n, 3, dtype=D)
    exact = time_to_occlusion(p0, v, z, cam, static, centre[:, None], h[:, None], r[:, None], horizon=100)
    # the thesis's border point: towards the target as seen from the occluder; radial motion through the
    # shadow centre with a static camera -> its single shadow point L is the true entry point
    border = (p0 - s) / (p0 - s).norm(dim=-1, keepdim=True)
    thesis = thesis_time_to_occlusion_linear(p0, v, cam, centre, h, r, border_dir=border)
    assert torch.allclose(thesis, exact, atol=1e-9)
    # default border direction (O -> target, not S -> target) is exact when the camera is over the disc
    cam_over = torch.cat([centre, cam[:, 2:]], -1)
    s2, _ = disc_shadow(cam_over, centre, h, r)
    p2 = s2 + dirn * 8
    ex2 = time_to_occlusion(p2, v, z, cam_over, static, centre[:, None], h[:, None], r[:, None], horizon=100)
    assert torch.allclose(thesis_time_to_occlusion_linear(p2, v, cam_over, centre, h, r), ex2, atol=1e-9)

    one = lambda *x: torch.tensor([x], dtype=D)  # noqa: E731
    cam1, c1, h1, r1 = one(0.0, 0.0, 10.0), one(0.0, 0.0), torch.tensor([5.0], dtype=D), torch.tensor([1.0], dtype=D)
    # shadow: centre 0, radius 2. (1) a target passing beside the shadow is never occluded, the thesis says 4 s
    p, vv = one(6.0, 0.0), one(0.0, 1.0)
    assert math.isinf(time_to_occlusion(p, vv, one(0.0, 0.0), cam1, one(0.0, 0.0, 0.0), c1[:, None], h1[:, None], r1[:, None]).item())
    assert abs(thesis_time_to_occlusion_linear(p, vv, cam1, c1, h1, r1).item() - 4.0) < 1e-9
    # (2) moving away: exact inf, thesis 4 s again (speed only, not velocity)
    assert abs(thesis_time_to_occlusion_linear(p, one(1.0, 0.0), cam1, c1, h1, r1).item() - 4.0) < 1e-9
    # (3) a moving UAV: camera at -1 m/s in x drags the shadow at +1 m/s towards the target: 2 s, not 4 s
    ex = time_to_occlusion(p, one(-1.0, 0.0), one(0.0, 0.0), cam1, one(-1.0, 0.0, 0.0), c1[:, None], h1[:, None], r1[:, None])
    assert abs(ex.item() - 2.0) < 1e-9
    assert abs(thesis_time_to_occlusion_linear(p, one(-1.0, 0.0), cam1, c1, h1, r1).item() - 4.0) < 1e-9
    # (4) the literal eq. 3.2c point (x - r, y - r) is r*sqrt(2) off the centre: L at (-2, -2), 8.25 m away
    lit = thesis_time_to_occlusion_linear(p, one(-1.0, 0.0), cam1, c1, h1, r1, border_dir=(-1.0, -1.0))
    assert abs(lit.item() - math.hypot(8.0, 2.0)) < 1e-9


def random_rotation(seed):
    q, _ = torch.linalg.qr(torch.randn(3, 3, generator=torch.Generator().manual_seed(seed), dtype=D))
    return q


def test_thesis_case2_agrees_where_its_assumptions_hold():
    g = torch.Generator().manual_seed(21)
    n = 600
    u = lambda *shape: torch.rand(*shape, generator=g, dtype=D)  # noqa: E731
    cam = torch.cat([u(n, 2) * 4 - 2, 8 + 4 * u(n, 1)], -1)
    h, r, centre = 1 + 3 * u(n), 0.5 + u(n), u(n, 2) * 4 - 2
    s, big_r = disc_shadow(cam, centre, h, r)
    ang = u(n) * 2 * math.pi
    dirn = torch.stack([ang.cos(), ang.sin()], -1)
    p0 = s + dirn * (6 + 4 * u(n, 1))
    # head-on through the shadow centre, acceleration along the same line (either sign: some stop short)
    v = -dirn * (0.5 + 2 * u(n, 1))
    a = dirn * (u(n, 1) * 3 - 2)
    static = torch.zeros(n, 3, dtype=D)
    exact = time_to_occlusion(p0, v, a, cam, static, centre[:, None], h[:, None], r[:, None], horizon=1e3)
    thesis = thesis_time_to_occlusion_accel(p0, v, a, cam, centre, h, r)
    assert thesis.shape == (n,)
    fin = torch.isfinite(exact)
    assert 0.2 < fin.double().mean() < 0.9  # both outcomes exercised
    assert torch.equal(fin, torch.isfinite(thesis))
    assert torch.allclose(thesis[fin], exact[fin], rtol=0, atol=1e-9)
    # the camera orientation cancels (L = C + lambda (Occ - C) whatever R_WC): a random R_WC, same values
    tilted = thesis_time_to_occlusion_accel(p0, v, a, cam, centre, h, r, rot_wc=random_rotation(3))
    assert torch.equal(torch.isfinite(tilted), fin) and torch.allclose(tilted[fin], exact[fin], rtol=0, atol=1e-9)
    # a = 0: the linear root, Case 1's ||M - L|| / ||v|| for this head-on motion
    z = torch.zeros(n, 2, dtype=D)
    lin = thesis_time_to_occlusion_accel(p0, v, z, cam, centre, h, r)
    border = (p0 - s) / (p0 - s).norm(dim=-1, keepdim=True)
    case1 = thesis_time_to_occlusion_linear(p0, v, cam, centre, h, r, border_dir=border)
    assert torch.allclose(lin, case1, rtol=0, atol=1e-9)
    assert torch.allclose(lin * v.norm(dim=-1), (p0 - s).norm(dim=-1) - big_r, rtol=0, atol=1e-9)

    one = lambda *x: torch.tensor([x], dtype=D)  # noqa: E731
    cam1, c1, h1, r1 = one(0.0, 0.0, 10.0), one(0.0, 0.0), torch.tensor([5.0], dtype=D), torch.tensor([1.0], dtype=D)
    th = lambda p, vv, aa, **kw: thesis_time_to_occlusion_accel(p, vv, aa, cam1, c1, h1, r1, **kw).item()  # noqa: E731
    ex = lambda p, vv, aa: time_to_occlusion(  # noqa: E731
        p, vv, aa, cam1, one(0.0, 0.0, 0.0), c1[:, None], h1[:, None], r1[:, None], horizon=50).item()
    # shadow: centre 0, radius 2. Moving away, decelerated back: x = 6 + t - t^2/2 = 2 at t = 4 (other root -2)
    assert abs(th(one(6.0, 0.0), one(1.0, 0.0), one(-1.0, 0.0)) - 4.0) < 1e-12
    assert abs(ex(one(6.0, 0.0), one(1.0, 0.0), one(-1.0, 0.0)) - 4.0) < 1e-9
    # two positive roots (x = 6 - 3t + t^2/2 = 2 at t = 2 and 4): the smaller one
    assert abs(th(one(6.0, 0.0), one(-3.0, 0.0), one(1.0, 0.0)) - 2.0) < 1e-12
    assert abs(ex(one(6.0, 0.0), one(-3.0, 0.0), one(1.0, 0.0)) - 2.0) < 1e-9
    # stops short (x = 6 - t + t^2 / 2 >= 5.5) and moving away: inf, as the exact one
    assert math.isinf(th(one(6.0, 0.0), one(-1.0, 0.0), one(1.0, 0.0)))
    assert math.isinf(th(one(6.0, 0.0), one(1.0, 0.0), one(0.0, 0.0)))
    # already in the shadow: 0
    assert th(one(1.0, 0.5), one(5.0, 0.0), one(1.0, 1.0)) == 0.0
    # a border line parallel to x (x + a y + b = 0 cannot write it): y = 6 - t^2/4 = 2 at t = 4
    assert abs(th(one(0.0, 6.0), one(0.0, 0.0), one(0.0, -0.5), border_dir=(0.0, 1.0)) - 4.0) < 1e-12
    # batched, broadcasting: [5, 1] targets x [1, 3] discs
    p5 = torch.stack([torch.linspace(4, 8, 5, dtype=D), torch.zeros(5, dtype=D)], -1)[:, None]
    out = thesis_time_to_occlusion_accel(p5, one(-1.0, 0.0), one(0.0, 0.0), cam1, c1.expand(3, 2),
                                         torch.tensor([5.0, 5.0, 5.0], dtype=D), torch.tensor([1.0, 0.5, 0.25], dtype=D))
    assert out.shape == (5, 3)
    assert torch.allclose(out, p5[..., 0] - 2 * torch.tensor([1.0, 0.5, 0.25], dtype=D), rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match="camera below an occluder"):
        thesis_time_to_occlusion_accel(one(6.0, 0.0), one(-1.0, 0.0), one(0.0, 0.0), one(0.0, 0.0, 4.0), c1, h1, r1)


def test_thesis_case2_is_the_first_crossing_of_the_tangent_line():
    # any motion, static camera, any R_WC: t is the first root of (M(t) - S).u = R (default u: S -> target),
    # i.e. the crossing of the tangent to the shadow disc at its point nearest the target
    p0, v, a, cam, _, centre, h, r = random_configs(2000, 4, True, False)
    t = thesis_time_to_occlusion_accel(p0, v, a, cam, centre, h, r, rot_wc=random_rotation(5))
    s, big_r = disc_shadow(cam, centre, h, r)
    uu = (p0 - s) / (p0 - s).norm(dim=-1, keepdim=True)
    dist = lambda tt: ((p0 + v * tt[:, None] + 0.5 * a * tt[:, None] ** 2 - s) * uu).sum(-1) - big_r  # noqa: E731
    outside = dist(torch.zeros(2000, dtype=D)) > 0
    assert torch.equal(t == 0, ~outside)
    fin = torch.isfinite(t) & outside
    assert 0.5 < fin.double().mean() < 0.99
    assert dist(t)[fin].abs().max() < 1e-9
    for frac in torch.linspace(0.0, 0.999, 40, dtype=D):  # free side before it
        assert (dist(t * frac)[fin] > 0).all()
    # never crossing: the quadratic (A/2) t^2 + B t + c keeps c's sign for all t > 0
    never = torch.isinf(t)
    assert never.any()
    for tt in (0.5, 2.0, 10.0, 100.0, 1e4):
        assert (dist(torch.full((2000,), tt, dtype=D))[never] > 0).all()


def test_thesis_case2_disagrees_where_its_assumptions_fail():
    # (0) statistically: static camera, any motion. The disc lies inside the line's shadow half-plane, so
    # the line is crossed no later than the disc is entered; strictly earlier for oblique entries (the
    # line vs disc curvature) and finite for targets passing beside the disc (exact inf)
    cfg = random_configs(3000, 6, True, False)
    p0, v, a, cam, cam_v, centre, h, r = cfg
    exact = time_to_occlusion(p0, v, a, cam, cam_v, centre[:, None], h[:, None], r[:, None], horizon=1e3)
    thesis = thesis_time_to_occlusion_accel(p0, v, a, cam, centre, h, r)
    assert (thesis <= exact + 1e-9).all()
    both = torch.isfinite(exact) & (exact > 0)
    assert ((thesis < exact - 1e-3) & both).double().sum() > 0.5 * both.double().sum()
    beside = torch.isfinite(thesis) & torch.isinf(exact)
    assert beside.double().mean() > 0.05

    one = lambda *x: torch.tensor([x], dtype=D)  # noqa: E731
    z = one(0.0, 0.0)
    cam1, c1, h1, r1 = one(0.0, 0.0, 10.0), one(0.0, 0.0), torch.tensor([5.0], dtype=D), torch.tensor([1.0], dtype=D)
    th = lambda p, vv, aa, **kw: thesis_time_to_occlusion_accel(p, vv, aa, cam1, c1, h1, r1, **kw).item()  # noqa: E731
    ex = lambda p, vv, aa, cv=one(0.0, 0.0, 0.0): time_to_occlusion(  # noqa: E731
        p, vv, aa, cam1, cv, c1[:, None], h1[:, None], r1[:, None], horizon=50).item()
    # shadow: centre 0, radius 2.
    # (1) passing beside (|y| = 3 > 2): never occluded, but the tangent at 2 (6, 3) / sqrt(45) is crossed
    assert math.isinf(ex(one(6.0, 3.0), one(-1.0, 0.0), z))
    assert abs(th(one(6.0, 3.0), one(-1.0, 0.0), z) - (7.5 - math.sqrt(45) / 3)) < 1e-12
    assert math.isinf(ex(one(6.0, 3.0), z, one(-1.0, 0.0)))
    assert abs(th(one(6.0, 3.0), z, one(-1.0, 0.0)) - math.sqrt((45 - 2 * math.sqrt(45)) / 3)) < 1e-12
    # (2) curvature: y = 1, heading -x: the disc is entered at x = sqrt(3), the line x = 2 at t = 4, the
    # default tangent (at 2 (6, 1) / sqrt(37)) at (37 - 2 sqrt(37)) / 6
    assert abs(ex(one(6.0, 1.0), one(-1.0, 0.0), z) - (6 - math.sqrt(3))) < 1e-9
    assert abs(th(one(6.0, 1.0), one(-1.0, 0.0), z, border_dir=(1.0, 0.0)) - 4.0) < 1e-12
    assert abs(th(one(6.0, 1.0), one(-1.0, 0.0), z) - (37 - 2 * math.sqrt(37)) / 6) < 1e-12
    # the literal eq. 3.14 point Occ_1 = (x_Occ - r, y_Occ - r): border_dir (-1, 0), the edge x = -r, shadow x = -2
    assert abs(th(one(-6.0, 0.5), one(1.0, 0.0), z, border_dir=(-1.0, 0.0)) - 4.0) < 1e-12
    assert abs(ex(one(-6.0, 0.5), one(1.0, 0.0), z) - (6 - math.sqrt(3.75))) < 1e-9
    # (3) a moving UAV: head-on, x = 6 - t^2/4; static camera: 4 s for both; camera at -1 m/s in x drags
    # the shadow at +1 m/s: 6 - t^2/4 = 2 + t at t = -2 + sqrt(20); the thesis still says 4 s
    acc = one(-0.5, 0.0)
    assert abs(ex(one(6.0, 0.0), z, acc) - 4.0) < 1e-9
    assert abs(th(one(6.0, 0.0), z, acc) - 4.0) < 1e-12
    assert abs(ex(one(6.0, 0.0), z, acc, one(-1.0, 0.0, 0.0)) - (math.sqrt(20) - 2)) < 1e-9

def brute_exit(p0, v, a, cam, cam_v, camera):
    k, rot = camera.intrinsics().to(D), camera.rotation().to(D)
    n = p0.shape[0]
    first = torch.full((n,), math.inf, dtype=D)
    steps = int(round(HORIZON / DT))
    for start in range(0, steps + 1, 500):
        t = torch.arange(start, min(start + 500, steps + 1), dtype=D)[:, None, None] * DT
        p = p0 + v * t + 0.5 * a * t**2
        pts = torch.cat([p, torch.zeros_like(p[..., :1])], -1).unsqueeze(-2)  # [T, n, 1, 3]
        uv, _ = project(pts, cam + cam_v * t, rot, k)
        uv = uv[..., 0, :]
        out = (uv[..., 0] < 0) | (uv[..., 0] > camera.width) | (uv[..., 1] < 0) | (uv[..., 1] > camera.height)
        idx = out.int().argmax(0).to(D)
        first = torch.where(torch.isinf(first) & out.any(0), (start + idx) * DT, first)
    return first


@pytest.mark.parametrize("accel", [False, True])
def test_time_to_exit_fov_matches_projection(accel):
    camera = Camera(width=640, height=480, hfov_deg=70.0, cx=300.0, cy=250.0)
    g = torch.Generator().manual_seed(5 + accel)
    n = 2000
    cam = torch.cat([torch.zeros(n, 2, dtype=D), 5 + 5 * torch.rand(n, 1, generator=g, dtype=D)], -1)
    p0 = (torch.rand(n, 2, generator=g, dtype=D) * 2 - 1) * cam[:, 2:] * 0.6
    v = torch.rand(n, 2, generator=g, dtype=D) * 6 - 3
    a = torch.rand(n, 2, generator=g, dtype=D) * 4 - 2 if accel else torch.zeros(n, 2, dtype=D)
    cam_v = torch.cat([torch.rand(n, 2, generator=g, dtype=D) * 2 - 1, torch.zeros(n, 1, dtype=D)], -1)
    exact = time_to_exit_fov(p0, v, a, cam, cam_v, camera, horizon=HORIZON)
    brute = brute_exit(p0, v, a, cam, cam_v, camera)
    finite = torch.isfinite(brute)
    assert 0.3 < finite.double().mean() < 0.99
    ok = (exact <= brute + 1e-9) & (exact > brute - DT - 1e-9)
    assert ok[finite].all()
    assert (torch.isinf(exact) | (exact > HORIZON - DT))[~finite].all()
    with pytest.raises(ValueError, match="zero mounting angles"):
        time_to_exit_fov(p0, v, a, cam, cam_v, Camera(pitch_deg=10.0))


def test_depth_from_box_height_and_ground_point():
    camera = Camera(width=640, height=480, hfov_deg=80.0)
    k, rot = camera.intrinsics().to(D), camera.rotation().to(D)
    g = torch.Generator().manual_seed(9)
    n = 1000
    cam = torch.cat([torch.rand(n, 2, generator=g, dtype=D) * 4 - 2, 8 + 12 * torch.rand(n, 1, generator=g, dtype=D)], -1)
    centre = cam[:, :2] + torch.rand(n, 2, generator=g, dtype=D) * 4 - 2
    size = 1 + 3 * torch.rand(n, 2, generator=g, dtype=D)  # length along x, width along y (heading 0)
    corners = footprint_corners(centre, size, torch.zeros(n, dtype=D))
    uv, depth = project(corners, cam, rot, k)
    boxes, _, _ = project_boxes(uv.unsqueeze(1), (depth > 0).unsqueeze(1), camera.width, camera.height)
    boxes = boxes[:, 0]
    ph = boxes[:, 3] - boxes[:, 1]
    # the box's vertical extent is the target's extent along world y (perpendicular to the optical axis)
    d = depth_from_box_height(ph, size[:, 1], camera.focal_y)
    assert torch.allclose(d, cam[:, 2], rtol=1e-6)  # intrinsics are float32
    gp = ground_point_from_box(boxes, cam, camera)
    assert torch.allclose(gp[:, :2], centre, atol=1e-6) and torch.allclose(gp[:, 2], torch.zeros(n, dtype=D), atol=1e-9)
    # rotated footprints: the box centre is still the image of the footprint centre
    corners_r = footprint_corners(centre, size, torch.rand(n, generator=g, dtype=D) * 6.3)
    uv_r, dep_r = project(corners_r, cam, rot, k)
    boxes_r = project_boxes(uv_r.unsqueeze(1), (dep_r > 0).unsqueeze(1), 640, 480)[0][:, 0]
    assert torch.allclose(ground_point_from_box(boxes_r, cam, camera)[:, :2], centre, atol=1e-6)
    # box noise of sigma px on each edge: relative depth error ~ sigma*sqrt(2)/P, bounded by 6 sigma/P
    sigma = 1.0
    noisy = boxes + sigma * torch.randn(n, 4, generator=g, dtype=D)
    pn = noisy[:, 3] - noisy[:, 1]
    rel = (depth_from_box_height(pn, size[:, 1], camera.focal_y) - cam[:, 2]).abs() / cam[:, 2]
    assert (rel <= 6 * sigma / (ph - 6 * sigma)).all()
    assert rel.median() < 0.05
    gn = ground_point_from_box(noisy, cam, camera)
    # ground error ~ sigma px * z / f
    assert ((gn[:, :2] - centre).norm(dim=-1) <= 6 * sigma * cam[:, 2] / camera.focal_x).all()
    with pytest.raises(ValueError, match="anchor"):
        ground_point_from_box(boxes, cam, camera, anchor="top")
