"""``camera.mount``: a gimbal-stabilised camera (the default) against one fixed to the airframe (``body``).

The body camera's rotation is ``R_WC = R_WB(att) @ R_BC`` (tracking_rl/geometry/camera.py). These tests check the
library against an independent construction: rotations built here from elementary matrices in float64 numpy (no
library rotation code), rays cast through pixels with ``K^-1`` only, lines of sight intersected by hand.
"""
import math

import numpy as np
import pytest
import torch

from envs.config import ConfigError, sim_config
from envs.uav_env import UAVTrackingEnv
from tracking_rl.core.schema import KalmanConfig
from tracking_rl.geometry.camera import (
    Camera,
    attitude_rotation,
    backproject_to_ground,
    camera_rotation,
    footprint_corners,
    project,
    rotation_xyz,
)
from tracking_rl.geometry.fov import time_to_exit_fov
from tracking_rl.geometry.time_to_occlusion import thesis_time_to_occlusion_accel, thesis_time_to_occlusion_linear
from tracking_rl.transforms.render import RenderTransform

D = torch.float64


# ---------------------------------------------------------------------------------------------- independent rotations
def rx(a):
    return np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])


def ry(a):
    return np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]])


def rz(a):
    return np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])


def r_wc_reference(att, mount_deg=(0.0, 0.0, 0.0)):
    """Body camera ``R_WC`` built independently: ``Rz(yaw) Ry(pitch) Rx(roll)`` of the attitude times the nadir
    mounting ``diag(1, -1, -1)`` turned by the mounting angles (camera.py's docstring)."""
    roll, pitch, yaw = (float(x) for x in att)
    mr, mp, my = (math.radians(x) for x in mount_deg)
    r_bc = np.diag([1.0, -1.0, -1.0]) @ rz(my) @ ry(mp) @ rx(mr)
    return rz(yaw) @ ry(pitch) @ rx(roll) @ r_bc


def k_matrix(cam: Camera) -> np.ndarray:
    cx, cy = cam.centre
    return np.array([[cam.focal_x, 0.0, cx], [0.0, cam.focal_y, cy], [0.0, 0.0, 1.0]])


def random_poses(n, seed, max_deg=35.0):
    g = torch.Generator().manual_seed(seed)
    att = (torch.rand(n, 3, generator=g, dtype=D) * 2 - 1) * math.radians(max_deg)
    att[:, 2] = (torch.rand(n, generator=g, dtype=D) * 2 - 1) * math.pi  # any heading
    pos = torch.cat([(torch.rand(n, 2, generator=g, dtype=D) * 2 - 1) * 50,
                     3 + 40 * torch.rand(n, 1, generator=g, dtype=D)], -1)
    return att, pos, g


# ---------------------------------------------------------------------------------------------- geometry
def test_attitude_rotation_is_the_euler_product_and_exactly_identity_at_zero():
    att, _, _ = random_poses(50, 0)
    ours = attitude_rotation(att)
    for i in range(50):
        ref = rz(float(att[i, 2])) @ ry(float(att[i, 1])) @ rx(float(att[i, 0]))
        assert np.allclose(ours[i].numpy(), ref, atol=1e-12)
        lib = rotation_xyz(*(float(a) for a in att[i])).double()  # the scalar form (float32)
        assert np.allclose(lib.numpy(), ref, atol=1e-6)
    assert torch.equal(attitude_rotation(torch.zeros(4, 3)), torch.eye(3).expand(4, 3, 3))


@pytest.mark.parametrize("mount_deg", [(0.0, 0.0, 0.0), (4.0, -20.0, 30.0)])
def test_body_projection_matches_a_brute_force_ray_cast(mount_deg):
    """Project ground points with the library (per-env R_WC from the attitude); cast the ray from the camera centre
    through the resulting pixel (K^-1 and the independent rotation only) and meet z = 0: the same world point.
    Behind-camera points: the library's depth is <= 0 exactly where the independent camera depth is, and the ray
    through their pixel points away from the ground (backproject_to_ground: NaN)."""
    cam = Camera(width=640, height=480, hfov_deg=80.0, roll_deg=mount_deg[0], pitch_deg=mount_deg[1],
                 yaw_deg=mount_deg[2], mount="body")
    n, m = 400, 16
    att, pos, g = random_poses(n, 1)
    ground = torch.cat([pos[:, None, :2] + (torch.rand(n, m, 2, generator=g, dtype=D) * 2 - 1) * 3 * pos[:, None, 2:],
                        torch.zeros(n, m, 1, dtype=D)], -1)  # [n, m, 3], in front of and behind the camera
    rot = camera_rotation("body", cam.rotation().double(), att)
    uv, depth = project(ground, pos, rot, cam.intrinsics().double())
    k_inv = np.linalg.inv(k_matrix(cam))
    front = behind = 0
    for i in range(n):
        r = r_wc_reference(att[i], mount_deg)
        assert np.allclose(rot[i].numpy(), r, atol=1e-6)  # Camera.rotation() is float32
        c = pos[i].numpy()
        z_ref = ((ground[i].numpy() - c) @ r)[:, 2]  # R^T (P - C), the camera depth
        assert np.allclose(depth[i].numpy(), z_ref, atol=1e-4)
        for j in range(m):
            ray = r @ (k_inv @ np.array([uv[i, j, 0].item(), uv[i, j, 1].item(), 1.0]))
            if z_ref[j] > 1e-6:
                front += 1
                assert ray[2] < 0  # a ground point in front of the camera: the ray goes down to it
                hit = c + (-c[2] / ray[2]) * ray
                assert np.allclose(hit, ground[i, j].numpy(), atol=1e-4)
            elif z_ref[j] < -1e-6:
                behind += 1
                assert ray[2] > 0  # the ray through its pixel points up: that pixel never sees it
    assert front > 1000 and behind > 100
    back = backproject_to_ground(uv, pos[:, None].expand(n, m, 3), rot[:, None], cam.intrinsics().double())
    ok = depth > 1e-6
    assert torch.allclose(back[ok], ground[ok], atol=1e-4)
    assert torch.isnan(back[depth < -1e-6]).all()


def in_image_reference(points, cam_pos, r, cam: Camera):
    """Pixel and in-image flag of world points ``[m, 3]`` by the independent rotation ``r`` (numpy, float64)."""
    p_c = (points - cam_pos) @ r
    uvw = p_c @ k_matrix(cam).T
    uv = uvw[:, :2] / uvw[:, 2:]
    inside = (p_c[:, 2] > 0) & (uv[:, 0] >= 0) & (uv[:, 0] < cam.width) & (uv[:, 1] >= 0) & (uv[:, 1] < cam.height)
    return uv, inside


def body_env(num_envs=64, seed=0, targets=1, **kw):
    cfg = {"num_envs": num_envs, "targets": {"num": targets, "speed": [0.5, 1.5]}, "camera": {"mount": "body"}}
    cfg.update(kw)
    return UAVTrackingEnv(cfg, seed=seed)


def tilt(env, seed, max_deg=25.0):
    """Random attitudes (the dynamics would write them) and the observation they give."""
    g = torch.Generator().manual_seed(seed)
    b = env.batch_size[0]
    att = (torch.rand(b, 3, generator=g) * 2 - 1) * math.radians(max_deg)
    att[:, 2] = (torch.rand(b, generator=g) * 2 - 1) * math.pi
    env.world.uav_att[:] = att
    return env._observe()


def test_truth_boxes_of_a_tilted_body_camera_are_the_projected_footprints():
    env = body_env(num_envs=32, targets=4)
    env.reset()
    td = tilt(env, 3)
    w = env.world
    corners = footprint_corners(w.tgt_pos, w.tgt_size, w.tgt_heading).double().numpy()  # [B, T, 4, 3]
    rot = env.rotation
    assert rot.shape == (32, 3, 3)
    checked = 0
    for b in range(32):
        r = r_wc_reference(w.uav_att[b].double())
        assert np.allclose(rot[b].double().numpy(), r, atol=1e-6)
        for t in range(4):
            uv, _ = in_image_reference(corners[b, t], w.uav_pos[b].double().numpy(), r, env.camera)
            p_c = (corners[b, t] - w.uav_pos[b].double().numpy()) @ r
            if (p_c[:, 2] <= 0).any():
                continue
            lo, hi = uv.min(0), uv.max(0)
            assert np.allclose(td["truth", "centre"][b, t].double().numpy(), (lo + hi) / 2, atol=2e-2)
            box = np.clip(np.concatenate([lo, hi]), 0, [640, 480, 640, 480])
            assert np.allclose(td["truth", "boxes"][b, t].double().numpy(), box, atol=2e-2)
            checked += 1
    assert checked > 100


def test_gimbal_and_body_are_bit_equal_at_zero_attitude():
    """Same seed, same actions: every output of the env, and the renderer's pixels and instance map, bit for bit."""
    outs = {}
    for mount in ("gimbal", "body"):
        env = UAVTrackingEnv({"num_envs": 6, "targets": {"num": 3}, "camera": {"mount": mount, "width": 128, "height": 96},
                              "occluders": {"num": 3, "radius": [1.0, 2.0], "height": [1.0, 2.5],
                                            "path_time": [2.0, 12.0], "lateral": 1.0}}, seed=5)
        render = RenderTransform.from_env(env)
        render.generator = torch.Generator().manual_seed(1)
        g = torch.Generator().manual_seed(2)
        td, frames = env.reset(), []
        for _ in range(12):
            frames.append(render.forward(td.clone()))
            td = env.step(td.set("action", torch.rand(6, 3, generator=g) * 2 - 1))["next"]
        frames.append(render.forward(td.clone()))
        outs[mount] = (frames, env.rotation)
    (fa, ra), (fb, rb) = outs["gimbal"], outs["body"]
    assert torch.equal(ra, rb)
    for a, b in zip(fa, fb):
        assert set(a.keys(True, True)) == set(b.keys(True, True))
        for key in a.keys(True, True):
            assert torch.equal(a[key], b[key]), key


@pytest.mark.parametrize("axis", ["pitch", "roll"])
def test_a_tilted_airframe_moves_the_target_in_the_image_as_derived(axis):
    """UAV right above the target (nadir camera). Pitch ``p`` (nose down): ``u = c_x + f tan p``, ``v`` unchanged;
    roll ``r`` (right side down): ``v = c_y + f tan r`` (camera.py's docstring). A gimbal ignores the attitude."""
    angle = math.radians(12.0)
    for mount in ("body", "gimbal"):
        env = UAVTrackingEnv({"num_envs": 2, "targets": {"num": 1}, "camera": {"mount": mount}}, seed=0)
        env.reset()
        w = env.world
        w.uav_pos[:] = torch.tensor([w.tgt_pos[0, 0, 0], w.tgt_pos[0, 0, 1], 10.0])
        w.tgt_pos[1] = w.tgt_pos[0]
        w.tgt_size[:] = 1e-3  # a point: its box centre is its image
        w.uav_att[0] = torch.tensor([angle, 0.0, 0.0] if axis == "roll" else [0.0, angle, 0.0])
        w.uav_att[1] = -w.uav_att[0]
        centre = env._observe()["truth", "centre"][:, 0]
        f = env.camera.focal_x
        shift = f * math.tan(angle) if mount == "body" else 0.0
        i = 0 if axis == "pitch" else 1
        assert centre[0, i].item() == pytest.approx(env.camera.centre[i] + shift, abs=1e-2)
        assert centre[1, i].item() == pytest.approx(env.camera.centre[i] - shift, abs=1e-2)
        assert centre[:, 1 - i].tolist() == pytest.approx([env.camera.centre[1 - i]] * 2, abs=1e-2)


def test_yaw_turns_the_body_camera_image():
    """Yaw ``+90`` deg: the image right is world north; a target 5 m east of nadir moves from the image right to the
    image bottom (``p_C = R_WC0^T Rz(-90) (5, 0, -10) = (0, 5, 10)``)."""
    env = body_env(num_envs=1)
    env.reset()
    w = env.world
    w.uav_pos[:] = torch.tensor([w.tgt_pos[0, 0, 0] - 5.0, w.tgt_pos[0, 0, 1], 10.0])
    w.uav_att[0, 2] = math.pi / 2
    w.tgt_size[:] = 1e-3
    cx, cy = env.camera.centre
    centre = env._observe()["truth", "centre"][0, 0]
    assert centre.tolist() == pytest.approx([cx, cy + env.camera.focal_y * 0.5], abs=1e-2)


# ---------------------------------------------------------------------------------------------- renderer
def iou(a, b):
    lo, hi = np.maximum(a[:2], b[:2]), np.minimum(a[2:], b[2:])
    inter = np.prod(np.clip(hi - lo, 0, None))
    return inter / (np.prod(a[2:] - a[:2]) + np.prod(b[2:] - b[:2]) - inter)


def test_rendered_instance_map_of_a_tilted_body_camera_is_where_the_truth_box_says():
    """The renderer reads the attitude per frame (one renderer, the attitude changed between frames): the bounding
    box of target 0's pixels matches the oracle's truth box; a gimbal renderer of the same frame does not."""
    env = body_env(num_envs=16, targets=1)
    env.reset()
    render = RenderTransform.from_env(env, noise_std=0.0)
    cam = env.camera
    gimbal = RenderTransform(Camera(width=cam.width, height=cam.height), env.mount_rotation, env.intrinsics, noise_std=0.0)
    ious, gimbal_ious = [], []
    for frame in range(3):
        td = tilt(env, 10 + frame, max_deg=20.0)
        inst = render.forward(td.clone())["truth", "instance_map"].numpy()
        inst_g = gimbal.forward(td.clone())["truth", "instance_map"].numpy()
        for b in range(16):
            box = td["truth", "boxes"][b, 0].numpy()
            full = td["truth", "in_view"][b, 0].item() == 1.0 and (box[2:] - box[:2]).min() > 4
            if not full:
                continue
            for mask, out in ((inst[b] == 1, ious), (inst_g[b] == 1, gimbal_ious)):
                ys, xs = np.nonzero(mask)
                out.append(iou(np.array([xs.min(), ys.min(), xs.max() + 1, ys.max() + 1], float), box) if len(xs) else 0.0)
    assert len(ious) >= 20
    assert min(ious) > 0.85 and np.mean(ious) > 0.93
    assert np.mean(gimbal_ious) < 0.7  # the tilt does move the target: a renderer that ignored it would fail


# ---------------------------------------------------------------------------------------------- occlusion
OCC = {"num": 3, "radius": [0.8, 1.5], "height": [1.0, 2.5], "placement": "path", "path_time": [2.0, 13.0],
       "lateral": 1.0}


def brute_force_occluded_in_image(env, n=(40, 20)) -> torch.Tensor:
    """Occluded fraction of target 0 on a dense footprint grid, float64: a sample is hidden when its segment to the
    camera crosses a disc at the disc's height; the share among samples inside the image by the independent
    rotation (all samples when none is)."""
    w = env.world
    b = w.n
    gl = (np.arange(n[0]) + 0.5) / n[0] - 0.5
    gw = (np.arange(n[1]) + 0.5) / n[1] - 0.5
    out = np.zeros(b)
    for i in range(b):
        (ln, wd), h0 = w.tgt_size[i, 0].double().numpy(), float(w.tgt_heading[i, 0])
        lx, ly = np.meshgrid(gl * ln, gw * wd, indexing="ij")
        c, s = math.cos(h0), math.sin(h0)
        p = w.tgt_pos[i, 0].double().numpy() + np.stack([c * lx - s * ly, s * lx + c * ly], -1).reshape(-1, 2)
        cam = w.uav_pos[i].double().numpy()
        pts = np.concatenate([p, np.zeros((len(p), 1))], -1)
        _, inside = in_image_reference(pts, cam, r_wc_reference(w.uav_att[i].double()), env.camera)
        hidden = np.zeros(len(p), bool)
        for k in range(w.occ_height.shape[1]):
            h = float(w.occ_height[i, k])
            cross = p + (cam[:2] - p) * (h / cam[2])
            hidden |= ((cross - w.occ_centre[i, k].double().numpy()) ** 2).sum(-1) < float(w.occ_radius[i, k]) ** 2
        weight = inside if inside.any() else np.ones_like(inside)
        out[i] = (hidden & weight).sum() / weight.sum()
    return torch.from_numpy(out)


def test_occluded_fraction_of_a_tilted_body_camera_matches_a_sample_check():
    env = body_env(num_envs=64, occluders=dict(OCC), camera={"mount": "body", "width": 320, "height": 240})
    td = env.reset()
    exact, approx, partial = [], [], 0
    for step in range(41):
        if step % 4 == 0:
            td = tilt(env, 100 + step, max_deg=30.0)
            exact.append(brute_force_occluded_in_image(env))
            approx.append(td["truth", "occluded"][:, 0].double())
            partial += int(((td["truth", "in_view"][:, 0] > 0) & (td["truth", "in_view"][:, 0] < 1)).sum())
        td = env.step(td.set("action", torch.zeros(64, 3)))["next"]
    exact, approx = torch.cat(exact), torch.cat(approx)
    assert (exact > 0).double().mean() > 0.05 and partial > 10  # the scenes occlude, and the border cuts footprints
    assert (exact - approx).abs().mean() < 0.01 and (exact - approx).abs().max() < 0.15
    assert (approx[exact > 0.1] > 0).all() and (exact[approx > 0] > 0).all()


@pytest.mark.parametrize("accel", [False, True])
def test_time_to_exit_fov_of_a_tilted_camera_matches_projection(accel):
    """The tilted form (any R_WC, per element) against the first frame of a fine time scan where the projected
    target leaves the image or passes behind the camera; with the nadir R it is the rectangle's answer."""
    camera = Camera(width=640, height=480, hfov_deg=70.0, cx=300.0, cy=250.0)
    n, dt, horizon = 1500, 1e-3, 4.0
    att, _, g = random_poses(n, 7 + accel, max_deg=25.0)
    rot = camera_rotation("body", camera.rotation().double(), att)
    cam = torch.cat([torch.zeros(n, 2, dtype=D), 5 + 5 * torch.rand(n, 1, generator=g, dtype=D)], -1)
    centre = backproject_to_ground(torch.tensor([320.0, 240.0], dtype=D).expand(n, 2), cam, rot, camera.intrinsics().double())
    p0 = centre[:, :2] + (torch.rand(n, 2, generator=g, dtype=D) * 2 - 1) * cam[:, 2:] * 0.4
    v = torch.rand(n, 2, generator=g, dtype=D) * 6 - 3
    a = torch.rand(n, 2, generator=g, dtype=D) * 4 - 2 if accel else torch.zeros(n, 2, dtype=D)
    cam_v = torch.cat([torch.rand(n, 2, generator=g, dtype=D) * 2 - 1, torch.zeros(n, 1, dtype=D)], -1)
    exact = time_to_exit_fov(p0, v, a, cam, cam_v, camera, horizon=horizon, rot_wc=rot)
    t = torch.arange(round(horizon / dt) + 1, dtype=D)[:, None, None] * dt
    p = p0 + v * t + 0.5 * a * t**2
    pts = torch.cat([p, torch.zeros_like(p[..., :1])], -1).unsqueeze(-2)
    uv, z = project(pts, cam + cam_v * t, rot, camera.intrinsics().double())
    uv, z = uv[..., 0, :], z[..., 0]
    out = (z <= 0) | (uv[..., 0] < 0) | (uv[..., 0] > 640) | (uv[..., 1] < 0) | (uv[..., 1] > 480)
    brute = torch.where(out.any(0), out.int().argmax(0).to(D) * dt, torch.full((n,), math.inf, dtype=D))
    start = ~out[0]  # inside the image at t = 0 (the tilt distorts the footprint: some start outside)
    assert start.double().mean() > 0.7 and (exact[~start] == 0).all()
    finite = torch.isfinite(brute) & start
    assert 0.3 < finite.double().mean() < 0.98
    assert ((exact <= brute + 1e-9) & (exact > brute - dt - 1e-9))[finite].all()
    assert (torch.isinf(exact) | (exact > horizon - dt))[start & ~finite].all()
    nadir = time_to_exit_fov(p0, v, a, cam, cam_v, camera, horizon=horizon)
    tilted = time_to_exit_fov(p0, v, a, cam, cam_v, camera, horizon=horizon, rot_wc=camera.rotation().double())
    both = torch.isfinite(nadir)
    assert torch.equal(both, torch.isfinite(tilted)) and torch.allclose(nadir[both], tilted[both], atol=1e-9)


def test_thesis_formulas_take_one_rotation_per_element():
    """A ``[B, 1, 3, 3]`` rotation against a disc axis ``K``: the camera orientation cancels in eq. 3.5 / 3.10
    (test_occlusion_geometry.py), so per-element tilted rotations give the nadir values."""
    n, k = 64, 3
    att, pos, g = random_poses(n, 11)
    rot = camera_rotation("body", Camera().rotation().double(), att).unsqueeze(-3)  # [B, 1, 3, 3]
    p = pos[:, None, :2] + torch.rand(n, 1, 2, generator=g, dtype=D) * 4 - 2
    v, a = torch.rand(n, 1, 2, generator=g, dtype=D) * 2 - 1, torch.rand(n, 1, 2, generator=g, dtype=D) - 0.5
    centre = pos[:, None, :2] + torch.rand(n, k, 2, generator=g, dtype=D) * 10 - 5
    h, r = 0.5 + torch.rand(n, k, generator=g, dtype=D), 0.5 + torch.rand(n, k, generator=g, dtype=D)
    c = pos[:, None]
    for fn, args in ((thesis_time_to_occlusion_linear, (p, v, c)), (thesis_time_to_occlusion_accel, (p, v, a, c))):
        tilted, nadir = fn(*args, centre, h, r, rot_wc=rot), fn(*args, centre, h, r)
        assert tilted.shape == (n, k) and torch.allclose(tilted, nadir, rtol=1e-6, atol=1e-9)


# ---------------------------------------------------------------------------------------------- config, state
def test_an_unknown_mount_is_rejected_naming_the_key(compose):
    with pytest.raises(ConfigError, match=r"env\.camera\.mount: expected one of \('gimbal', 'body'\), got 'nonsense'"):
        sim_config({"camera": {"mount": "nonsense"}})
    with pytest.raises(ValueError, match=r"camera\.mount"):
        Camera(mount="Body")
    from tracking_rl.tasks import make_env

    with pytest.raises(ConfigError, match=r"env\.camera\.mount"):
        make_env(compose("env.camera.mount=nonsense"), num_envs=2)
    assert sim_config({}).camera.mount == "gimbal"
    assert compose("env.camera.mount=body").env.camera.mount == "body"


def test_attitude_is_checkpointed_reset_to_zero_and_old_states_load():
    env = body_env(num_envs=4)
    td = env.reset()
    env.world.uav_att[:] = 0.3
    state = env.sim_state()
    other = body_env(num_envs=4, seed=9)
    other.reset()
    other.load_sim_state(state)
    assert torch.equal(other.world.uav_att, torch.full((4, 3), 0.3))
    old = {k: v for k, v in state.items() if k != "uav_att"}  # a checkpoint from before the attitude
    other.load_sim_state(old)
    assert torch.equal(other.world.uav_att, torch.zeros(4, 3))
    env.world.uav_att[:] = 0.3
    env.reset(td.set("_reset", torch.tensor([[True], [False], [True], [False]])))
    assert env.world.uav_att[:, 0].tolist() == pytest.approx([0.0, 0.3, 0.0, 0.3])


def test_occlusion_chain_runs_with_a_tilted_body_camera(compose):
    """The occlusion task's chain (Kalman estimate from back-projected boxes, t_occ / t_exit / depth, image error)
    with a body camera: finite features, and a fully visible target's back-projected detection lands on it though
    the camera is tilted (a gimbal's rotation would put it about ``z tan(tilt)`` away)."""
    from tracking_rl.tasks import make_env
    from tracking_rl.transforms.target_estimate import TargetEstimateTransform

    env = make_env(compose("task=occlusion", "scene=occluders", "algo=td3", "env.camera.mount=body",
                           "perception.miss_prob=0", "perception.box_jitter=0", "perception.false_positives=0"),
                   num_envs=8)
    base = env.base_env
    att = torch.tensor([0.06, -0.05, 0.4])
    td = env.reset()
    for _ in range(5):
        base.world.uav_att[:] = att  # as a dynamics model would, before the step's observation
        td = env.step(td.set("action", torch.zeros(8, env.action_spec.shape[-1])))["next"]
    assert torch.isfinite(td["observation"]).all()
    truth = td["targets", "position"][:, 0]
    full = td["ibvs", "found"].squeeze(-1) & (td["truth", "in_view"][:, 0] == 1)
    assert full.sum() >= 2
    body_z, _, _ = TargetEstimateTransform(base.camera, 0.1, **vars(KalmanConfig())).measurement(td)
    gimbal_z, _, _ = TargetEstimateTransform(Camera(), 0.1, **vars(KalmanConfig())).measurement(td)
    assert ((body_z - truth).norm(dim=-1)[full] < 0.15).all()
    assert ((gimbal_z - truth).norm(dim=-1)[full] > 0.3).all()
