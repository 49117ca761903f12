"""``python -m tracking_rl.bench``: throughput of the simulator, the TorchRL chain, the renderer and training.

Prints one JSON object to stdout (``--out FILE`` also writes it):

* ``env``: env steps/s with oracle perception per batch size (``--sizes``, default 1 64 1024) for
  ``raw`` (the pure simulator: ``world.step(action)`` + ``world.project_targets()``), ``env`` (the same world as
  a TorchRL ``EnvBase``: ``UAVTrackingEnv.step_and_maybe_reset``) and ``wrapped`` (the whole TorchRL chain of
  ``tracking_rl.tasks.make_env``: step, oracle perception, IBVS state, reward, auto-reset);
  ``env_overhead`` = time of the TorchRL env step / raw step, ``chain_cost`` = time of the full chain / raw step,
  ``ratio`` = wrapped / raw steps/s;
* ``render``: frames/s of ``tracking_rl.bench.render.bench_render`` at 128x128 and 640x480 with 10
  targets, without and with 3 occluder discs (``null`` with a ``note`` when the renderer is missing or fails);
* ``video``: episode videos at 640x480 (``bench_video``): frames/s of the scene renderer, the annotator, the VP8
  encoder and annotate + encode together;
* ``update``: per algorithm (``td3``, ``dddqn``, ``ppo``), updates/s of ``agent.update(buffer.sample())`` (PPO: of a
  minibatch of a rollout, ``experiment=ibvs_ppo``'s 1,024 frames) against a plain-torch update of the same networks
  on the same data (``PlainTD3``, ``PlainDDQN``, ``PlainPPO``: the yardstick, not library code), alternated, and their ``ratio``; and the same with ``optim.compile=true``
  (``compiled_updates_per_s``, ``compiled_ratio``, ``compile_s``; ``--skip compile`` leaves it out);
* ``train``: one short ``tracking_rl.experiment.training.train`` run per algorithm (``dddqn``, DQN family; ``td3``, DDPG
  family) in a temporary directory: frames/s of the whole run (collection, updates, final evaluation, plots,
  checkpoints) and gradient updates/s (time spent inside ``agent.update``);
* ``tracking``: per target count (10, 30, 100), a whole ``tracking_rl.tracking.Tracker.step`` (Kalman
  prediction, ByteTrack's three-stage association, features, the policy's decisions, updates) on synthetic
  sequences (``synthetic_detections``: boxes moving in a 1920 x 1080 image with jitter, 10 % misses, low
  scores and false positives, so every decision kind occurs), with ``bytetrack`` (ByteTrack's rules) and
  ``q_agent`` (``tracking_rl.mot.policy.QPolicy`` over the DDDQN network ``q_net(19, 2, [128, 128],
  dueling=True)``, fitted to ByteTrack's decisions first, see ``cloned_q_policy``): frames/s, ms per frame,
  the part of it inside ``policy.decide`` and the rest, mean decisions and tracks per frame; the row's own
  ``frames_per_s`` / ``ms_per_frame`` are ByteTrack's;
* ``perception``: the shipped nano detector (``perception=nano``) on rendered frames, detector + masks
  (RoIAlign, NMS, the box grid) and detector alone: frames/s at batch 64 on 128x128 frames and batch-1 latency in
  ms on 640x480 frames (resized to the model's 128x96 inside), each with 1 and with 2 torch threads;
* ``machine``: versions, torch threads, CPU count.

Every timing warms up first and then runs for at least ``--min-time`` seconds (1 s; ``--quick``: a smoke
run with small counts). Threads: ``torch.set_num_threads(--threads)`` (2), the training configs' count too.
"""
from __future__ import annotations

import argparse
import json
import logging
import sys
import time
from pathlib import Path
from typing import Sequence

import torch

from tracking_rl.bench.environment import bench_env
from tracking_rl.bench.machine import machine_info
from tracking_rl.bench.perception import bench_perception
from tracking_rl.bench.render import RENDER_TARGETS, bench_render_sizes
from tracking_rl.bench.tracking import bench_tracking
from tracking_rl.bench.training import TRAIN_ALGOS, bench_train
from tracking_rl.bench.update import UPDATE_ALGOS, bench_update
from tracking_rl.bench.video import bench_video
from tracking_rl.core import atomic

DEFAULT_SIZES = (1, 64, 1024)


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="python -m tracking_rl.bench", description=__doc__.split("\n\n")[0])
    p.add_argument("--quick", action="store_true", help="fast smoke run: small counts, short timings")
    p.add_argument("--sizes", type=lambda s: [int(x) for x in s.split(",") if x], nargs="+", default=None,
                   help="env batch sizes, e.g. --sizes 1 64 1024 or --sizes 1,64 (default 1 64 1024)")
    p.add_argument("--min-time", type=float, default=None, help="seconds per timing (default 1.0; --quick 0.05)")
    p.add_argument("--threads", type=int, default=1, help="torch intra-op threads (default 1, as the configs)")
    p.add_argument("--skip", nargs="*", action="extend", default=[], choices=["env", "occlusion", "tracking", "perception", "render", "video", "update", "compile",
                                                           "train"],
                   help="sections to skip, over one or more --skip (compile: the update section's optim.compile=true "
                        "agent, whose steps take a minute or more to compile on a small CPU)")
    p.add_argument("--out", type=Path, default=None, help="also write the JSON here")
    args = p.parse_args(argv)
    args.sizes = sorted({n for group in args.sizes for n in group}) if args.sizes else list(DEFAULT_SIZES)
    if any(n < 1 for n in args.sizes):
        p.error(f"--sizes: expected positive batch sizes, got {args.sizes}")
    if args.threads < 1:
        p.error(f"--threads: expected a positive number of torch threads, got {args.threads}")
    if args.min_time is None:
        args.min_time = 0.05 if args.quick else 1.0
    if args.min_time <= 0:
        p.error(f"--min-time: expected a positive number of seconds, got {args.min_time}")
    return args


def run(args: argparse.Namespace) -> dict:
    logging.getLogger("torchrl").setLevel(logging.WARNING)  # its INFO lines go to stdout, which is the JSON's
    torch.set_num_threads(args.threads)
    t0 = time.perf_counter()
    report: dict = {
        "machine": machine_info(args.threads),
        "settings": {"quick": args.quick, "min_time_s": args.min_time, "sizes": args.sizes,
                     "perception": "oracle", "render_targets": RENDER_TARGETS, "train_algos": list(TRAIN_ALGOS)},
    }
    if "env" not in args.skip:
        report["env"] = {str(n): bench_env(n, args.min_time) for n in args.sizes}
    if "occlusion" not in args.skip:
        # the occlusion task's chain: + 3 discs in the world, Kalman estimate, exact t_occ, t_exit, depth
        occ = ["task=occlusion", "scene=occluders"]
        report["occlusion"] = {str(n): bench_env(n, args.min_time, occ) for n in args.sizes}
    if "tracking" not in args.skip:
        report["tracking"] = bench_tracking(args.min_time, args.quick)
    if "perception" not in args.skip:
        report["perception"] = bench_perception(args.min_time, args.quick, args.threads)
    if "render" not in args.skip:
        report["render"] = bench_render_sizes(args.min_time, args.quick)
    if "video" not in args.skip:
        report["video"] = bench_video(args.quick)
    if "update" not in args.skip:
        compile = "compile" not in args.skip
        report["update"] = {algo: bench_update(algo, args.min_time, args.quick, compile) for algo in UPDATE_ALGOS}
    if "train" not in args.skip:
        report["train"] = {}
        for algo in TRAIN_ALGOS:
            report["train"][algo] = bench_train(algo, args.quick, args.threads)
            torch.set_num_threads(args.threads)  # train() sets the config's count
    report["total_s"] = time.perf_counter() - t0
    return report


def main(argv: Sequence[str] | None = None) -> dict:
    args = parse_args(argv)
    report = run(args)
    text = json.dumps(report, indent=2)
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        atomic.write_text(args.out, text + "\n")
    print(text)
    sys.stdout.flush()
    return report
