"""The ``perception`` section: the shipped nano detector on rendered frames, with and without masks."""
from __future__ import annotations

import torch

from tracking_rl.bench.timing import _rate
from tracking_rl.perception.dataset import render_dataset
from tracking_rl.perception.nano_predictor import NanoPredictor


def bench_perception(min_time: float, quick: bool, threads: int) -> dict:
    batch = 8 if quick else 64
    small = render_dataset(batch, 128, 128, seed=7, targets=(4, 10)).images
    large = render_dataset(1, 640, 480, seed=8, targets=(4, 10)).images
    report = {"batch": batch, "weights": "shipped"}
    for n in sorted({1, 2}):
        torch.set_num_threads(n)
        row = {}
        for name, segment in (("detect_masks", True), ("detect_only", False)):
            pred = NanoPredictor.load(segment=segment)
            r = _rate(lambda: pred(small), batch, min_time)
            one = _rate(lambda: pred(large), 1, min_time)
            row[name] = {"frames_per_s_128x128": r["per_s"], "latency_ms_640x480": 1000.0 / one["per_s"]}
        report[f"threads_{n}"] = row
    torch.set_num_threads(threads)
    return report
