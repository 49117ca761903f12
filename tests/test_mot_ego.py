"""The camera's ego-motion in the image-plane MOT scene (envs/mot_scene.py, ``scene.mot.ego``): the per-frame
world-to-image similarities ``SceneBatch.camera``, the boxes seen through them, and the camera path's statistics."""
import hashlib
import math

import numpy as np
import pytest
import torch

from envs.config import ConfigError
from envs.mot_scene import (
    MOTSceneConfig,
    apply_transform,
    box_visibility,
    invert_transform,
    preset,
    simulate_batch,
    transform_boxes,
)

SMALL = {"frames": 60, "num_targets": 6}
#: a strongly moving camera (drift, roll and zoom all on), to make every term show
EGO = {"translation_std": 3.0, "rotation_std": 0.01, "scale_std": 0.01, "correlation": 0.9}


def _hash(batch) -> str:
    h = hashlib.sha256()
    for t in (batch.boxes, batch.ids, batch.visibility, batch.occluders):
        h.update(t.numpy().tobytes())
    return h.hexdigest()


def _pose(camera: torch.Tensor, width: float, height: float) -> torch.Tensor:
    """``(d_x, d_y, theta, log s)`` ``[..., 4]`` of similarities ``x -> s R(theta) (x - c) + c + d``."""
    m, b = camera[..., :2], camera[..., 2]
    c = torch.tensor([width / 2, height / 2], dtype=torch.float64)
    d = b - c + (m @ c[:, None])[..., 0]
    theta = torch.atan2(m[..., 1, 0], m[..., 0, 0])
    return torch.cat([d, theta[..., None], torch.log(torch.hypot(m[..., 0, 0], m[..., 1, 0]))[..., None]], -1)


# --------------------------------------------------------------------------------------------- off: as before
#: sha256 of (boxes, ids, visibility, occluders) of 6 sequences of seed 3, computed at commit 4661b1f, before the
#: ego-motion existed
BEFORE = {"table4": "795e9523208c297b761dc94731e2af46012cbf905288fb82dbbaa82768e987bc",
          "crowd100": "a10737f90c3fcdabf952b82aed9450a0107b31201727c3c8d19646fe3ecfb6c2"}


@pytest.mark.parametrize("name", sorted(BEFORE))
def test_off_is_the_static_camera_bit_for_bit(name):
    batch = simulate_batch(preset(name), 6, seed=3)
    assert _hash(batch) == BEFORE[name]
    assert torch.equal(batch.camera, torch.eye(2, 3, dtype=torch.float64).expand(6, batch.boxes.shape[1], 2, 3))
    # a correlation alone (every std 0) moves nothing either
    assert _hash(simulate_batch(preset(name, ego={"correlation": 0.3}), 6, seed=3)) == BEFORE[name]


# --------------------------------------------------------------------------------------------- on: the geometry
def test_a_static_target_follows_the_camera_exactly():
    """Speed 0: a world box never moves, so its image centre is ``T_t`` of its frame-1 centre and its sides are
    ``s (|cos| w + |sin| h)``, ``s (|sin| w + |cos| h)`` (the bounding box of the rotated box)."""
    batch = simulate_batch({**SMALL, "speed_px": 0.0, "size_jitter": 0.3, "ego": EGO}, 4, seed=1)
    cam, boxes, ids = batch.camera, batch.boxes, batch.ids
    assert torch.equal(cam[:, 0], torch.eye(2, 3, dtype=torch.float64).expand(4, 2, 3))  # T_1 = I
    world_centre = (boxes[:, 0, :, :2] + boxes[:, 0, :, 2:]) / 2  # [B, S] (frame 1: the world)
    world_size = boxes[:, 0, :, 2:] - boxes[:, 0, :, :2]
    same = (ids == ids[:, :1]).cumprod(1).bool()  # [B, F, S]: the frame-1 target still holds the slot
    assert same[:, -1].float().mean() > 0.3 and same.float().mean() > 0.6  # most targets stay long enough
    centre = (boxes[..., :2] + boxes[..., 2:]) / 2
    expected = apply_transform(cam[:, :, None], world_centre[:, None])  # [B, F, S, 2]
    torch.testing.assert_close(centre[same], expected[same], rtol=0, atol=1e-9)
    pose = _pose(cam, 1280, 720)
    c, s = pose[..., 2].cos().abs()[..., None], pose[..., 2].sin().abs()[..., None]
    scale = pose[..., 3].exp()[..., None]
    w, h = world_size[:, None, :, 0], world_size[:, None, :, 1]
    size = boxes[..., 2:] - boxes[..., :2]
    torch.testing.assert_close(size[..., 0][same], (scale * (c * w + s * h))[same], rtol=0, atol=1e-9)
    torch.testing.assert_close(size[..., 1][same], (scale * (s * w + c * h))[same], rtol=0, atol=1e-9)
    assert pose[:, -1, :2].abs().max() > 20 and pose[:, -1, 2].abs().max() > 0.05  # it did move


def test_the_world_is_drawn_as_with_a_static_camera():
    """The camera's draws come last: a moving target's world track is the static camera's, seen through ``T_t``
    (every slot, up to the first frame its target leaves in either run)."""
    cfg = {**SMALL, "frames": 80}
    static, moving = simulate_batch(cfg, 5, seed=7), simulate_batch({**cfg, "ego": EGO}, 5, seed=7)
    assert torch.equal(static.occluders, moving.occluders)
    same = ((static.ids == static.ids[:, :1]) & (moving.ids == moving.ids[:, :1])).cumprod(1).bool()
    assert same.float().mean() > 0.3
    seen = transform_boxes(moving.camera, static.boxes)  # [B, F, S, 4]
    torch.testing.assert_close(moving.boxes[same], seen[same], rtol=0, atol=1e-9)
    assert (moving.boxes[same] - static.boxes[same]).abs().max() > 10


def test_entering_targets_enter_at_the_image_border():
    """A slot's new target appears with its image box reaching into the image by ``speed_px`` (as for a static
    camera), here seen through a moving one."""
    cfg = {**SMALL, "frames": 100, "speed_px": 10.0, "turn_std_deg": 0.0, "ego": EGO}
    batch = simulate_batch(cfg, 6, seed=2)
    new = torch.zeros_like(batch.ids, dtype=torch.bool)
    new[:, 1:] = batch.ids[:, 1:] != batch.ids[:, :-1]
    assert new.sum() > 10
    x1, y1, x2, y2 = batch.boxes[new].unbind(-1)
    reach = torch.stack([x2, y2, 1280 - x1, 720 - y1], -1)  # how far each side of the box is into the image
    inside = torch.stack([x1 >= 0, y1 >= 0, x2 <= 1280, y2 <= 720], -1)
    assert (~inside).any(-1).all()  # partly outside: it is entering
    np.testing.assert_allclose(reach.min(-1).values.numpy(), 10.0, atol=1e-6)


def test_visibility_maps_the_sample_points_through_the_camera():
    """A pure shift of the camera: the visible fraction of a world box is that of its shifted box under the shifted
    occluders with no transform; the identity transform is no transform."""
    boxes = torch.tensor([[[0.0, 0.0, 100.0, 100.0], [300.0, 200.0, 400.0, 260.0], [-50.0, 10.0, 50.0, 110.0]]],
                         dtype=torch.float64)
    occ = torch.tensor([[[320.0, 150.0, 360.0, 300.0]]], dtype=torch.float64)
    shift = torch.tensor([[[1.0, 0.0, 25.0], [0.0, 1.0, -40.0]]], dtype=torch.float64)
    d = torch.tensor([25.0, -40.0, 25.0, -40.0], dtype=torch.float64)
    got = box_visibility(boxes, occ, 640, 480, 8, shift)
    torch.testing.assert_close(got, box_visibility(boxes + d, occ + d, 640, 480, 8), rtol=0, atol=0)
    ident = torch.eye(2, 3, dtype=torch.float64)[None]
    torch.testing.assert_close(box_visibility(boxes, occ, 640, 480, 8, ident), box_visibility(boxes, occ, 640, 480, 8))
    assert got[0, 0] == pytest.approx(0.625)  # shifted to y in [-40, 60): 3 of the 8 sample rows are above the image


def test_invert_transform():
    cam = simulate_batch({**SMALL, "ego": EGO}, 2, seed=0).camera
    pts = torch.tensor([[3.0, -7.0], [640.0, 360.0]], dtype=torch.float64)
    back = apply_transform(invert_transform(cam)[..., None, :, :], apply_transform(cam[..., None, :, :], pts))
    torch.testing.assert_close(back, pts.expand_as(back), rtol=0, atol=1e-9)


# --------------------------------------------------------------------------------------------- the path's law
@pytest.mark.parametrize("correlation", [0.0, 0.9])
def test_the_camera_velocities_have_the_configured_std_and_autocorrelation(correlation):
    """Each velocity ``u_t = p_t - p_(t-1)`` (drift x, y; roll; log-scale) is stationary AR(1): its std is the
    configured one on every frame and ``corr(u_t, u_(t+k)) = correlation^k``; every step is bounded (6 std)."""
    sigma = {"translation_std": 2.0, "rotation_std": 0.003, "scale_std": 0.002}
    batch = simulate_batch({"frames": 120, "num_targets": 1, "occluders": {"count": 0},
                            "ego": {**sigma, "correlation": correlation}}, 400, seed=11)
    u = torch.diff(_pose(batch.camera, 1280, 720), dim=1)  # [B, F - 1, 4]
    std = torch.tensor([sigma["translation_std"], sigma["translation_std"], sigma["rotation_std"],
                        sigma["scale_std"]], dtype=torch.float64)
    z = u / std
    assert float(z.abs().max()) < 6.0
    np.testing.assert_allclose(z.std(dim=(0, 1)).numpy(), 1.0, atol=0.05)
    np.testing.assert_allclose(z[:, :20].std(dim=(0, 1)).numpy(), 1.0, atol=0.08)  # stationary from the start
    for lag in (1, 3):
        corr = (z[:, lag:] * z[:, :-lag]).mean(dim=(0, 1)) / (z * z).mean(dim=(0, 1))
        np.testing.assert_allclose(corr.numpy(), correlation ** lag, atol=0.03)


def test_same_seed_same_path_and_sequences_do_not_depend_on_the_batch():
    cfg = {**SMALL, "ego": EGO}
    a, b = simulate_batch(cfg, 3, seed=5), simulate_batch(cfg, 5, seed=5)
    assert torch.equal(a.camera, b.camera[:3]) and torch.equal(a.boxes, b.boxes[:3])
    assert not torch.equal(simulate_batch(cfg, 3, seed=6).camera, a.camera)


# --------------------------------------------------------------------------------------------- config
@pytest.mark.parametrize("node, key, expected", [
    ({"translation_std": -1.0}, "translation_std", "a std >= 0 (pixels/frame)"),
    ({"rotation_std": -0.1}, "rotation_std", "a std >= 0 (radians/frame)"),
    ({"scale_std": float("nan")}, "scale_std", "a std >= 0 (log-scale/frame)"),
    ({"correlation": 1.0}, "correlation", "a lag-1 autocorrelation in [0, 1)"),
    ({"correlation": -0.2}, "correlation", "a lag-1 autocorrelation in [0, 1)"),
    ({"correlation": True}, "correlation", "a lag-1 autocorrelation in [0, 1)"),
    ({"translation_std": "big"}, "translation_std", "a number"),
    ({"tau": 3}, "tau", None),
])
def test_bad_values_are_one_line_errors_naming_the_key(node, key, expected):
    with pytest.raises(ConfigError) as err:
        MOTSceneConfig.from_dict({"ego": node})
    message = str(err.value)
    assert message.startswith(f"scene.mot.ego.{key}: ") and "\n" not in message, message
    if expected:
        assert message.startswith(f"scene.mot.ego.{key}: expected {expected}"), message


def test_a_static_scene_is_allowed():
    assert MOTSceneConfig.from_dict({"speed_px": 0}).speed_px == 0
    with pytest.raises(ConfigError, match=r"^scene\.mot\.speed_px: expected a speed >= 0"):
        MOTSceneConfig.from_dict({"speed_px": -0.5})


def test_scene_uav_mot_turns_the_camera_on(compose):
    from tracking_rl.experiment.validate import validate

    uav, table4 = compose("task=mot", "scene=uav_mot"), compose("task=mot")
    validate(uav)
    ego = MOTSceneConfig.from_dict(uav.scene.mot).ego
    assert ego.translation_std > 0 and ego.rotation_std > 0 and ego.scale_std > 0
    for scene in ("table4", "mot_crowd"):
        e = compose("task=mot", f"scene={scene}").scene.mot.ego
        assert (e.translation_std, e.rotation_std, e.scale_std) == (0.0, 0.0, 0.0)
    with pytest.raises(ConfigError, match=r"^scene\.mot\.ego\.correlation: "):
        validate(compose("task=mot", "scene=uav_mot", "scene.mot.ego.correlation=1.5"))
    assert math.isfinite(ego.correlation)
