"""Full-state checkpoints: networks, optimizers, targets, replay buffer, RNG states, counters.

``save`` writes atomically (temporary file, then rename) so a run killed mid-write keeps its last
good checkpoint.
"""
from __future__ import annotations

import random
from pathlib import Path

import numpy as np
import torch

from tracking_rl.core import atomic


def rng_state() -> dict:
    return {"torch": torch.get_rng_state(), "numpy": np.random.get_state(), "python": random.getstate()}


def set_rng_state(state: dict) -> None:
    torch.set_rng_state(state["torch"])
    np.random.set_state(state["numpy"])
    random.setstate(state["python"])


def seed_everything(seed: int) -> None:
    torch.manual_seed(seed)
    np.random.seed(seed % 2**32)
    random.seed(seed)


def save(path: str | Path, payload: dict) -> Path:
    return atomic.save_torch(path, payload)


def load(path: str | Path) -> dict:
    """Load a checkpoint, with an error that names the path when it is missing or not a checkpoint."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"checkpoint: no file at {path} (expected a .pt file written by tracking_rl.train)")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as err:
        raise ValueError(f"checkpoint: {path} is not a readable torch checkpoint: {err}") from err
    if not isinstance(payload, dict) or "agent" not in payload or "config" not in payload:
        raise ValueError(f"checkpoint: {path} lacks the 'agent' and 'config' entries tracking_rl.train writes")
    return payload
