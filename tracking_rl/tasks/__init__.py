"""Task factories: ``make_env(cfg, num_envs, seed)`` builds the whole transform chain a config names."""
from __future__ import annotations

from tracking_rl.tasks.registry import TASKS, make_env

__all__ = ["TASKS", "make_env"]
