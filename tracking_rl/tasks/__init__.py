"""Tasks: one :class:`~tracking_rl.tasks.base.Task` class per task, chosen by ``task._target_``
(``ibvs.IBVSTask``, ``occlusion.OcclusionTask``, ``gym.GymTask``, ``mot.MOTTask``), and the gymnasium view of the
IBVS task (``TrackingRL/IBVS-v0``, registered on import)."""
from __future__ import annotations

from tracking_rl.tasks import gymnasium as _gymnasium
from tracking_rl.tasks.base import Task, make_env, make_task, task_class

_gymnasium.register()

__all__ = ["Task", "make_env", "make_task", "task_class"]
