"""The classical detector (``ClassicalPredictor`` boxes through ``DetectTransform``) on rendered frames of the real
env: boxes match the ground truth, the contract's padding, order and value ranges hold, an empty scene gives no
detections, the specs check out, and ``perception=classical`` builds exactly this path."""
import pytest
import torch
from torchrl.envs import Compose, TransformedEnv
from torchrl.envs.utils import check_env_specs

from envs.uav_env import UAVTrackingEnv
from tracking_rl.perception.classical import BlobDetector, pixels_hwc
from tracking_rl.perception.classical_predictor import ClassicalPredictor
from tracking_rl.perception.detect import DetectTransform
from tracking_rl.tasks import make_env as make_task_env
from tracking_rl.transforms.fuse import FuseTransform
from tracking_rl.transforms.render import RenderTransform


def make_env(num_envs=4, targets=3, seed=0, max_det=16, **render_kw):
    base = UAVTrackingEnv({"num_envs": num_envs, "targets": {"num": targets}}, seed=seed)
    detect = DetectTransform(ClassicalPredictor(max_det=max_det, segment=False))
    return base, TransformedEnv(base, Compose(RenderTransform.from_env(base, **render_kw), detect))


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
    assert (det["obj_prob"][:, :-1] >= det["obj_prob"][:, 1:]).all()  # the predictor contract: best first
    assert "masks" not in det.keys() and "mask_prob" not in det.keys()  # segment=False: boxes only
    p = det["obj_prob"][valid]
    assert ((p > 0.5) & (p <= 1)).all(), p  # rendered targets are strongly saturated
    bx = det["boxes"][valid]
    assert ((bx[:, 2] > bx[:, 0]) & (bx[:, 3] > bx[:, 1])).all()
    assert (bx >= 0).all() and (bx[:, [0, 2]] <= 640).all() and (bx[:, [1, 3]] <= 480).all()


def test_max_det_keeps_largest():
    _, env = make_env(num_envs=4, max_det=1)
    td = env.reset()
    full = DetectTransform(ClassicalPredictor(max_det=16, segment=False)).forward(td.clone())
    assert td["detections", "valid"].shape == (4, 1) and td["detections", "valid"].all()
    for b in range(4):  # the one box kept is the largest blob's (the full list is ordered by obj_prob, not area)
        boxes = full["detections", "boxes"][b][full["detections", "valid"][b]]
        area = (boxes[:, 2] - boxes[:, 0]) * (boxes[:, 3] - boxes[:, 1])
        assert torch.equal(td["detections", "boxes"][b, 0], boxes[area.argmax()])


def test_blob_detector_orders_by_area_and_the_predictor_by_obj_prob():
    """Two blobs, the larger one less saturated: ``BlobDetector`` lists it first, ``ClassicalPredictor`` second."""
    frame = torch.full((1, 3, 40, 60), 128, dtype=torch.uint8)
    frame[0, :, 5:25, 5:25] = torch.tensor([150, 60, 60], dtype=torch.uint8).view(3, 1, 1)  # saturation 0.6
    frame[0, :, 10:20, 35:45] = torch.tensor([200, 20, 20], dtype=torch.uint8).view(3, 1, 1)  # saturation 0.9
    boxes, prob = BlobDetector(4, sat_full=1.0)(pixels_hwc(frame)[0])
    assert boxes.tolist() == [[5, 5, 25, 25], [35, 10, 45, 20]] and prob[0] < prob[1]
    out = ClassicalPredictor(4, sat_full=1.0)(frame)
    assert out["boxes"][0, :2].tolist() == [[35, 10, 45, 20], [5, 5, 25, 25]]
    assert out["valid"][0].tolist() == [True, True, False, False]
    assert out["masks"][0, :2].all(), "a uniform blob on a uniform ground: the whole box"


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


@pytest.mark.parametrize("segment", [True, False])
def test_perception_classical_is_render_detect_fuse(compose, segment):
    """``perception=classical`` runs the classical predictor through ``DetectTransform``, as the evaluation calls it;
    hard masks: the chain carries ``masks`` and no ``mask_prob``."""
    cfg = compose("perception=classical", f"perception.segment={str(segment).lower()}", "camera=small", "algo=td3")
    env = make_task_env(cfg, num_envs=2, seed=0)
    stages = list(env.transform)
    assert [type(t) for t in stages[:3]] == [RenderTransform, DetectTransform, FuseTransform]
    assert isinstance(stages[1].predictor, ClassicalPredictor) and stages[1].predictor.segments is segment
    td = env.reset()
    keys = set(td["detections"].keys())
    assert "mask_prob" not in keys and ("masks" in keys) is segment
    direct = ClassicalPredictor(max_det=cfg.perception.max_det, segment=segment)(td["pixels"])
    for key in ("boxes", "obj_prob", "cls_prob", "labels", "valid") + (("masks",) if segment else ()):
        assert torch.equal(td["detections", key], direct[key]), key
