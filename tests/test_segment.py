"""SegmentTransform on rendered frames of the real env: masks agree with the renderer's instance map inside each
detection box, invalid slots stay empty, and the whole chain passes the TorchRL spec check."""
import pytest
import torch
from torchrl.envs import Compose, TransformedEnv
from torchrl.envs.utils import check_env_specs

from envs.uav_env import UAVTrackingEnv
from tracking_rl.transforms.classical_detect import ClassicalDetectTransform
from tracking_rl.transforms.render import RenderTransform
from tracking_rl.transforms.segment import SegmentTransform, box_bounds, resize_mask


def make_env(num_envs=4, targets=3, seed=0, mask_size=28, **render_kw):
    base = UAVTrackingEnv({"num_envs": num_envs, "targets": {"num": targets}}, seed=seed)
    chain = Compose(RenderTransform.from_env(base, **render_kw), ClassicalDetectTransform(), SegmentTransform(mask_size))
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


@pytest.mark.parametrize("num_envs", [1, 8])
def test_check_env_specs_full_chain(num_envs):
    _, env = make_env(num_envs=num_envs)
    check_env_specs(env, seed=0)
