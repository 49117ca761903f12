"""Occluder discs in the simulator: placement, truth visibility, rendering, the oracle, config validation."""
import pytest
import torch

from envs.config import ConfigError, sim_config
from envs.uav_env import UAVTrackingEnv
from envs.world import World
from tracking_rl.transforms.oracle_detect import OracleDetectTransform
from tracking_rl.transforms.render import RenderTransform

from tests.test_oracle_detect import IDEAL

OCC = {"num": 3, "radius": [0.8, 1.5], "height": [1.0, 2.5], "placement": "path", "path_time": [2.0, 13.0],
       "lateral": 1.0}


def env_with(num_envs=64, occluders=OCC, seed=0, **kw):
    cfg = {"num_envs": num_envs, "occluders": dict(occluders), "targets": {"num": 1, "speed": [0.5, 1.5]}}
    cfg.update(kw)
    return UAVTrackingEnv(cfg, seed=seed)


def hover(env, td, steps):
    """Step with a zero velocity command (the targets drive under the discs)."""
    out = [td]
    for _ in range(steps):
        td = env.step(td.set("action", torch.zeros(env.batch_size[0], 3)))["next"]
        out.append(td)
    return out


def brute_force_occluded(world: World, n=(40, 20)) -> torch.Tensor:
    """Occluded fraction by direct line of sight on a dense grid: the segment from each ground point to the camera
    crosses the plane z = h at one point; the point is hidden if that point lies inside a disc (no shadow algebra)."""
    b, t = world.tgt_pos.shape[:2]
    gl = (torch.arange(n[0], dtype=torch.float64) + 0.5) / n[0] - 0.5
    gw = (torch.arange(n[1], dtype=torch.float64) + 0.5) / n[1] - 0.5
    size, pos = world.tgt_size.double(), world.tgt_pos.double()
    lx = (gl[:, None] * size[..., 0, None, None]).expand(b, t, *n).reshape(b, t, -1)
    ly = (gw[None, :] * size[..., 1, None, None]).expand(b, t, *n).reshape(b, t, -1)
    c, s = torch.cos(world.tgt_heading.double())[..., None], torch.sin(world.tgt_heading.double())[..., None]
    pts = pos[..., None, :] + torch.stack([c * lx - s * ly, s * lx + c * ly], -1)  # [B, T, G, 2]
    cam = world.uav_pos.double()[:, None, None, None, :]  # [B, 1, 1, 1, 3]
    h = world.occ_height.double()[:, None, None, :]  # [B, 1, 1, K]
    frac = h / cam[..., 2]
    cross = pts[..., None, :] + (cam[..., :2] - pts[..., None, :]) * frac[..., None]  # [B, T, G, K, 2]
    inside = ((cross - world.occ_centre.double()[:, None, None]) ** 2).sum(-1) < world.occ_radius.double()[:, None, None] ** 2
    return inside.any(-1).double().mean(-1)


def test_occluded_fraction_matches_a_dense_line_of_sight_check():
    env = env_with(num_envs=128)
    td = env.reset()
    exact, approx, full = [], [], []
    for k in range(81):
        if k % 4 == 0:
            exact.append(brute_force_occluded(env.world)[:, 0].float())
            approx.append(td["truth", "occluded"][:, 0])
            full.append(td["truth", "in_view"][:, 0] == 1)  # the brute force ignores the image border
        td = env.step(td.set("action", torch.zeros(128, 3)))["next"]
    exact, approx, full = torch.stack(exact), torch.stack(approx), torch.stack(full)
    exact, approx = exact[full], approx[full]
    assert (exact > 0).float().mean() > 0.05  # the scene does occlude
    # the 10 x 5 sample grid against a 40 x 20 one: within a few samples' worth
    assert (exact - approx).abs().mean() < 0.01 and (exact - approx).abs().max() < 0.1
    assert (approx[exact > 0.05] > 0).all()  # only slivers under one sample's area can be missed
    assert (exact[approx > 0] > 0).all()


def test_rendered_pixels_respect_the_discs():
    env = env_with(num_envs=48, camera={"width": 320, "height": 240})
    td = hover(env, env.reset(), 60)[-1]
    render = RenderTransform.from_env(env)
    render.generator = env.generator
    out = render.forward(td.clone())
    px, an = out["truth", "visible"][:, 0], td["truth", "visible"][:, 0]
    assert (td["truth", "occluded"][:, 0] > 0.2).sum() >= 5
    assert (px - an).abs().mean() < 0.03 and (px - an).abs().max() < 0.12  # pixels against the analytic fraction
    # no target pixel where a disc's centre projects (disc tops cover the ground under them)
    from tracking_rl.geometry.camera import project

    w = env.world
    top = torch.cat([w.occ_centre, w.occ_height.unsqueeze(-1)], -1)
    uv, _ = project(top, w.uav_pos, w.R, w.K)
    u, v = uv[..., 0].long(), uv[..., 1].long()
    ok = (u >= 0) & (u < 320) & (v >= 0) & (v < 240)
    imap = out["truth", "instance_map"]
    b = torch.arange(48)[:, None].expand_as(u)
    assert ok.sum() > 20 and (imap[b[ok], v[ok], u[ok]] == 0).all()


def test_no_occluders_changes_nothing():
    plain = UAVTrackingEnv({"num_envs": 16, "targets": {"num": 2}}, seed=3)
    empty = UAVTrackingEnv({"num_envs": 16, "targets": {"num": 2}, "occluders": {"num": 0}}, seed=3)
    with_discs = UAVTrackingEnv({"num_envs": 16, "targets": {"num": 2}, "occluders": OCC}, seed=3)
    a, b, c = plain.reset(), empty.reset(), with_discs.reset()
    assert (a["truth", "visible"] == a["truth", "in_view"]).all() and (a["truth", "occluded"] == 0).all()
    assert a["occluders", "centre"].shape == (16, 0, 2)
    for key in (("uav", "position"), ("targets", "position"), ("targets", "velocity"), ("truth", "boxes")):
        assert torch.equal(a[key], b[key]) and torch.equal(a[key], c[key])  # discs are drawn after everything else


def test_target_is_clear_at_reset_and_can_start_hidden_when_asked():
    env = env_with(num_envs=2048, occluders=dict(OCC, radius=[1.5, 3.0], placement="uniform", spread=4.0))
    td = env.reset()
    assert (td["truth", "occluded"][:, 0] == 0).all()
    raw = env_with(num_envs=2048, occluders=dict(OCC, radius=[1.5, 3.0], placement="uniform", spread=4.0,
                                                clear_at_reset=False))
    td = raw.reset()
    hidden = td["truth", "visible"][:, 0] < 0.3
    assert hidden.sum() > 20
    # defined behaviour: the oracle does not detect a hidden target, and the episode goes on
    det = OracleDetectTransform(640, 480, **dict(IDEAL, max_det=4))
    det.generator = raw.generator
    out = det.forward(td.clone())
    assert not out["detections", "valid"][hidden, 0].any()
    nxt = raw.step(td.set("action", torch.zeros(2048, 3)))["next"]
    assert not nxt["done"].any()


def test_oracle_partial_occlusion_modes():
    env = env_with(num_envs=4096)
    td = hover(env, env.reset(), 50)[-1]
    vis = td["truth", "visible"][:, 0]
    partial = (vis > 0.35) & (vis < 0.75)
    assert partial.sum() > 30
    thr = OracleDetectTransform(640, 480, **dict(IDEAL, max_det=2))
    prop = OracleDetectTransform(640, 480, **dict(IDEAL, max_det=2), partial="proportional")
    thr.generator = prop.generator = torch.Generator().manual_seed(0)
    a, b = thr.forward(td.clone()), prop.forward(td.clone())
    assert a["detections", "valid"][partial, 0].all()
    rate = b["detections", "valid"][partial, 0].float().mean()
    assert abs(rate - vis[partial].mean()) < 0.15  # missed with probability 1 - visible
    kept = partial & b["detections", "valid"][:, 0]
    assert (b["detections", "obj_prob"][kept, 0] <= vis[kept] + 1e-6).all()
    with pytest.raises(ValueError, match="perception.partial"):
        OracleDetectTransform(640, 480, **IDEAL, partial="sometimes")


@pytest.mark.parametrize("key, value, needle", [
    ("height", [2.0, 3.5], "below the lowest camera altitude"),
    ("radius", [0.0, 1.0], "occluders.radius"),
    ("placement", "grid", "occluders.placement"),
    ("num", -1, "occluders.num"),
])
def test_bad_occluder_config_names_the_key(key, value, needle):
    with pytest.raises(ConfigError, match=needle):
        sim_config({"occluders": dict(OCC, **{key: value}), "uav": {"z_min": 3.0}})


def test_camera_below_an_occluder_is_rejected_through_hydra(compose):
    from tracking_rl.tasks import make_env

    cfg = compose("task=occlusion", "scene=occluders", "env.uav.z_min=2.0", "env.uav.init_altitude=[8,12]")
    with pytest.raises(ConfigError, match=r"env\.occluders\.height.*z_min=2\.0"):
        make_env(cfg, num_envs=2)


def test_checkpoint_state_includes_the_discs():
    env = env_with(num_envs=4)
    env.reset()
    state = env.sim_state()
    other = env_with(num_envs=4, seed=9)
    other.reset()
    other.load_sim_state(state)
    assert torch.equal(other.world.occ_centre, env.world.occ_centre)
    assert torch.equal(other.world.occ_radius, env.world.occ_radius)


def test_classical_detector_sees_neither_a_hidden_target_nor_the_disc(compose):
    from tracking_rl.tasks import make_env

    cfg = compose("task=ibvs", "scene=occluders", "algo=td3", "perception=classical",
                  "scene.occluders.clear_at_reset=false", "scene.occluders.placement=uniform",
                  "scene.occluders.spread=1.0", "scene.occluders.radius=[2.5,3.0]")
    td = make_env(cfg, num_envs=64, seed=0).reset()
    hidden = td["truth", "visible"][:, 0] < 0.02  # the big discs sit right over the target
    assert hidden.sum() > 40
    # rendered pixels only: no box where the target is hidden, and the dark disc tops are not taken for targets
    assert td["detections", "valid"][hidden].sum(-1).float().mean() < 0.1
