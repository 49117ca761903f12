"""Train the nano detector + instance masks on frames the simulator renders and labels.

    python -m tracking_rl.perception_train                      # conf/perception_train.yaml
    python -m tracking_rl.perception_train train.epochs=2 data.train_frames=2000 out=my_nano.pt

1. Renders ``data.train_frames`` labelled frames per image size in ``data.sizes`` (``render_dataset``: seeded,
   domain-randomised textures, lighting, noise, scale (altitude), crowding, occluders) and ``data.val_frames``
   validation frames from the seed ``seed + 1000``;
2. trains ``NanoDetSeg`` (``perception/loss.py``) with AdamW, a linear warm-up and a cosine decay, random flips
   and random Gaussian blur (``train.blur``); batches alternate between the image sizes;
3. after each epoch, validation box mAP@0.5 / @0.5:0.95 and mask IoU (``metrics.perception_metrics``), logged with the
   losses to ``metrics.csv`` and drawn to ``curves.png``;
4. writes the weights (``weights.save_weights``) to ``out`` (default ``<run dir>/nano.pt``), with the training
   config and the final validation figures in their ``meta``.

Seeded: the data, the initialisation and the batch order follow ``seed``; with the same thread count a rerun
gives the same weights.
"""
from __future__ import annotations

import csv
import json
import logging
import math
import time
from pathlib import Path

import cv2
import hydra
import matplotlib
import torch
from omegaconf import DictConfig, OmegaConf

import tracking_rl.core.schema  # noqa: F401  (registers the config schema)
from tracking_rl.core import atomic
from tracking_rl.core.config import run_dir as hydra_run_dir
from tracking_rl.core.errors import user_errors
from tracking_rl.core.rundir import open_run
from tracking_rl.perception.dataset import render_dataset
from tracking_rl.perception.loss import detection_loss
from tracking_rl.perception.metrics import perception_metrics
from tracking_rl.perception.nano import NanoDetSeg, count_parameters
from tracking_rl.perception.nano_predictor import NanoPredictor
from tracking_rl.perception.weights import save_weights

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

log = logging.getLogger(__name__)


def flip_batch(images: torch.Tensor, targets: list[dict], gen: torch.Generator) -> tuple[torch.Tensor, list[dict]]:
    """Random horizontal and vertical flips, per image, of the frames and their boxes and masks."""
    images = images.clone()
    out = []
    h, w = images.shape[-2:]
    for i, t in enumerate(targets):
        fx, fy = (torch.rand(2, generator=gen) < 0.5).tolist()
        boxes, masks = t["boxes"].clone(), t["masks"]
        if fx:
            images[i] = images[i].flip(-1)
            masks = masks.flip(-1)
            boxes[:, [0, 2]] = w - boxes[:, [2, 0]]
        if fy:
            images[i] = images[i].flip(-2)
            masks = masks.flip(-2)
            boxes[:, [1, 3]] = h - boxes[:, [3, 1]]
        out.append({"boxes": boxes, "labels": t["labels"], "masks": masks})
    return images, out


def blur_batch(images: torch.Tensor, prob: float, sigma: tuple[float, float], gen: torch.Generator) -> torch.Tensor:
    """Gaussian blur (``cv2.GaussianBlur``, std drawn uniformly in ``sigma`` px) of each frame with probability
    ``prob``: camera defocus and motion blur, which the renderer does not draw. Boxes and masks are unchanged."""
    draw = torch.rand(images.shape[0], generator=gen) < prob
    stds = sigma[0] + (sigma[1] - sigma[0]) * torch.rand(images.shape[0], generator=gen)
    if not draw.any():
        return images
    out = images.clone()
    for i in torch.nonzero(draw).flatten().tolist():
        hwc = images[i].permute(1, 2, 0).contiguous().numpy()
        out[i] = torch.from_numpy(cv2.GaussianBlur(hwc, (0, 0), float(stds[i]))).permute(2, 0, 1)
    return out


def render_sets(cfg: DictConfig, seed: int, frames: int):
    d = cfg.data
    return [render_dataset(frames, int(w), int(h), seed + k, targets=tuple(d.targets), occluders=tuple(d.occluders),
                           altitude=tuple(d.altitude), num_classes=int(cfg.model.num_classes),
                           min_visible_px=int(d.min_visible_px)) for k, (w, h) in enumerate(d.sizes)]


def batches(datasets, batch_size: int, gen: torch.Generator):
    """One epoch: every image of every data set once, in batches of one image size, shuffled and interleaved."""
    plan = []
    for k, ds in enumerate(datasets):
        perm = torch.randperm(len(ds), generator=gen)
        plan += [(k, perm[i:i + batch_size]) for i in range(0, len(ds), batch_size)]
    order = torch.randperm(len(plan), generator=gen).tolist()
    for j in order:
        k, idx = plan[j]
        ds = datasets[k]
        yield ds.images[idx], [ds.target(int(i)) for i in idx]


def train(cfg: DictConfig, run_dir: Path) -> dict:
    logging.getLogger("faster_coco_eval").setLevel(logging.WARNING)  # its per-call COCO summary tables
    run_dir.mkdir(parents=True, exist_ok=True)
    if cfg.out and Path(cfg.out).exists() and not cfg.overwrite:  # before hours of training
        raise FileExistsError(f"out: {cfg.out} already exists; choose another path, or overwrite=true to replace it")
    torch.set_num_threads(int(cfg.threads))
    torch.manual_seed(int(cfg.seed))
    t0 = time.perf_counter()
    train_sets = render_sets(cfg, int(cfg.seed), int(cfg.data.train_frames))
    val_sets = render_sets(cfg, int(cfg.seed) + 1000, int(cfg.data.val_frames))
    log.info("rendered %d training and %d validation frames in %.1f s", sum(map(len, train_sets)),
             sum(map(len, val_sets)), time.perf_counter() - t0)
    model = NanoDetSeg(int(cfg.model.num_classes), int(cfg.model.width), int(cfg.model.num_protos))
    log.info("NanoDetSeg: %d parameters", count_parameters(model))
    tc = cfg.train
    opt = torch.optim.AdamW(model.parameters(), lr=float(tc.lr), weight_decay=float(tc.weight_decay))
    steps_per_epoch = sum(math.ceil(len(ds) / int(tc.batch_size)) for ds in train_sets)
    total = steps_per_epoch * int(tc.epochs)
    warm = min(int(tc.warmup_steps), total // 2)

    def lr_at(step: int) -> float:
        if step < warm:
            return (step + 1) / warm
        return 0.5 * (1 + math.cos(math.pi * (step - warm) / max(1, total - warm))) * (1 - 0.02) + 0.02

    sched = torch.optim.lr_scheduler.LambdaLR(opt, lr_at)
    gen = torch.Generator().manual_seed(int(cfg.seed))
    width = int(cfg.data.sizes[0][0])
    rows, step = [], 0
    curves = run_dir / "metrics.csv"
    for epoch in range(int(tc.epochs)):
        model.train()
        sums, n = {}, 0
        te = time.perf_counter()
        for images, targets in batches(train_sets, int(tc.batch_size), gen):
            if tc.flip:
                images, targets = flip_batch(images, targets, gen)
            if float(tc.blur.prob) > 0:
                images = blur_batch(images, float(tc.blur.prob), tuple(tc.blur.sigma), gen)
            x = images.float().div_(255.0).contiguous(memory_format=torch.channels_last)
            head, protos = model(x)
            loss, parts = detection_loss(model, head, protos, targets, box_gain=float(tc.box_gain),
                                         mask_gain=float(tc.mask_gain),
                                         radius=float(tc.radius))
            opt.zero_grad(set_to_none=True)
            loss.backward()
            torch.nn.utils.clip_grad_norm_(model.parameters(), float(tc.grad_clip))
            opt.step()
            sched.step()
            step += 1
            for k, v in parts.items():
                sums[k] = sums.get(k, 0.0) + v
            sums["loss"] = sums.get("loss", 0.0) + loss.item()
            n += 1
            if step % int(tc.log_every) == 0:
                log.info("step %d/%d: loss %.3f, %.0f frames/s", step, total, sums["loss"] / n,
                         n * int(tc.batch_size) / (time.perf_counter() - te))
        model.eval()
        pred = NanoPredictor(model, width, conf=0.001, iou=float(cfg.eval.iou), max_det=int(cfg.eval.max_det))
        val = {f"{w}x{h}": perception_metrics(pred, ds, score_threshold=float(cfg.eval.score_threshold))
               for (w, h), ds in zip(cfg.data.sizes, val_sets)}
        row = {"epoch": epoch + 1, "step": step, "seconds": round(time.perf_counter() - te, 1),
               **{f"train_{k}": round(v / max(n, 1), 5) for k, v in sums.items()}}
        for name, m in val.items():
            row[f"val_{name}_map_50"] = round(float(m["map_50"]), 4)
            row[f"val_{name}_map_50_95"] = round(float(m["map_50_95"]), 4)
            row[f"val_{name}_mask_iou"] = round(float(m["mask_iou"] or 0.0), 4)
        rows.append(row)
        log.info("epoch %d: %s", epoch + 1, json.dumps(row))
        with atomic.writing(curves) as tmp, tmp.open("w", newline="") as f:
            wr = csv.DictWriter(f, fieldnames=list(rows[-1]))
            wr.writeheader()
            wr.writerows(rows)
    plot_curves(rows, run_dir / "curves.png")
    out = Path(cfg.out) if cfg.out else run_dir / "nano.pt"
    meta = {"config": OmegaConf.to_container(cfg, resolve=True), "validation": rows[-1],
            "train_seconds": round(time.perf_counter() - t0, 1)}
    save_weights(out, model, width, meta)
    log.info("weights: %s", out)
    return rows[-1]


def plot_curves(rows: list[dict], path: Path) -> None:
    ep = [r["epoch"] for r in rows]
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 3.6))
    for k in ("train_loss", "train_box", "train_obj", "train_mask"):
        if k in rows[0]:
            a.plot(ep, [r[k] for r in rows], marker="o", label=k.removeprefix("train_"))
    a.set_xlabel("epoch"), a.set_ylabel("training loss"), a.legend(), a.grid(alpha=0.3)
    for k in rows[0]:
        if k.startswith("val_"):
            b.plot(ep, [r[k] for r in rows], marker="o", label=k.removeprefix("val_"))
    b.set_xlabel("epoch"), b.set_ylabel("validation"), b.set_ylim(0, 1), b.legend(fontsize=7), b.grid(alpha=0.3)
    fig.tight_layout()
    atomic.save_figure(fig, path, dpi=120)
    plt.close(fig)


@hydra.main(config_path="../conf", config_name="perception_train", version_base="1.3")
def main(cfg: DictConfig) -> float:
    overwrite = bool(cfg.overwrite)
    with user_errors(), open_run(hydra_run_dir(), cfg, outputs=(".hydra/config.yaml", "metrics.csv", "nano.pt"),
                                 resume=False, overwrite=overwrite, resumable=False) as out:
        last = train(cfg, out)
    return float(last.get(next(k for k in last if k.endswith("map_50")), 0.0))


if __name__ == "__main__":
    main()
