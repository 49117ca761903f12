"""RenderTransform on frames of the real UAVTrackingEnv: geometry of the drawn footprints, visible fraction,
occlusion order, appearance (flat background, noise level) and seeded reproducibility."""

import pytest
import torch
from torchrl.envs import Compose, TransformedEnv
from torchrl.envs.utils import check_env_specs

from tracking_rl.geometry.camera import backproject_to_ground, footprint_corners, project
from envs.uav_env import UAVTrackingEnv
from tracking_rl.transforms.render import RenderTransform, polygon_area


def make_env(num_envs=4, targets=3, seed=0, **render_kw):
    base = UAVTrackingEnv({"num_envs": num_envs, "targets": {"num": targets}}, seed=seed)
    return base, TransformedEnv(base, Compose(RenderTransform.from_env(base, **render_kw)))


def place(base, uv, altitude=10.0, heading=0.0):
    """Put target 0 at the world origin, heading ``heading``, seen at pixel ``uv`` from ``altitude``; return the obs."""
    w = base.world
    probe = torch.tensor([[0.0, 0.0, altitude]])
    ground = backproject_to_ground(torch.tensor([uv], dtype=torch.float32), probe, w.R, w.K)
    w.tgt_pos[:, 0] = 0.0
    w.tgt_heading[:, 0] = heading
    w.tgt_size[:, 0] = torch.tensor([4.0, 2.0])
    w.uav_pos[:] = torch.tensor([-ground[0, 0], -ground[0, 1], altitude])
    return base._observe()


def analytic_area(base, td):
    w = base.world
    corners = footprint_corners(td["targets", "position"], td["targets", "size"], td["targets", "heading"])
    b, t = corners.shape[:2]
    uv, _ = project(corners.reshape(b, t * 4, 3), td["uav", "position"], w.R, w.K)
    return polygon_area(uv.reshape(b, t, 4, 2))


def test_outputs_shapes_dtypes():
    base, env = make_env()
    td = env.reset()
    assert td["pixels"].shape == (4, 3, 480, 640) and td["pixels"].dtype == torch.uint8
    imap = td["truth", "instance_map"]
    assert imap.shape == (4, 480, 640) and imap.dtype == torch.uint8 and int(imap.max()) <= 3
    vis = td["truth", "visible"]
    assert vis.shape == (4, 3) and ((vis >= 0) & (vis <= 1)).all()


def test_pixel_count_matches_analytic_area():
    base, env = make_env(targets=1, noise_std=0.0)
    td = env.reset()
    area = analytic_area(base, td)[:, 0]
    count = (td["truth", "instance_map"] == 1).flatten(1).sum(-1).float()
    full = base._observe()["truth", "visible"][:, 0] > 0.999
    assert full.sum() >= 2, "the seed should give fully visible targets"
    rel = (count[full] - area[full]).abs() / area[full]
    assert (rel < 0.02).all(), rel
    vis = td["truth", "visible"][:, 0][full]  # the pixel-based fraction of a fully visible target
    assert torch.allclose(vis, torch.ones_like(vis), atol=0.02), vis


def test_target_at_image_centre_owns_centre_pixels():
    base, env = make_env(targets=1, noise_std=0.0, target_texture=False)
    env.reset()
    td = place(base, (320.0, 240.0))
    out = env.transform[0].forward(td)
    imap = out["truth", "instance_map"]
    assert (imap[:, 236:244, 316:324] == 1).all()
    assert (imap[:, :20, :20] == 0).all()
    # the centre pixel has the target colour: saturation >= 0.6 by the renderer's mapping
    px = out["pixels"][:, :, 240, 320].float()
    sat = (px.amax(-1) - px.amin(-1)) / px.amax(-1)
    assert (sat > 0.55).all(), sat
    # 4 m x 2 m at 10 m with f = 320 px: 128 x 64 px
    count = (imap == 1).flatten(1).sum(-1).float()
    assert torch.allclose(count, torch.full_like(count, 128 * 64), rtol=0.02), count


def test_half_out_of_view_visible_half():
    base, env = make_env(targets=1, noise_std=0.0)
    env.reset()
    td = place(base, (0.0, 240.0))  # centre on the left image edge, length along the image's x axis
    out = env.transform[0].forward(td)
    vis = out["truth", "visible"][:, 0]
    assert torch.allclose(vis, torch.full_like(vis, 0.5), atol=0.02), vis
    td = place(base, (-400.0, 240.0))  # entirely out of view
    assert (env.transform[0].forward(td)["truth", "visible"][:, 0] == 0).all()


def test_later_target_occludes_earlier():
    base, env = make_env(targets=2, noise_std=0.0)
    env.reset()
    place(base, (320.0, 240.0))
    w = base.world
    w.tgt_pos[:, 1] = torch.tensor([1.0, 0.0])  # shifted by half the length: covers half of target 0
    w.tgt_heading[:, 1] = 0.0
    w.tgt_size[:, 1] = torch.tensor([4.0, 2.0])
    out = env.transform[0].forward(base._observe())
    vis = out["truth", "visible"]
    assert torch.allclose(vis[:, 0], torch.full_like(vis[:, 0], 0.25), atol=0.02), vis
    assert torch.allclose(vis[:, 1], torch.ones_like(vis[:, 1]), atol=0.02), vis
    imap = out["truth", "instance_map"]
    assert (imap[:, 240, 330] == 2).all() and (imap[:, 240, 270] == 1).all()


def test_flat_background_and_noise_level():
    base, env = make_env(targets=1, background="flat", brightness_jitter=0.0, noise_std=0.0)
    td = env.reset()
    bg = td["pixels"].permute(0, 2, 3, 1)[td["truth", "instance_map"] == 0]
    assert (bg == 128).all()
    noisy = RenderTransform.from_env(base, background="flat", brightness_jitter=0.0, noise_std=4.0)
    noisy.generator = torch.Generator().manual_seed(0)
    out = noisy.forward(base._observe())
    diff = out["pixels"].permute(0, 2, 3, 1)[out["truth", "instance_map"] == 0].float() - 128.0
    assert abs(diff.mean().item()) < 0.1 and abs(diff.std().item() - 4.0) < 0.2, (diff.mean(), diff.std())


def test_textured_backgrounds_differ_by_scene():
    base, env = make_env(num_envs=4, targets=1, noise_std=0.0)
    td = env.reset()
    px = td["pixels"].float()
    assert px.std(dim=(1, 2, 3)).min() > 5  # textured, not flat
    assert all((px[i] - px[j]).abs().mean() > 5 for i in range(4) for j in range(i))


def test_seeded_renders_repeat_and_seeds_differ():
    def run(seed):
        _, env = make_env(seed=seed)
        tds = [env.reset()]
        for _ in range(2):
            td = tds[-1].clone().set("action", torch.full((4, 3), 0.5))
            tds.append(env.step(td)["next"])
        return torch.stack([t["pixels"] for t in tds])

    a, b, c = run(0), run(0), run(1)
    assert torch.equal(a, b)
    assert (a.float() - c.float()).abs().mean() > 5


@pytest.mark.parametrize("num_envs", [1, 8])
def test_check_env_specs(num_envs):
    _, env = make_env(num_envs=num_envs)
    check_env_specs(env, seed=0)
