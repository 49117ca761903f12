"""Episode videos of the apps: the held-out evaluation's first ``eval.video`` episodes, and during training one
validation episode every ``logger.video_every_frames`` frames, also through the TorchRL logger's ``log_video``.

Files: ``<run>/videos/episode_<k>.webm`` (the evaluation) and ``<run>/videos/train/frames_<F>.webm`` (training),
drawn by ``tracking_rl.viz`` (``video.*`` keys). A periodic video replays a validation episode with the current
greedy policy in its own environment: it draws nothing from the training's random streams, so a run with videos
trains exactly as one without (``tests/test_viz.py``).
"""
from __future__ import annotations

import logging
import os
from pathlib import Path

import torch

from tracking_rl.core import atomic
from tracking_rl.core.config import ConfigError
from tracking_rl.viz.video import read_video

log = logging.getLogger("tracking_rl.videos")


def video_dir(out: Path, key: str = "eval.video") -> Path:
    """``out`` created and writable, or an error naming ``key``."""
    path = Path(out)
    try:
        path.mkdir(parents=True, exist_ok=True)
        atomic.write_bytes(path / f".probe.{os.getpid()}", b"").unlink()
    except OSError as err:
        raise ConfigError(f"{key}: cannot write the videos into {path} ({err.strerror or err}); choose a writable "
                          f"run directory (hydra.run.dir=...) or set {key}=0") from None
    return path


def write_videos(task, traces: dict, out: Path) -> list[Path]:
    """``eval.video`` > 0: the first N held-out episodes of ``traces`` as videos in ``out/videos``."""
    n = int(task.cfg.eval.video)
    if not n:
        return []
    paths = task.videos(traces, video_dir(Path(out) / "videos"), n)
    log.info("videos: %s", ", ".join(str(p) for p in paths))
    return paths


def training_video(task, actor, frames: int, out: Path, logger=None) -> Path:
    """One validation episode (the first of ``eval.val_seed``) of the greedy ``actor`` as
    ``out/videos/train/frames_<frames>.webm``, and through ``logger.log_video`` (a TorchRL logger) as
    ``validation_episode`` at step ``frames``."""
    _, traces = task.evaluate(actor, episodes=1, seed=int(task.cfg.eval.val_seed))
    folder = video_dir(Path(out) / "videos" / "train", key="logger.video_every_frames")
    (path,) = task.videos(traces, folder, 1)
    final = path.with_name(f"frames_{int(frames):08d}{path.suffix}")
    os.replace(path, final)
    if logger is not None:
        clip = torch.from_numpy(read_video(final)).permute(0, 3, 1, 2).unsqueeze(0)  # [1, T, C, H, W] uint8
        fps = task.cfg.video.fps or 1.0 / float(task.cfg.env.dt)
        logger.log_video("validation_episode", clip, step=int(frames), fps=max(1, int(round(fps))))
    return final
