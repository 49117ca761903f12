"""The ``video`` section: episode videos at 640x480, the scene renderer, the annotator and the VP8 encoder."""
from __future__ import annotations

import tempfile
import time
from pathlib import Path

from tracking_rl.agents import classical
from tracking_rl.bench.timing import compose
from tracking_rl.experiment.policies import classical_policy
from tracking_rl.tasks import make_task
from tracking_rl.viz.episodes import episode_length, episode_pixels, video_renderer
from tracking_rl.viz.servo import ServoView, annotate_servo, step_views
from tracking_rl.viz.video import VideoWriter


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
