"""Episode videos of the UAV tasks from an evaluation's rollout: frames, overlays, files.

The frames are those the chain rendered (``"pixels"`` in the rollout, with a learned or classical detector).
With the oracle detector the chain renders nothing, so the same renderer (``RenderTransform`` with the env's
camera) draws the scene from the rollout's world state, without sensor noise (there is no sensor: and per-pixel
noise is what costs a video encoder most), with its own generator: recording a video never changes the
evaluation's random stream, its metrics or its episodes.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from tensordict import TensorDictBase

from tracking_rl.transforms.render import RenderTransform
from tracking_rl.viz.servo import ServoView, annotate_servo, step_views
from tracking_rl.viz.video import VideoWriter, check_codec

RENDER_CHUNK = 50  # frames rendered at once (the renderer is batched over frames)


def episode_length(td_ep: TensorDictBase) -> int:
    """Steps of the episode ``[S]`` up to and including its first done."""
    done = td_ep.get(("next", "done")).reshape(-1).cpu()
    hits = torch.nonzero(done).flatten()
    return int(hits[0]) + 1 if len(hits) else int(done.shape[0])


def episode_pixels(td_ep: TensorDictBase, length: int, renderer: RenderTransform | None) -> np.ndarray:
    """RGB frames ``[length, H, W, 3]`` of the observations of steps ``0 .. length - 1``."""
    if "pixels" in td_ep.keys():
        px = td_ep.get("pixels")[:length]
    else:
        if renderer is None:
            raise ValueError("video: the rollout has no pixels and no renderer was given")
        parts = []
        for a in range(0, length, RENDER_CHUNK):
            sub = td_ep[a:min(length, a + RENDER_CHUNK)].copy()
            parts.append(renderer.compute(sub, None).get("pixels").cpu())
        px = torch.cat(parts)
    return np.ascontiguousarray(px.permute(0, 2, 3, 1).cpu().numpy())


def annotated_frames(td_ep: TensorDictBase, view: ServoView, renderer: RenderTransform | None = None):
    """The annotated frames of one episode (``td_ep`` ``[S]``: one env of an evaluation rollout), in order."""
    length = episode_length(td_ep)
    pixels = episode_pixels(td_ep, length, renderer)
    rewards = td_ep.get(("next", "reward")).reshape(-1)[:length].double().cpu()
    returns = torch.cumsum(rewards, 0).tolist()
    trail = td_ep.get(("targets", "position"))[:length].float().cpu().numpy() if ("targets", "position") in \
        td_ep.keys(True) else None
    steps = step_views(td_ep, length, view)
    for t in range(length):
        yield annotate_servo(pixels[t], steps[t], view, index=t, ret=returns[t],
                             trail=None if trail is None else trail[:t + 1])


def video_renderer(env, seed: int) -> RenderTransform:
    """The renderer a video of ``env``'s episodes draws with when the chain has none (module docstring)."""
    renderer = RenderTransform.from_env(env, noise_std=0.0)  # the scene, not a sensor: and noise costs bits
    renderer.generator = torch.Generator().manual_seed(int(seed))
    return renderer


def write_servo_videos(td: TensorDictBase, view: ServoView, out: Path, episodes: int, *, fps: float | None = None,
                       codec: str = "vp8", renderer: RenderTransform | None = None) -> list[Path]:
    """``out/episode_<k>.<suffix>`` for the first ``episodes`` episodes of the rollout ``td`` ``[E, S]``."""
    spec = check_codec(codec)
    fps = 1.0 / view.dt if fps is None else float(fps)
    paths = []
    for k in range(int(episodes)):
        path = Path(out) / f"episode_{k:03d}{spec.suffix}"
        with VideoWriter(path, view.width, view.height, fps, codec) as writer:
            for frame in annotated_frames(td[k], view, renderer):
                writer.write(frame)
        paths.append(path)
    return paths
