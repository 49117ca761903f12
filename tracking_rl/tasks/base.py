"""``Task``: one interface for every task, chosen by the task config's ``_target_``.

A task builds its environment (the TorchRL env and its transform chain), evaluates a policy on held-out
episodes (flat metrics for ``eval.json`` and traces for plots), draws its plots, names the metrics a report shows
by default, and checks its own config keys. One class per task (``tracking_rl.tasks.ibvs.IBVSTask``,
``...occlusion.OcclusionTask``, ``...gym.GymTask``, ``...mot.MOTTask``); adding a task is one module with a
subclass and one ``conf/task/<name>.yaml`` that names it with ``_target_``.

How the agent's action reaches a continuous-action task (a velocity grid or a scaling) is the agent family's
(:meth:`tracking_rl.agents.base.Agent.action_adapter`), given to the task as ``action_adapter``.
"""
from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import torch
from omegaconf import DictConfig
from tensordict import TensorDictBase
from torchrl.envs import EnvBase, Transform
from torchrl.envs.utils import ExplorationType, set_exploration_type

from tracking_rl.agents import agent_class
from tracking_rl.core.config import ConfigError, class_at
from tracking_rl.tasks.metrics import first_done_mask, median


class Task:
    """The face of a task for the training loop, the evaluation apps and the reports.

    Args:
        cfg: the whole composed config (``cfg.task`` is this task's node).
        action_adapter: ``levels -> Transform``, how the agent's action reaches a task with a bounded continuous
            action (default: that of the agent family ``cfg.algo`` names).
    """

    #: the ``eval.json`` keys ``python -m tracking_rl.report`` tabulates when ``report.metrics`` is not set
    report_metrics: tuple[str, ...] = ("mean_return",)
    writes_videos: bool = False  # whether :meth:`videos` writes episode videos (eval.video)
    uses_sensing: bool = False  # whether the task puts the sensing.* stages in its chain (tracking_rl/transforms/sensing.py)
    #: whether the task can write ("privileged", "state") for a privileged critic (algo.privileged_critic)
    writes_privileged: bool = False
    randomizes: bool = False  # whether its training env draws env.randomize's ranges (else they must stay null)

    def __init__(self, cfg: DictConfig, action_adapter: Callable[..., Transform] | None = None):
        self.cfg = cfg
        self.agent_family = agent_class(cfg.algo)
        self.action_adapter = action_adapter or self.agent_family.action_adapter

    @property
    def name(self) -> str:
        return str(self.cfg.task.name)

    @property
    def privileged(self) -> bool:
        """Whether the env is to write ``("privileged", "state")``: ``algo.privileged_critic``."""
        return bool(self.cfg.algo.privileged_critic)

    # ------------------------------------------------------------------ what each task defines
    def check(self) -> None:
        """Check this task's keys of the config (``ConfigError`` naming the key); run before anything is built."""

    def make_env(self, num_envs: int | None = None, seed: int | None = None, training: bool = False) -> EnvBase:
        """The environment with ``num_envs`` copies (default ``env.num_envs``), seeded with ``seed`` (default ``seed``).

        ``training=True``: the training env (``tracking_rl.experiment.training``), the only one that draws
        ``env.randomize``'s per-episode parameters; every other env (the held-out evaluation, the validation
        episodes, ``tracking_rl.evaluate``, the specs an agent is rebuilt from) runs the preset's fixed values."""
        counts = self._counts(num_envs, seed)
        return self._make_training_env(*counts) if training else self._make_env(*counts)

    def _make_env(self, num_envs: int, seed: int) -> EnvBase:
        raise NotImplementedError

    def _make_training_env(self, num_envs: int, seed: int) -> EnvBase:
        """The training env; the evaluation env unless the task randomises (:attr:`randomizes`)."""
        return self._make_env(num_envs, seed)

    def horizon(self, env: EnvBase) -> int:
        """The number of steps an evaluation episode may last."""
        raise NotImplementedError

    def evaluate(self, actor, episodes: int | None = None, seed: int | None = None) -> tuple[dict, dict]:
        """``(metrics, traces)`` of the greedy ``actor`` on ``episodes`` held-out episodes from ``seed`` (defaults
        ``eval.episodes`` and ``eval.seed``): flat numbers for ``eval.json``, tensors for :meth:`plots`."""
        raise NotImplementedError

    def plots(self, traces: dict, out: Path, title: str) -> list[Path]:
        """Write the task's plots of an evaluation's ``traces`` into ``out``; returns their paths."""
        return []

    def videos(self, traces: dict, out: Path, episodes: int) -> list[Path]:
        """Write the first ``episodes`` episodes of an evaluation's ``traces`` as annotated videos into ``out``
        (``eval.video``, ``video.*``); returns their paths. A task with :attr:`writes_videos` defines it."""
        raise ConfigError(f"eval.video: expected 0, task={self.name} writes no videos")

    def env_state(self, env: EnvBase) -> dict | None:
        """What a checkpoint keeps of ``env`` to resume it exactly; ``None``: nothing (gymnasium keeps its state
        inside gymnasium, the MOT decision env re-draws its scenes from the seed)."""
        return None

    def load_env_state(self, env: EnvBase, state: dict | None) -> None:
        """Restore an :meth:`env_state`."""

    # ------------------------------------------------------------------ helpers for subclasses
    def _counts(self, num_envs, seed) -> tuple[int, int]:
        n = int(self.cfg.env.num_envs if num_envs is None else num_envs)
        if n < 1:
            raise ConfigError(f"env.num_envs: expected an integer >= 1, got {n}")
        return n, int(self.cfg.seed if seed is None else seed)

    def _eval_counts(self, episodes, seed) -> tuple[int, int]:
        return (int(self.cfg.eval.episodes if episodes is None else episodes),
                int(self.cfg.eval.seed if seed is None else seed))

    def rollout(self, actor, episodes: int, seed: int) -> tuple[TensorDictBase, EnvBase]:
        """``episodes`` environments side by side, one greedy episode each (closed afterwards)."""
        env = self.make_env(num_envs=episodes, seed=seed)
        with set_exploration_type(ExplorationType.DETERMINISTIC), torch.no_grad():
            td = env.rollout(self.horizon(env), actor, break_when_any_done=False, auto_cast_to_device=True)
        env.close()
        return td, env


def episode_metrics(td: TensorDictBase) -> tuple[dict, dict, torch.Tensor]:
    """What every task reports of a rollout ``[E, S]``: ``episodes``, ``mean_return``, ``median_return``,
    ``mean_episode_steps``; traces ``returns``; and ``alive`` (the steps up to each episode's first done)."""
    done = td.get(("next", "done")).squeeze(-1)
    alive = first_done_mask(done)
    returns = (td.get(("next", "reward")).squeeze(-1) * alive).sum(-1)
    metrics = {
        "episodes": int(done.shape[0]),
        "mean_return": float(returns.mean()),
        "median_return": median(returns),
        "mean_episode_steps": float(alive.sum(-1).float().mean()),
    }
    return metrics, {"returns": returns}, alive


def task_class(cfg: DictConfig) -> type[Task]:
    """The class ``cfg.task._target_`` names."""
    return class_at(cfg.task.get("_target_"), Task, "task._target_")


def make_task(cfg: DictConfig, action_adapter: Callable[..., Transform] | None = None) -> Task:
    """The task ``cfg.task`` names (``_target_``), for the agent family ``cfg.algo`` names unless
    ``action_adapter`` is given."""
    return task_class(cfg)(cfg, action_adapter)


def make_env(cfg: DictConfig, num_envs: int | None = None, seed: int | None = None) -> EnvBase:
    """Shorthand: ``make_task(cfg).make_env(num_envs, seed)``."""
    return make_task(cfg).make_env(num_envs, seed)


__all__ = ["Task", "episode_metrics", "make_env", "make_task", "task_class"]
