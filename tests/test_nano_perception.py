"""The shipped nano detector on freshly rendered frames, in the chain, and in training (``perception=nano``)."""
from __future__ import annotations

import json

import pytest
import torch
from tensordict import TensorDict
from torchrl.envs.utils import check_env_specs
from torchvision.ops import box_iou

from tests.test_train import TINY
from tracking_rl.experiment.training import train
from tracking_rl.perception.dataset import render_dataset
from tracking_rl.perception.detect import DetectTransform
from tracking_rl.perception.metrics import paste_masks
from tracking_rl.perception.nano_predictor import NanoPredictor
from tracking_rl.perception.predictor import check_predictions
from tracking_rl.perception.weights import SHIPPED_WEIGHTS, load_weights
from tracking_rl.tasks import make_env

FRESH_SEED = 424_242  # not a training seed (those are seed + k and seed + 1000 + k with seed 0)


@pytest.fixture(scope="module")
def predictor():
    return NanoPredictor.load(conf=0.25, max_det=16)


@pytest.fixture(scope="module")
def frames():
    return render_dataset(24, 128, 128, seed=FRESH_SEED, targets=(1, 6), occluders=(0, 2))


def _recall_and_mask_iou(out, ds):
    hits, total, ious = 0, 0, []
    h, w = ds.images.shape[-2:]
    for i in range(len(ds)):
        tgt = ds.target(i)
        v = out["valid"][i]
        if len(tgt["boxes"]) == 0:
            continue
        total += len(tgt["boxes"])
        if not v.any():
            continue
        iou = box_iou(tgt["boxes"], out["boxes"][i][v])
        best, j = iou.max(1)
        hits += int((best >= 0.5).sum())
        pasted = paste_masks(out["mask_prob"][i][v], out["boxes"][i][v], h, w) >= 0.5
        for g in torch.nonzero(best >= 0.5).flatten().tolist():
            a, b = pasted[j[g]], tgt["masks"][g]
            ious.append(float((a & b).sum()) / max(1, int((a | b).sum())))
    return hits / max(total, 1), sum(ious) / max(len(ious), 1)


def test_shipped_weights_load_and_describe_themselves():
    assert SHIPPED_WEIGHTS.is_file() and SHIPPED_WEIGHTS.stat().st_size < 3_000_000  # "a few MB at most"
    model, input_width, meta = load_weights()
    assert input_width == 128 and model.num_classes == 1
    assert meta["config"]["seed"] == 0 and "validation" in meta


def test_shipped_model_detects_and_segments_fresh_frames(predictor, frames):
    out = predictor(frames.images)
    check_predictions(out, len(frames), 16, 28)
    recall, mask_iou = _recall_and_mask_iou(out, frames)
    assert recall >= 0.85, recall
    assert mask_iou >= 0.75, mask_iou
    # the detections are scored: the valid ones pass the threshold, and are sorted
    conf = out["obj_prob"] * out["cls_prob"]
    assert (conf[out["valid"]] > 0.25).all()
    assert (conf[:, :-1] >= conf[:, 1:]).all()


def test_default_resolution_frames_are_detected_at_the_model_scale(predictor):
    ds = render_dataset(6, 640, 480, seed=FRESH_SEED + 1, targets=(1, 4), occluders=0)
    out = predictor(ds.images)
    recall, _ = _recall_and_mask_iou(out, ds)
    assert recall >= 0.8, recall
    assert out["boxes"][out["valid"]][:, 2].max() > 128  # boxes are in the 640x480 frame's pixels


def test_learned_detect_transform_writes_the_contract(predictor, frames):
    td = TensorDict({"pixels": frames.images[:4]}, batch_size=[4])
    t = DetectTransform(predictor)
    td = t.forward(td)
    direct = predictor(frames.images[:4])
    for k in ("boxes", "obj_prob", "mask_prob", "masks", "valid"):
        assert torch.equal(td["detections", k], direct[k])
    boxes_only = DetectTransform(NanoPredictor.load(segment=False)).forward(
        TensorDict({"pixels": frames.images[:4]}, batch_size=[4]))
    assert ("detections", "masks") not in boxes_only.keys(True)
    assert torch.allclose(boxes_only["detections", "boxes"], direct["boxes"])


def test_nano_chain_in_the_env_and_fusion_modes(compose):
    env = make_env(compose("perception=nano", "camera=small", "env.num_envs=2", "perception.fuse.mode=weighted",
                           "perception.fuse.weight=0.5", "perception.fuse.mask_threshold=0.5"), num_envs=2)
    check_env_specs(env, seed=0)
    td = env.reset()
    det = td["detections"]
    assert det["mask_prob"].shape == (2, 16, 28, 28)
    assert det["valid"].any(), "the tracked target is in view at reset: the nano detector should find it"
    # weighted fusion: C_f = 0.5 C + 0.5 mean(S over the object cells)
    c = det["obj_prob"] * det["cls_prob"]
    prob = det["mask_prob"]
    obj = prob >= 0.5
    mean_s = (prob * obj).flatten(-2).sum(-1) / obj.flatten(-2).sum(-1).clamp(min=1)
    expect = torch.where(obj.flatten(-2).any(-1), 0.5 * c + 0.5 * mean_s, torch.zeros_like(c))
    assert torch.allclose(det["confidence"], expect, atol=1e-6)
    env.close()


def test_training_runs_with_nano_perception(compose, tmp_path):
    train(compose("perception=nano", "camera=small", "algo=td3", *TINY), tmp_path)
    result = json.loads((tmp_path / "eval.json").read_text())
    assert result["episodes"] == 3 and 0.0 <= result["lost_rate"] <= 1.0
