"""``python -m tracking_rl.perception_train`` on a tiny budget: it learns, logs curves, writes loadable weights,
and repeats itself exactly."""
from __future__ import annotations

import csv

import torch
from hydra import compose, initialize_config_dir

from tests.test_train import ROOT
from tracking_rl.perception.dataset import render_dataset
from tracking_rl.perception.weights import load_weights
from tracking_rl.perception_train import blur_batch, train

TINY = ["data.train_frames=48", "data.val_frames=16", "train.epochs=2", "train.batch_size=16",
        "train.warmup_steps=2", "model.width=8", "threads=1"]


def run(tmp_path, *overrides):
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        cfg = compose("perception_train", overrides=[*TINY, f"out={tmp_path / 'nano.pt'}", *overrides])
    last = train(cfg, tmp_path)
    return last, tmp_path / "nano.pt"


def test_tiny_training_writes_curves_and_weights_and_is_reproducible(tmp_path):
    last, path = run(tmp_path / "a")
    rows = list(csv.DictReader((tmp_path / "a" / "metrics.csv").open()))
    assert [int(r["epoch"]) for r in rows] == [1, 2]
    for key in ("train_loss", "train_box", "train_mask", "val_128x128_map_50", "val_128x96_mask_iou"):
        assert key in rows[0]
    assert float(rows[1]["train_loss"]) < float(rows[0]["train_loss"])  # it learns, even on 96 frames
    assert (tmp_path / "a" / "curves.png").stat().st_size > 0
    model, input_width, meta = load_weights(path)
    assert input_width == 128 and model.width == 8
    assert meta["config"]["data"]["train_frames"] == 48 and meta["validation"]["epoch"] == 2
    _, again = run(tmp_path / "b")
    a = torch.load(path, weights_only=True)["state_dict"]
    b = torch.load(again, weights_only=True)["state_dict"]
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    _, other = run(tmp_path / "c", "seed=1")
    c = torch.load(other, weights_only=True)["state_dict"]
    assert not all(torch.equal(a[k], c[k]) for k in a)


def test_blur_augmentation_is_seeded_and_optional():
    images = render_dataset(4, 64, 64, seed=5, targets=(2, 3), occluders=0).images
    same = blur_batch(images, 0.0, (1.0, 1.0), torch.Generator().manual_seed(0))
    assert torch.equal(same, images)
    a = blur_batch(images, 1.0, (1.0, 2.0), torch.Generator().manual_seed(0))
    b = blur_batch(images, 1.0, (1.0, 2.0), torch.Generator().manual_seed(0))
    assert torch.equal(a, b) and not torch.equal(a, images)
    # blur smooths: the mean absolute difference between neighbouring pixels drops
    def roughness(x):
        return (x[..., 1:].float() - x[..., :-1].float()).abs().mean()
    assert roughness(a) < 0.8 * roughness(images)
