"""The classical masks (``OtsuSegmenter`` in ``ClassicalPredictor``, through ``DetectTransform``) on rendered frames
of the real env: masks agree with the renderer's instance map inside each detection box, invalid slots stay
empty, and the whole chain passes the TorchRL spec check."""
import pytest
import torch
from torchrl.envs import Compose, TransformedEnv
from torchrl.envs.utils import check_env_specs

from envs.uav_env import UAVTrackingEnv
from tracking_rl.perception.classical import OtsuSegmenter, box_bounds, resize_mask
from tracking_rl.perception.classical_predictor import ClassicalPredictor
from tracking_rl.perception.detect import DetectTransform
from tracking_rl.transforms.render import RenderTransform


def make_env(num_envs=4, targets=3, seed=0, mask_size=28, **render_kw):
    base = UAVTrackingEnv({"num_envs": num_envs, "targets": {"num": targets}}, seed=seed)
    chain = Compose(RenderTransform.from_env(base, **render_kw), DetectTransform(ClassicalPredictor(mask_size=mask_size)))
    return base, TransformedEnv(base, chain)


def mask_iou(a, b):
    return (a & b).sum().item() / max((a | b).sum().item(), 1)


@pytest.mark.parametrize("noise_std", [0.0, 4.0])
def test_masks_match_instance_map(noise_std):
    _, env = make_env(num_envs=8, targets=1, noise_std=noise_std)
    td = env.reset()
    imap, det = td["truth", "instance_map"], td["detections"]
    checked = 0
    for b in range(8):
        for j in det["valid"][b].nonzero().flatten().tolist():
            box = det["boxes"][b, j].tolist()
            x0, y0, x1, y1 = box_bounds(box, 640, 480)
            truth = torch.from_numpy(resize_mask((imap[b, y0:y1, x0:x1] == 1).numpy(), 28))
            mask = det["masks"][b, j]
            assert mask.shape == (28, 28) and mask.dtype == torch.bool
            iou = mask_iou(mask, truth)
            assert iou > 0.8, (b, j, iou)
            checked += 1
    assert checked >= 6


def test_masks_follow_target_shape():
    """A target rotated by 45 degrees fills about half of its box; an axis-aligned one fills all of it."""
    base, env = make_env(num_envs=2, targets=1, noise_std=0.0)
    env.reset()
    w = base.world
    w.tgt_pos[:, 0] = 0.0
    w.tgt_size[:, 0] = torch.tensor([4.0, 4.0])
    w.tgt_heading[:, 0] = torch.tensor([0.0, torch.pi / 4])
    w.uav_pos[:] = torch.tensor([0.0, 0.0, 10.0])
    td = env.transform.forward(base._observe())
    fill = td["detections", "masks"][:, 0].float().mean((-1, -2))
    assert td["detections", "valid"][:, 0].all()
    assert fill[0] > 0.95 and abs(fill[1].item() - 0.5) < 0.08, fill


def test_invalid_slots_have_empty_masks():
    _, env = make_env(num_envs=4, mask_size=16)
    td = env.reset()
    masks, valid = td["detections", "masks"], td["detections", "valid"]
    assert masks.shape == (4, 16, 16, 16)
    assert not masks[~valid].any()
    assert masks[valid].flatten(1).any(-1).all()
    assert "mask_prob" not in td["detections"].keys()  # hard masks: the chain carries "masks" alone


def test_segmenter_edge_cases():
    frame = torch.full((20, 30, 3), 100, dtype=torch.uint8).numpy()
    frame[5:15, 10:20] = (200, 30, 30)
    seg = OtsuSegmenter(8, margin=2)
    assert seg(frame, [10.0, 5.0, 20.0, 15.0]).all()  # the box is the object
    assert not seg(frame, [12.0, 7.0, 12.0, 9.0]).any()  # under a pixel wide: empty
    half = seg(frame, [5.0, 5.0, 15.0, 15.0])  # the object fills the right half of the box
    assert half[:, 4:].all() and not half[:, :4].any()
    for bad in ({"mask_size": 0}, {"margin": 0}):
        with pytest.raises(ValueError):
            OtsuSegmenter(**{"mask_size": 8, **bad})


@pytest.mark.parametrize("num_envs", [1, 8])
def test_check_env_specs_full_chain(num_envs):
    _, env = make_env(num_envs=num_envs)
    check_env_specs(env, seed=0)
