"""``python -m tracking_rl.bench``: throughput of the simulator, the TorchRL chain, the renderer and training.

Prints one JSON object to stdout (``--out FILE`` also writes it):

* ``env``: env steps/s with oracle perception per batch size (``--sizes``, default 1 64 1024) for
  ``raw`` (the pure simulator: ``world.step(action)`` + ``world.project_targets()``), ``env`` (the same world as
  a TorchRL ``EnvBase``: ``UAVTrackingEnv.step_and_maybe_reset``) and ``wrapped`` (the whole TorchRL chain of
  ``tracking_rl.tasks.make_env``: step, oracle perception, IBVS state, reward, auto-reset);
  ``env_overhead`` = time of the TorchRL env step / raw step, ``chain_cost`` = time of the full chain / raw step,
  ``ratio`` = wrapped / raw steps/s;
* ``render``: frames/s of ``tracking_rl.transforms.render.bench_render`` at 128x128 and 640x480 with 10
  targets, without and with 3 occluder discs (``null`` with a ``note`` when the renderer is missing or fails);
* ``video``: episode videos at 640x480 (``bench_video``): frames/s of the scene renderer, the annotator, the VP8
  encoder and annotate + encode together;
* ``update``: per algorithm (``td3``, ``dddqn``), updates/s of ``agent.update(buffer.sample())`` against a
  plain-torch update of the same networks on the same transitions (``PlainTD3``, ``PlainDDQN``: the yardstick,
  not library code), alternated, and their ``ratio``; and the same with ``optim.compile=true``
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
import copy
import json
import logging
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Callable, Sequence

import tensordict
import torch
import torchrl
from tensordict import TensorDict
from torchrl.data import Categorical

import tracking_rl.experiment.training as train_mod
from tracking_rl.agents import agent_class, classical, make_agent
from tracking_rl.agents.buffers import make_buffer
from tracking_rl.agents.networks import QCritic, actor_trunk, q_net
from tracking_rl.core import atomic
from tracking_rl.mot.policy import OBS_DIM, QPolicy, encode
from tracking_rl.perception.dataset import render_dataset
from tracking_rl.perception.nano_predictor import NanoPredictor
from tracking_rl.experiment.policies import classical_policy
from tracking_rl.tasks import make_env, make_task
from tracking_rl.tasks.gymnasium import compose_config
from tracking_rl.tracking import ByteTrackPolicy, ByteTrackTracker, Tracker, run_tracker
from tracking_rl.tracking.policy import DECISION_KINDS
from tracking_rl.transforms.render import bench_render
from tracking_rl.viz.episodes import episode_length, episode_pixels, video_renderer
from tracking_rl.viz.servo import ServoView, annotate_servo, step_views
from tracking_rl.viz.video import VideoWriter

DEFAULT_SIZES = (1, 64, 1024)
RENDER_ROWS = (((128, 128), 0), ((128, 128), 3), ((640, 480), 0), ((640, 480), 3))  # (size, occluder discs)
RENDER_TARGETS = 10
TRAIN_ALGOS = ("dddqn", "td3", "ppo")
UPDATE_ALGOS = ("dddqn", "td3")  # the update section: each beside a plain-torch update of the same networks
TRACK_TARGETS = (10, 30, 100)


def compose(overrides: Sequence[str] = ()):
    return compose_config(overrides)


def _rate(fn: Callable[[], None], items_per_call: int, min_time: float, warmup: int = 3, min_calls: int = 3) -> dict:
    """Items/s of ``fn`` (each call handles ``items_per_call`` items), timed for at least ``min_time`` s."""
    for _ in range(warmup):
        fn()
    calls, start = 0, time.perf_counter()
    while True:
        fn()
        calls += 1
        elapsed = time.perf_counter() - start
        if calls >= min_calls and elapsed >= min_time:
            break
    return {"per_s": calls * items_per_call / elapsed, "seconds": elapsed, "calls": calls}


# ---------------------------------------------------------------------------------------------- environment
def bench_env(num_envs: int, min_time: float, overrides: Sequence[str] = ()) -> dict:
    """Steps/s (env steps: one per environment per batched step) of the raw world and of the full chain."""
    cfg = compose(["perception=oracle", "algo=td3", *overrides])
    env = make_env(cfg, num_envs=num_envs, seed=0)
    gen = torch.Generator().manual_seed(0)
    space = env.action_spec.space
    action = space.low + (space.high - space.low) * torch.rand(space.low.shape, generator=gen)
    world = env.base_env.world

    with torch.no_grad():
        td = env.reset()

        def raw():
            world.step(action)
            world.project_targets()

        def stepper(e, start):
            state = {"td": start}

            def step():
                cur = state["td"]
                cur.set("action", action)
                _, state["td"] = e.step_and_maybe_reset(cur)

            return step

        # the TorchRL loops first: the raw loop moves the world without the env seeing it
        w = _rate(stepper(env, td), num_envs, min_time)
        base = env.base_env
        b = _rate(stepper(base, base.reset()), num_envs, min_time)
        r = _rate(raw, num_envs, min_time)
    env.close()
    return {
        "raw_steps_per_s": r["per_s"],
        "env_steps_per_s": b["per_s"],
        "wrapped_steps_per_s": w["per_s"],
        "env_overhead": r["per_s"] / b["per_s"],
        "chain_cost": r["per_s"] / w["per_s"],
        "ratio": w["per_s"] / r["per_s"],
        "raw_batched_steps": r["calls"],
        "wrapped_batched_steps": w["calls"],
    }


# ---------------------------------------------------------------------------------------------- tracker
def synthetic_detections(num_targets: int, frames: int, width: int = 1920, height: int = 1080, seed: int = 0,
                         miss: float = 0.1, clutter: float = 0.05, jitter: float = 1.0):
    """Per-frame ``(boxes_xyxy, scores)`` (float64 tensors, rows in random order) of ``num_targets`` boxes
    (20-60 px) moving at constant velocity (up to 4 px/frame, bouncing off the image border), with a
    detector's noise: centre jitter of ``jitter`` px and size jitter of 2 % (std), each target missed with
    probability ``miss`` per frame, scores 0.35-1 (so some go to ByteTrack's low-score stage), and on
    average ``clutter * num_targets`` false positives per frame (random boxes, scores 0.1-0.7). Every
    decision kind occurs: matched pairs, coasting tracks, new and rejected detections."""
    g = torch.Generator().manual_seed(seed)

    def rand(*shape):
        return torch.rand(*shape, generator=g, dtype=torch.float64)

    extent = torch.tensor([width, height], dtype=torch.float64)
    size = 20 + 40 * rand(num_targets, 2)
    span = extent - size                                           # centre range: size / 2 .. extent - size / 2
    start = rand(num_targets, 2) * span
    vel = (rand(num_targets, 2) - 0.5) * 8
    out = []
    for k in range(frames):
        u = (start + vel * k) % (2 * span)
        centre = size / 2 + torch.where(u > span, 2 * span - u, u)  # reflected at the borders
        centre = centre + jitter * torch.randn(num_targets, 2, generator=g, dtype=torch.float64)
        wh = size * (1 + 0.02 * torch.randn(num_targets, 2, generator=g, dtype=torch.float64))
        seen = rand(num_targets) >= miss
        boxes = torch.cat([centre - wh / 2, centre + wh / 2], -1)[seen]
        scores = 0.35 + 0.65 * rand(int(seen.sum()))
        n_false = int(torch.poisson(torch.tensor(clutter * num_targets, dtype=torch.float64), generator=g))
        if n_false:
            xy, fwh = rand(n_false, 2) * (extent - 60), 20 + 40 * rand(n_false, 2)
            boxes = torch.cat([boxes, torch.cat([xy, xy + fwh], -1)])
            scores = torch.cat([scores, 0.1 + 0.6 * rand(n_false)])
        order = torch.randperm(boxes.shape[0], generator=g)
        out.append((boxes[order], scores[order]))
    return out


class _TimedPolicy:
    """A policy whose ``decide`` calls are timed (seconds in ``self.seconds``), for the agent's share."""

    def __init__(self, policy):
        self.policy, self.seconds = policy, 0.0
        self.tracker_config = getattr(policy, "tracker_config", None)

    def decide(self, kind, features):
        t0 = time.perf_counter()
        out = self.policy.decide(kind, features)
        self.seconds += time.perf_counter() - t0
        return out


def cloned_q_policy(sequences, steps: int, seed: int = 0):
    """``(policy, name)``: ``QPolicy`` (``tracking_rl.mot.policy``) over the
    DDDQN network the agents use (``q_net(19, 2, [128, 128], dueling=True)``: trunk 19-128-128, V and A
    heads), float32, fitted for ``steps`` Adam steps to ByteTrack's decisions on ``sequences`` (behaviour
    cloning, the arg-max of Q as the class), so that its track table is as large as a sensible agent's; an
    untrained network tends to keep or drop everything, which would time a different table."""
    name = "tracking_rl.mot.policy.QPolicy"
    records = []
    for dets in sequences:
        run_tracker(ByteTrackTracker(1920, 1080), dets, records=records)
    data = {}
    for kind in DECISION_KINDS:
        x = torch.cat([encode(kind, r[kind].features) for r in records])
        y = torch.cat([torch.from_numpy(r[kind].actions) for r in records])  # the tracker's records are numpy
        data[kind] = (x, y)
    g = torch.Generator().manual_seed(seed)
    torch.manual_seed(seed)
    net = q_net(OBS_DIM, 2, [128, 128], True)
    opt = torch.optim.Adam(net.parameters(), lr=3e-3)
    for _ in range(steps):  # a third of each batch from each kind (they are far from balanced)
        batch = [(x[i], y[i]) for x, y in data.values() if len(y)
                 for i in [torch.randint(len(y), (128,), generator=g)]]
        loss = torch.nn.functional.cross_entropy(net(torch.cat([b[0] for b in batch])),
                                                 torch.cat([b[1] for b in batch]))
        opt.zero_grad()
        loss.backward()
        opt.step()
    net.eval()
    return QPolicy(net), name


def _play(tracker, dets):
    """Mean per frame over one pass of ``dets``: decisions per kind, tracks in the table, rows of output."""
    tracker.reset()
    counts = dict.fromkeys(DECISION_KINDS, 0)
    tracks = 0
    records = []
    for boxes, scores in dets:
        res = tracker.step(boxes, scores)
        records.append(res.record)
        for kind in DECISION_KINDS:
            counts[kind] += len(res.record[kind])
        tracks += len(tracker.tracks)
    tracker.reset()
    return {kind: c / len(dets) for kind, c in counts.items()}, tracks / len(dets), records


def bench_tracking(min_time: float, quick: bool) -> dict:
    """Per target count: a whole ``Tracker.step`` (prediction, association, features, the policy's
    decisions, updates) with ByteTrack's rules and with the Q-network agent, on :func:`synthetic_detections`."""
    frames = 30 if quick else 200
    sequences = {n: synthetic_detections(n, frames, seed=n) for n in TRACK_TARGETS}
    agent, agent_name = cloned_q_policy(list(sequences.values()), steps=30 if quick else 300)
    rules = ByteTrackPolicy()
    report = {}
    for n, dets in sequences.items():
        row = {"detections_per_frame": sum(len(s) for _, s in dets) / len(dets)}
        for key, policy in (("bytetrack", rules), ("q_agent", agent)):
            timed = _TimedPolicy(policy)
            tracker = Tracker(1920, 1080, timed, config=rules.tracker_config)
            decisions, tracks, records = _play(tracker, dets)
            state = {"k": 0}

            def step(tracker=tracker, dets=dets, state=state):
                if state["k"] == len(dets):
                    tracker.reset()
                    state["k"] = 0
                tracker.step(*dets[state["k"]])
                state["k"] += 1

            timed.seconds = 0.0
            r = _rate(step, 1, min_time)
            calls = r["calls"]
            out = {"frames_per_s": r["per_s"], "ms_per_frame": 1000.0 / r["per_s"],
                   "decide_ms_per_frame": 1000.0 * timed.seconds / calls,
                   "tracker_ms_per_frame": 1000.0 * (r["seconds"] - timed.seconds) / calls,
                   "tracks_per_frame": tracks, "decisions_per_frame": decisions}
            if key == "q_agent":
                same = total = 0
                for rec in records:
                    for kind in DECISION_KINDS:
                        if len(rec[kind]):
                            same += int((rules.decide(kind, rec[kind].features) == rec[kind].actions).sum())
                            total += len(rec[kind])
                out["policy"] = agent_name
                out["agrees_with_bytetrack"] = same / max(total, 1)
            row[key] = out
        row["frames_per_s"], row["ms_per_frame"] = row["bytetrack"]["frames_per_s"], row["bytetrack"]["ms_per_frame"]
        report[str(n)] = row
    return report


# ---------------------------------------------------------------------------------------------- perception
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


# ---------------------------------------------------------------------------------------------- renderer
def bench_render_sizes(min_time: float, quick: bool) -> dict:
    """Frames/s per size, with no occluder disc (``128x128``) and with the occlusion scene's 3 (``128x128_3discs``)."""
    out: dict = {"num_targets": RENDER_TARGETS}
    notes = []
    for (w, h), discs in RENDER_ROWS:
        key = f"{w}x{h}" + (f"_{discs}discs" if discs else "")
        try:
            probe = 8 if quick else 32
            fps = float(bench_render(w, h, RENDER_TARGETS, probe, batch=probe, num_discs=discs))  # also warms up
            if not quick:
                batch = 256 if w * h <= 128 * 128 else 32
                frames = max(batch, int(fps * min_time * 1.2) // batch * batch)
                fps = float(bench_render(w, h, RENDER_TARGETS, frames, batch=batch, num_discs=discs))
            out[key] = fps
        except Exception as err:
            out[key] = None
            notes.append(f"{key}: {type(err).__name__}: {err}")
    if notes:
        out["note"] = "; ".join(notes)
    return out


# ---------------------------------------------------------------------------------------------- videos
def bench_video(quick: bool) -> dict:
    """Episode videos at 640x480 (``tracking_rl.viz``): one held-out episode of the occlusion task under the
    ``ibvs`` law, frames/s of the scene renderer (the oracle has no pixels of its own), of the annotator, of the
    VP8 encoder, and of annotate + encode together (the cost ``eval.video`` adds per frame besides the render)."""
    cfg = compose(["task=occlusion", "scene=occluders", "policy=ibvs", "eval.episodes=1"]
                  + (["env.max_steps=20"] if quick else []))
    task = make_task(cfg, action_adapter=classical.action_adapter)
    _, traces = task.evaluate(classical_policy(cfg, task))
    env, ep = traces["env"], traces["rollout"][0]
    view = ServoView.from_env(env, cfg.task.desired_area_frac, horizon_s=cfg.task.horizon_s)
    n = episode_length(ep)
    t0 = time.perf_counter()
    pixels = episode_pixels(ep, n, video_renderer(env, 0))
    t1 = t2 = time.perf_counter()
    steps = step_views(ep, n, view)  # the episode's overlay geometry, batched: part of annotating
    frames = [annotate_servo(pixels[t], steps[t], view, index=t, ret=0.0) for t in range(n)]
    t3 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp, VideoWriter(Path(tmp) / "bench.webm", view.width, view.height,
                                                           1.0 / view.dt) as writer:
        for f in frames:
            writer.write(f)
    t4 = time.perf_counter()
    return {"size": f"{view.width}x{view.height}", "frames": n, "codec": "vp8",
            "render_frames_per_s": n / (t1 - t0), "annotate_frames_per_s": n / (t3 - t2),
            "encode_frames_per_s": n / (t4 - t3), "annotate_encode_frames_per_s": n / (t4 - t2)}


# ---------------------------------------------------------------------------------------------- training
#: ppo's section: the on-policy family at many envs on preset=realistic (rollouts of num_envs x T frames)
PPO_TRAIN = {"num_envs": 1024, "steps": 16, "batches": 4, "quick_num_envs": 64}


def train_overrides(algo: str, quick: bool, threads: int) -> list[str]:
    common = [f"algo={algo}", "progress=false", "logger=none", f"threads={threads}",
              "eval.every_frames=100000", "checkpointing.every_frames=100000"]
    if algo == "ppo":
        n = PPO_TRAIN["quick_num_envs"] if quick else PPO_TRAIN["num_envs"]
        fpb = n * PPO_TRAIN["steps"]
        return common + ["preset=realistic", f"env.num_envs={n}", f"collector.frames_per_batch={fpb}",
                         f"collector.total_frames={fpb * PPO_TRAIN['batches']}", "algo.epochs=5",
                         "algo.minibatches=4", "eval.episodes=2", "log.every_batches=1"]
    if quick:
        return common + ["collector.total_frames=400", "collector.frames_per_batch=200",
                         "collector.init_random_frames=200", "collector.learning_starts=200",
                         "optim.updates_per_batch=5", "optim.batch_size=32", "eval.episodes=1", "env.max_steps=50"]
    return common + ["collector.total_frames=4000", "eval.episodes=2"]


def bench_train(algo: str, quick: bool, threads: int) -> dict:
    """Wall-clock throughput of one short ``train()`` run (collection + learning: ``frames_per_s``) and its time
    split: ``learn_s`` inside the family's learning step (``agent.learn``: a replay buffer's extend and samples, or
    PPO's GAE and epochs; ``update_s`` of it in the gradient steps), ``eval_s`` in the validation and held-out
    evaluations, ``collect_s`` the rest (the env, the policy's forward passes, logging and checkpoints)."""
    cfg = compose(train_overrides(algo, quick, threads))
    timers = {"update_s": 0.0, "updates": 0, "eval_s": 0.0, "learn_s": 0.0}
    make_agent, make_task = train_mod.make_agent, train_mod.make_task

    def timed_make_agent(*args, **kwargs):
        agent = make_agent(*args, **kwargs)
        update = agent.update

        def timed_update(batch):
            t0 = time.perf_counter()
            out = update(batch)
            timers["update_s"] += time.perf_counter() - t0
            timers["updates"] += 1
            return out

        agent.update = timed_update
        learn = agent.learn

        def timed_learn(*a, **kw):
            t0 = time.perf_counter()
            try:
                return learn(*a, **kw)
            finally:
                timers["learn_s"] += time.perf_counter() - t0

        agent.learn = timed_learn
        return agent

    def timed_make_task(*args, **kwargs):
        task = make_task(*args, **kwargs)
        evaluate = task.evaluate

        def timed_evaluate(*a, **kw):
            t0 = time.perf_counter()
            try:
                return evaluate(*a, **kw)
            finally:
                timers["eval_s"] += time.perf_counter() - t0

        task.evaluate = timed_evaluate
        return task

    train_mod.make_agent, train_mod.make_task = timed_make_agent, timed_make_task
    try:
        with tempfile.TemporaryDirectory(prefix="tracking_rl_bench_") as tmp:
            t0 = time.perf_counter()
            results = train_mod.train(cfg, Path(tmp))
            run_s = time.perf_counter() - t0
    finally:
        train_mod.make_agent, train_mod.make_task = make_agent, make_task
    frames = int(results["train_frames"])
    return {
        "frames": frames,
        "run_s": run_s,
        "frames_per_s": frames / run_s,
        "updates": timers["updates"],
        "update_s": timers["update_s"],
        "updates_per_s": timers["updates"] / timers["update_s"] if timers["update_s"] > 0 else None,
        "learn_s": timers["learn_s"],
        "eval_s": timers["eval_s"],
        "collect_s": run_s - timers["learn_s"] - timers["eval_s"],
        "train_frames_per_s": frames / (run_s - timers["eval_s"]),
        "num_envs": int(cfg.env.num_envs),
        "preset": str(cfg.preset),
        "batch_size": (int(cfg.collector.frames_per_batch) // int(cfg.algo.minibatches) if cfg.algo.name == "ppo"
                       else int(cfg.optim.batch_size)),  # ppo: its minibatch
        "agent": agent_class(cfg.algo).__name__,
    }


# ---------------------------------------------------------------------------------------------- main
def threading_probe(threads: int, reps: int = 20) -> dict:
    """Microseconds per ``torch.sin`` of 4096 floats at ``threads`` and at 1 thread.

    On a small, shared machine OpenMP's spin-waiting workers can make every parallel element-wise op cost
    a scheduler time slice (~ms instead of us); that slows every timing here and is flagged in ``warnings``.
    """
    x = torch.rand(4096)
    out = {}
    for n in (threads, 1):
        torch.set_num_threads(n)
        torch.sin(x)
        t0 = time.perf_counter()
        for _ in range(reps):
            torch.sin(x)
        out[f"sin4096_us_{n}_threads"] = (time.perf_counter() - t0) / reps * 1e6
    torch.set_num_threads(threads)
    return out


def machine_info(threads: int) -> dict:
    probe = threading_probe(threads)
    warnings = []
    slow, fast = probe[f"sin4096_us_{threads}_threads"], probe["sin4096_us_1_threads"]
    if threads > 1 and slow > 20 * fast and slow > 200:
        warnings.append(
            f"parallel element-wise ops are {slow / fast:.0f}x slower with {threads} threads than with 1 "
            f"({slow:.0f} us vs {fast:.0f} us): OpenMP workers are starved (shared/overloaded CPU); every number "
            "below is affected. Try OMP_WAIT_POLICY=PASSIVE or --threads 1."
        )
    return {
        **probe,
        "omp_wait_policy": os.environ.get("OMP_WAIT_POLICY"),
        "omp_num_threads": os.environ.get("OMP_NUM_THREADS"),
        "load_avg_1min": os.getloadavg()[0] if hasattr(os, "getloadavg") else None,
        "warnings": warnings,
        "torch": torch.__version__, "torchrl": torchrl.__version__, "tensordict": tensordict.__version__,
        "python": platform.python_version(), "platform": platform.platform(), "processor": platform.machine(),
        "torch_threads": torch.get_num_threads(), "requested_threads": threads, "cpu_count": os.cpu_count(),
        "affinity_cpus": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None,
    }


# ---------------------------------------------------------------------------------------------- update path
class PlainTD3:
    """The reference for the TD3 update: the same networks (fresh copies of the agent's architecture) updated in
    plain torch, CleanRL-style: a tensor replay of the same transitions, indexed by ``torch.randint``; twin critics,
    target-policy smoothing, a Huber critic loss, the actor and the Polyak targets every ``policy_delay`` updates,
    gradient clipping, Adam. Nothing of it is in the library: it is only the yardstick."""

    def __init__(self, cfg, obs_dim: int, act_dim: int, data: dict):
        hidden = list(cfg.hidden)
        self.cfg, self.data, self.n = cfg, data, 0
        self.actor = actor_trunk(obs_dim, act_dim, hidden)
        self.critics = torch.nn.ModuleList([QCritic(obs_dim, act_dim, hidden) for _ in range(2)])
        self.actor_t, self.critics_t = copy.deepcopy(self.actor), copy.deepcopy(self.critics)
        self.opt_a = torch.optim.Adam(self.actor.parameters(), lr=float(cfg.actor_lr))
        self.opt_c = torch.optim.Adam(self.critics.parameters(), lr=float(cfg.critic_lr))
        self.pairs = list(zip([*self.actor_t.parameters(), *self.critics_t.parameters()],
                              [*self.actor.parameters(), *self.critics.parameters()]))

    def update(self, batch_size: int) -> float:
        cfg, d = self.cfg, self.data
        idx = torch.randint(d["obs"].shape[0], (batch_size,))
        obs, act, nobs, rew, term = d["obs"][idx], d["act"][idx], d["nobs"][idx], d["rew"][idx], d["term"][idx]
        with torch.no_grad():
            noise = (torch.randn_like(act) * float(cfg.policy_noise)).clamp(-float(cfg.noise_clip), float(cfg.noise_clip))
            nact = (torch.tanh(self.actor_t(nobs)) + noise).clamp(-1.0, 1.0)
            q_next = torch.min(self.critics_t[0](nobs, nact), self.critics_t[1](nobs, nact))
            target = rew + float(cfg.gamma) * (1.0 - term) * q_next
        loss_c = sum(torch.nn.functional.smooth_l1_loss(q(obs, act), target) for q in self.critics)
        self.opt_c.zero_grad(set_to_none=True)
        loss_c.backward()
        torch.nn.utils.clip_grad_norm_(self.critics.parameters(), float(cfg.grad_clip))
        self.opt_c.step()
        if self.n % int(cfg.policy_delay) == 0:
            loss_a = -self.critics[0](obs, torch.tanh(self.actor(obs))).mean()
            self.opt_a.zero_grad(set_to_none=True)
            loss_a.backward()
            torch.nn.utils.clip_grad_norm_(self.actor.parameters(), float(cfg.grad_clip))
            self.opt_a.step()
            with torch.no_grad():
                torch._foreach_lerp_([t for t, _ in self.pairs], [s for _, s in self.pairs], float(cfg.target.tau))
        self.n += 1
        return loss_c.item()


class PlainDDQN:
    """The reference for the DQN-family update (double DQN, the dueling head of ``algo=dddqn``): plain torch as
    :class:`PlainTD3`; the target network copied every ``algo.target.interval`` updates."""

    def __init__(self, cfg, obs_dim: int, num_actions: int, data: dict):
        self.cfg, self.data, self.n = cfg, data, 0
        self.q = q_net(obs_dim, num_actions, list(cfg.hidden), bool(cfg.dueling))
        self.q_t = copy.deepcopy(self.q)
        self.opt = torch.optim.Adam(self.q.parameters(), lr=float(cfg.lr))

    def update(self, batch_size: int) -> float:
        cfg, d = self.cfg, self.data
        idx = torch.randint(d["obs"].shape[0], (batch_size,))
        obs, act, nobs, rew, term = d["obs"][idx], d["act"][idx], d["nobs"][idx], d["rew"][idx], d["term"][idx]
        with torch.no_grad():
            best = self.q(nobs).argmax(-1, keepdim=True)
            target = rew + float(cfg.gamma) * (1.0 - term) * self.q_t(nobs).gather(-1, best)
        loss = torch.nn.functional.smooth_l1_loss(self.q(obs).gather(-1, act), target)
        self.opt.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(self.q.parameters(), float(cfg.grad_clip))
        self.opt.step()
        self.n += 1
        if self.n % int(cfg.target.interval) == 0:
            self.q_t.load_state_dict(self.q.state_dict())
        return loss.item()


def bench_update(algo: str, min_time: float, quick: bool, compile: bool, rounds: int = 5, size: int = 20_000) -> dict:
    """Updates/s of ``agent.update(buffer.sample())`` and of the plain-torch reference on the same transitions
    (random ones of the IBVS task's shapes: the cost of an update does not depend on the values), batch
    ``optim.batch_size``, alternated ``rounds`` times (the medians are reported, ``ratio`` = project / plain).
    With ``compile``, also an agent built with ``optim.compile=true`` (``compiled_*``; ``compile_s``: the first
    calls, which compile its steps)."""
    cfg = compose(["perception=oracle", f"algo={algo}", "env.num_envs=2"])
    env = make_env(cfg)
    agents = {"project": make_agent(cfg.algo, env)}
    batch_size = int(cfg.optim.batch_size)
    buffer = make_buffer(cfg.buffer, batch_size)
    spec = env.full_action_spec_unbatched["action"]
    obs_dim = int(env.observation_spec["observation"].shape[-1])
    gen = torch.Generator().manual_seed(0)
    n = 2_000 if quick else size
    obs, nobs = torch.randn(n, obs_dim, generator=gen), torch.randn(n, obs_dim, generator=gen)
    if isinstance(spec, Categorical):
        act = torch.randint(int(spec.space.n), (n,), generator=gen)
        plain = PlainDDQN(cfg.algo, obs_dim, int(spec.space.n), None)
    else:
        act = torch.rand(n, spec.shape[-1], generator=gen) * 2 - 1
        plain = PlainTD3(cfg.algo, obs_dim, int(spec.shape[-1]), None)
    rew = torch.randn(n, 1, generator=gen)
    term = torch.rand(n, 1, generator=gen) < 0.01
    buffer.extend(TensorDict({"observation": obs, "action": act,
                              "next": {"observation": nobs, "reward": rew, "done": term, "terminated": term}},
                             batch_size=[n]))
    plain.data = {"obs": obs, "act": act[:, None] if act.ndim == 1 else act, "nobs": nobs, "rew": rew,
                  "term": term.float()}
    prioritized = cfg.buffer.kind == "prioritized"

    def updater(agent):
        def update():
            sample = buffer.sample()
            agent.update(sample)
            if prioritized:
                buffer.update_tensordict_priority(sample)
        return update

    out: dict = {"batch_size": batch_size, "rounds": rounds}
    if compile:
        agents["compiled"] = make_agent(cfg.algo, env, compile=True)
        start = time.perf_counter()
        for _ in range(max(3, int(getattr(cfg.algo, "policy_delay", 1)) + 1)):  # every compiled step, both kinds
            updater(agents["compiled"])()
        out["compile_s"] = time.perf_counter() - start
    env.close()
    rates: dict[str, list[float]] = {name: [] for name in [*agents, "plain"]}
    for _ in range(rounds):
        for name, agent in agents.items():
            rates[name].append(_rate(updater(agent), 1, min_time)["per_s"])
        rates["plain"].append(_rate(lambda: plain.update(batch_size), 1, min_time)["per_s"])
    med = {name: statistics.median(r) for name, r in rates.items()}
    out.update({"project_updates_per_s": med["project"], "plain_updates_per_s": med["plain"],
                "ratio": med["project"] / med["plain"]})
    if compile:
        out.update({"compiled_updates_per_s": med["compiled"], "compiled_ratio": med["compiled"] / med["plain"]})
    return out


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


if __name__ == "__main__":
    main()
