"""ClassicalDetectTransform on rendered frames of the real env: boxes match the ground truth, the contract's
padding and value ranges hold, an empty scene gives no detections, and the specs check out."""
import pytest
import torch
from torchrl.envs import Compose, TransformedEnv
from torchrl.envs.utils import check_env_specs

from envs.uav_env import UAVTrackingEnv
from tracking_rl.transforms.classical_detect import ClassicalDetectTransform
from tracking_rl.transforms.render import RenderTransform


def make_env(num_envs=4, targets=3, seed=0, max_det=16, **render_kw):
    base = UAVTrackingEnv({"num_envs": num_envs, "targets": {"num": targets}}, seed=seed)
    chain = Compose(RenderTransform.from_env(base, **render_kw), ClassicalDetectTransform(max_det=max_det))
    return base, TransformedEnv(base, chain)


def box_iou(a, b):
    lt, rb = torch.maximum(a[:, None, :2], b[None, :, :2]), torch.minimum(a[:, None, 2:], b[None, :, 2:])
    inter = (rb - lt).clamp(min=0).prod(-1)
    area = lambda x: (x[:, 2:] - x[:, :2]).clamp(min=0).prod(-1)  # noqa: E731
    return inter / (area(a)[:, None] + area(b)[None] - inter).clamp(min=1e-9)


def isolated(boxes, margin=4.0):
    """[T] bool: truth boxes that do not come within ``margin`` px of another target's box."""
    grown = boxes + torch.tensor([-margin, -margin, margin, margin])
    near = box_iou(grown, grown) > 0
    near.fill_diagonal_(False)
    return ~near.any(-1)


@pytest.mark.parametrize("noise_std", [0.0, 4.0])
def test_boxes_match_truth(noise_std):
    checked = 0
    for seed in (0, 1):
        _, env = make_env(num_envs=8, seed=seed, noise_std=noise_std)
        td = env.reset()
        for b in range(8):
            truth, vis = td["truth", "boxes"][b], td["truth", "visible"][b]
            ok = isolated(truth) & (vis > 0.98)
            valid = td["detections", "valid"][b]
            if not ok.any():
                continue
            assert valid.any()
            iou = box_iou(truth[ok], td["detections", "boxes"][b][valid]).max(-1).values
            assert (iou > 0.7).all(), (seed, b, iou)
            checked += int(ok.sum())
    assert checked >= 8  # enough isolated, fully visible targets were compared


def test_contract_padding_and_ranges():
    _, env = make_env(num_envs=8)
    td = env.reset()
    det = td["detections"]
    valid = det["valid"]
    assert det["boxes"].shape == (8, 16, 4) and det["boxes"].dtype == torch.float32
    assert det["labels"].dtype == torch.int64 and valid.dtype == torch.bool
    assert valid.any(-1).all()
    for key in ("boxes", "obj_prob", "cls_prob", "labels"):
        assert (det[key][~valid] == 0).all(), key
    assert (det["cls_prob"][valid] == 1).all() and (det["labels"] == 0).all()
    p = det["obj_prob"][valid]
    assert ((p > 0.5) & (p <= 1)).all(), p  # rendered targets are strongly saturated
    bx = det["boxes"][valid]
    assert ((bx[:, 2] > bx[:, 0]) & (bx[:, 3] > bx[:, 1])).all()
    assert (bx >= 0).all() and (bx[:, [0, 2]] <= 640).all() and (bx[:, [1, 3]] <= 480).all()


def test_max_det_keeps_largest():
    _, env = make_env(num_envs=4, max_det=1)
    td = env.reset()
    full = ClassicalDetectTransform(max_det=16).forward(td.clone())
    assert torch.equal(td["detections", "boxes"][:, 0], full["detections", "boxes"][:, 0])
    assert td["detections", "valid"].shape == (4, 1)


def test_no_targets_in_view_no_detections():
    base, env = make_env(num_envs=4)
    env.reset()
    base.world.uav_pos[:, 0] += 500.0  # far from every target
    td = env.transform.forward(base._observe())
    assert (td["truth", "visible"] == 0).all()
    assert not td["detections", "valid"].any()


@pytest.mark.parametrize("num_envs", [1, 8])
def test_check_env_specs(num_envs):
    _, env = make_env(num_envs=num_envs)
    check_env_specs(env, seed=0)
