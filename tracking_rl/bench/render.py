"""The ``render`` section: frames/s of ``RenderTransform`` per image size, with and without occluder discs."""
from __future__ import annotations

import time

from envs.uav_env import UAVTrackingEnv
from tracking_rl.transforms.render import RenderTransform

RENDER_ROWS = (((128, 128), 0), ((128, 128), 3), ((640, 480), 0), ((640, 480), 3))  # (size, occluder discs)
RENDER_TARGETS = 10


def bench_render(width: int = 128, height: int = 128, num_targets: int = 10, num_frames: int = 4096, batch: int = 256,
                 num_discs: int = 0) -> float:
    """Frames per second of ``RenderTransform`` (defaults: texture, noise, stripes) on a ``UAVTrackingEnv`` scene.

    The scene is ``batch`` envs with ``num_targets`` targets at ``width x height`` and ``num_discs`` occluder discs
    (the env's defaults: on the tracked target's path), at reset; the transform is timed over ``num_frames``
    frames (whole batches, after one warm-up), including geometry and the tensordict writes.
    Run: ``python -c "from tracking_rl.bench.render import bench_render as b; print(b(128, 128, 10, 8192))"``.
    """
    batch = max(1, min(batch, num_frames))
    cfg = {"num_envs": batch, "targets": {"num": num_targets}, "camera": {"width": width, "height": height}}
    if num_discs:
        cfg["occluders"] = {"num": num_discs}
    env = UAVTrackingEnv(cfg, seed=0)
    td = env.reset()
    render = RenderTransform.from_env(env)
    render.generator = env.generator
    render.forward(td.clone())
    reps = max(1, num_frames // batch)
    start = time.perf_counter()
    for _ in range(reps):
        render.forward(td.clone())
    return reps * batch / (time.perf_counter() - start)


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
