import pytest
import torch
from torchrl.envs import TransformedEnv

from envs.uav_env import UAVTrackingEnv
from tracking_rl.transforms.oracle_detect import OracleDetectTransform

#: an ideal oracle (no misses, jitter or false positives): the unit tests' keywords (perception=oracle's: the schema's)
IDEAL = dict(max_det=8, miss_prob=0.0, min_visible=0.3, box_jitter=0.0, false_positives=0.0, fp_size=(0.05, 0.2),
             tp_score=(0.8, 1.0), fp_score=(0.2, 0.6), cls_score=(0.9, 1.0))


def _detect(n=2000, **kw):
    env = TransformedEnv(UAVTrackingEnv({"num_envs": n, "targets": {"num": 2}, "uav": {"init_offset": 0.3}}, seed=0),
                         OracleDetectTransform(640, 480, **dict(IDEAL, **kw)))
    return env.reset()


def test_clean_oracle_returns_the_projected_truth():
    td = _detect(64)
    det = td["detections"]
    assert det["valid"][:, :2].all() and not det["valid"][:, 2:].any()
    assert torch.allclose(det["boxes"][:, :2], td["truth", "boxes"])
    assert (det["obj_prob"][:, :2] >= 0.8).all() and (det["obj_prob"][:, 2:] == 0).all()


def test_miss_rate_jitter_and_false_positive_rate_match_the_config():
    td = _detect(miss_prob=0.25, box_jitter=0.05, false_positives=1.5)
    det = td["detections"]
    seen = det["valid"][:, :2].float().mean().item()
    assert seen == pytest.approx(0.75, abs=0.02)
    # jitter: coordinate error / box side has std 0.05
    keep = det["valid"][:, 0]
    side = (td["truth", "boxes"][keep, 0, 2] - td["truth", "boxes"][keep, 0, 0])
    rel = (det["boxes"][keep, 0, 0] - td["truth", "boxes"][keep, 0, 0]) / side
    assert rel.std().item() == pytest.approx(0.05, rel=0.1)
    # false positives: Poisson(1.5) boxes in the free slots (6 of them; clipping at 6 is negligible)
    assert det["valid"][:, 2:].sum(-1).float().mean().item() == pytest.approx(1.5, abs=0.1)
    assert (det["obj_prob"][:, 2:][det["valid"][:, 2:]] <= 0.6).all()


def test_targets_mostly_out_of_view_are_never_detected():
    env = TransformedEnv(UAVTrackingEnv({"num_envs": 1}, seed=0), OracleDetectTransform(640, 480, **IDEAL))
    td = env.reset()
    td.set(("truth", "visible"), torch.tensor([[0.2]]))
    assert not env.transform(td)["detections", "valid"].any()
    with pytest.raises(ValueError, match="perception.miss_prob"):
        OracleDetectTransform(640, 480, **dict(IDEAL, miss_prob=1.5))
