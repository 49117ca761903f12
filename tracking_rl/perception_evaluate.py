"""``python -m tracking_rl.perception_evaluate [predictor=nano|classical] [weights=PATH] [overrides]``.

Held-out evaluation of learned perception (``conf/perception_evaluate.yaml``): renders each named set of
``sets`` with ``render_dataset`` from ``seed + seed_offset`` (training renders small seeds), runs the predictor
(``nano``: ``NanoPredictor.load(weights)``, the shipped weights when ``weights`` is null; ``classical``: the
OpenCV detector and segmenter, a no-learning reference) and computes ``perception_metrics`` per set. Writes to
the Hydra run directory:

* ``eval.json``: ``{set name: metrics dict}`` (``tracking_rl.perception.metrics.perception_metrics``, plus the
  predictor's name, the weights file and the set's render arguments);
* ``report.md``: per set, a table with the rows ``boxes`` (raw boxes, ``C = obj_prob * cls_prob``) and
  ``fused`` (mask-tight boxes, fused confidence) and the columns TP, FP, FN, precision, recall, FN rate,
  FP / frame, mean IoU of the true positives, then the box / mask mAP and mask IoU; also printed;
* ``report.png``: FN rate and FP per frame, boxes against fused, grouped per set.
"""
from __future__ import annotations

import json
import logging
from pathlib import Path
from typing import Any

import hydra
import matplotlib
import torch
from omegaconf import DictConfig, OmegaConf

import tracking_rl.core.schema  # noqa: F401  (registers the config schema)
from tracking_rl.core import atomic
from tracking_rl.core.config import run_dir
from tracking_rl.core.errors import user_errors
from tracking_rl.core.rundir import open_run
from tracking_rl.perception.classical_predictor import ClassicalPredictor
from tracking_rl.perception.dataset import render_dataset
from tracking_rl.perception.metrics import perception_metrics
from tracking_rl.perception.nano_predictor import NanoPredictor
from tracking_rl.perception.weights import SHIPPED_WEIGHTS

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

log = logging.getLogger("tracking_rl.perception_evaluate")

PREDICTORS = ("nano", "classical")
ROWS = ("boxes", "fused")
COLUMNS = (("TP", "tp", "d"), ("FP", "fp", "d"), ("FN", "fn", "d"), ("precision", "precision", ".3f"),
           ("recall", "recall", ".3f"), ("FN rate", "fn_rate", ".3f"), ("FP/frame", "fp_per_frame", ".3f"),
           ("mean IoU", "mean_iou", ".3f"))


def make_predictor(cfg: DictConfig):
    """The predictor ``cfg.predictor`` names, built with ``cfg.conf`` / ``iou`` / ``max_det``."""
    if cfg.predictor == "nano":
        return NanoPredictor.load(cfg.weights, conf=float(cfg.conf), iou=float(cfg.iou), max_det=int(cfg.max_det))
    if cfg.predictor == "classical":
        node = cfg.get("classical")
        kw = OmegaConf.to_container(node, resolve=True) if node is not None else {}
        return ClassicalPredictor(max_det=int(cfg.max_det), mask_size=int(cfg.mask_size), **kw)
    raise ValueError(f"predictor: expected one of {PREDICTORS}, got {cfg.predictor!r}")


def render_set(cfg: DictConfig, name: str):
    """``(dataset, render arguments)`` of the held-out set ``sets.<name>``."""
    args = OmegaConf.to_container(cfg.sets[name], resolve=True)
    seed = int(cfg.seed) + int(args.pop("seed_offset", 0))
    for key in ("targets", "occluders"):
        if isinstance(args.get(key), list):
            args[key] = tuple(args[key])
    args = {"seed": seed, **args}
    kw = {k: v for k, v in args.items() if k not in ("num_frames", "width", "height", "seed")}
    ds = render_dataset(int(args["num_frames"]), int(args["width"]), int(args["height"]), seed, **kw)
    return ds, {k: list(v) if isinstance(v, tuple) else v for k, v in args.items()}


def _cell(value, fmt: str) -> str:
    return "-" if value is None else format(value, fmt)


def set_table(name: str, m: dict[str, Any]) -> str:
    """The markdown section of one set: the boxes / fused table and the mAP and mask IoU lines."""
    render = m.get("render", {})
    share = m.get("occluded_share")
    head = (f"### {name}: {m['frames']} frames"
            + (f" {render['width']}x{render['height']}" if "width" in render else "")
            + f", {m['objects']} objects"
            + (f", occluded share {share:.3f}" if share is not None else ""))
    lines = [head, "", "| detections | " + " | ".join(c for c, _, _ in COLUMNS) + " |",
             "|---|" + "---:|" * len(COLUMNS)]
    for row in ROWS:
        r = m[row]
        lines.append(f"| {row} | " + " | ".join(_cell(r.get(k), f) for _, k, f in COLUMNS) + " |")
    eq = m.get("fused_at_boxes_fp")
    if eq:  # the fused scores at the threshold that gives the boxes' false positives
        cells = {"tp": eq["tp"], "fp": eq["fp"], "fn": eq["fn"], "fn_rate": eq["fn_rate"],
                 "fp_per_frame": eq["fp_per_frame"]}
        lines.append(f"| fused, threshold {_cell(eq['threshold'], '.3f')} (equal FP) | "
                     + " | ".join(_cell(cells.get(k), f) for _, k, f in COLUMNS) + " |")
    box_map = (f"- box mAP@0.5 {_cell(m['map_50'], '.3f')}, mAP@0.5:0.95 {_cell(m['map_50_95'], '.3f')} "
               f"(fused: {_cell(m['fused']['map_50'], '.3f')}, {_cell(m['fused']['map_50_95'], '.3f')})")
    mask = (f"- mask mAP@0.5 {_cell(m['segm_map_50'], '.3f')}, mAP@0.5:0.95 {_cell(m['segm_map_50_95'], '.3f')}; "
            f"mask IoU {_cell(m['mask_iou'], '.3f')} over {m['mask_iou_count']} matched objects")
    lines += ["", box_map, mask, ""]
    return "\n".join(lines)


def to_markdown(results: dict[str, dict]) -> str:
    """``report.md``: a header naming the predictor and operating point, then ``set_table`` per set."""
    first = next(iter(results.values()), {})
    fuse = first.get("fuse", {})
    head = ["# Perception evaluation", ""]
    if first:
        head.append(f"Predictor `{first.get('predictor')}`"
                    + (f" (weights `{first['weights']}`)" if first.get("weights") else "")
                    + f"; rows at confidence >= {first['score_threshold']} and box IoU >= {first['iou_threshold']}; "
                    f"fused: mode {fuse.get('mode')}, weight {fuse.get('weight')}, "
                    f"mask threshold {fuse.get('mask_threshold')}.")
        head.append("")
    return "\n".join(head + [set_table(name, m) for name, m in results.items()])


def plot_report(results: dict[str, dict], path: Path, title: str = "") -> Path:
    """``report.png``: FN rate and FP per frame, a bar for boxes and one for fused, grouped per set."""
    names = list(results)
    fig, axes = plt.subplots(1, 2, figsize=(3.0 + 1.6 * len(names), 3.6), squeeze=False)
    width = 0.38
    for ax, (key, label) in zip(axes[0], (("fn_rate", "FN rate (missed / objects)"),
                                          ("fp_per_frame", "FP per frame"))):
        for j, row in enumerate(ROWS):
            vals = [results[n][row].get(key) for n in names]
            vals = [float("nan") if v is None else v for v in vals]
            xs = [i + (j - 0.5) * width for i in range(len(names))]
            bars = ax.bar(xs, vals, width, label=row, color=f"C{j}", alpha=0.85)
            ax.bar_label(bars, fmt="%.2f", fontsize=6)
        ax.set_xticks(range(len(names)), names, fontsize=8)
        ax.set_title(label, fontsize=9)
        ax.grid(axis="y", alpha=0.3)
    axes[0][0].legend(fontsize=7)
    fig.suptitle(title or "perception: boxes vs boxes fused with masks", fontsize=9)
    fig.tight_layout()
    atomic.save_figure(fig, path, dpi=110)
    plt.close(fig)
    return path


def evaluate(cfg: DictConfig, out: Path) -> dict[str, dict]:
    """Evaluate ``cfg.predictor`` on every set of ``cfg.sets``; write ``eval.json``, ``report.md``, ``report.png``
    into ``out``; return ``{set name: metrics}``."""
    if cfg.predictor not in PREDICTORS:
        raise ValueError(f"predictor: expected one of {PREDICTORS}, got {cfg.predictor!r}")
    if not cfg.get("sets"):
        raise ValueError("sets: expected at least one named held-out set (render_dataset arguments)")
    torch.set_num_threads(int(cfg.threads))
    predictor = make_predictor(cfg)  # first: a missing weights file fails before anything is rendered
    weights = None
    if cfg.predictor == "nano":
        weights = str(cfg.weights) if cfg.weights is not None else str(SHIPPED_WEIGHTS)
    results: dict[str, dict] = {}
    for name in cfg.sets:
        ds, render = render_set(cfg, name)
        m = perception_metrics(predictor, ds, batch=int(cfg.batch), fuse_mode=str(cfg.fuse.mode),
                               fuse_weight=float(cfg.fuse.weight), mask_threshold=float(cfg.fuse.mask_threshold),
                               score_threshold=float(cfg.score_threshold), iou_threshold=float(cfg.iou_threshold))
        m.update(predictor=str(cfg.predictor), weights=weights, render=render)
        results[str(name)] = m
        log.info("%s: %s", name, json.dumps({k: m[k] for k in ("map_50", "map_50_95", "mask_iou", "occluded_share")}))
    atomic.write_json(out / "eval.json", results)
    md = to_markdown(results)
    atomic.write_text(out / "report.md", md)
    plot_report(results, out / "report.png", title=f"perception ({cfg.predictor}): boxes vs boxes fused with masks")
    print(md, flush=True)
    return results


@hydra.main(config_path="../conf", config_name="perception_evaluate", version_base="1.3")
def main(cfg: DictConfig) -> None:
    with user_errors(), open_run(run_dir(), cfg, outputs=("eval.json",), resume=False, overwrite=bool(cfg.overwrite),
                                 resumable=False) as out:
        evaluate(cfg, out)


if __name__ == "__main__":
    main()
