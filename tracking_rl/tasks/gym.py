"""``GymTask`` (``task=gym task.env_id=...``): any gymnasium task through TorchRL's ``GymEnv``, same loop.

A bounded continuous action reaches a DQN-family agent through the family's grid (``task.action_levels`` per
axis); a categorical action is checked (``CategoricalActionCheck``: gymnasium would wrap -1, truncate 0.7 or
assert on an out-of-range index). ``lost_rate`` is the share of evaluation episodes that terminated (the
environment's own end, e.g. the pole fell) before ``task.max_episode_steps``.
"""
from __future__ import annotations

from torchrl.data import Bounded, Categorical
from torchrl.envs import (
    Compose,
    DoubleToFloat,
    GymEnv,
    InitTracker,
    RewardSum,
    SerialEnv,
    TransformedEnv,
)

from tracking_rl.core import config as C
from tracking_rl.core.config import ConfigError
from tracking_rl.tasks.base import Task, episode_metrics
from tracking_rl.transforms.discrete_action import CategoricalActionCheck


class GymTask(Task):
    report_metrics = ("mean_return", "mean_episode_steps")

    def check(self) -> None:
        C.positive(self.cfg, "task.max_episode_steps")
        levels = self.cfg.task.action_levels
        C.need(levels >= 2, "task.action_levels", "an integer >= 2", levels)

    def _make_env(self, num_envs: int, seed: int) -> TransformedEnv:
        cfg = self.cfg

        def one():
            return GymEnv(cfg.task.env_id, categorical_action_encoding=True, device=cfg.device)

        try:
            # several copies step in this process, one after the other (gymnasium's async vector env would start a
            # process per copy, which costs more than these small tasks' steps)
            base = one() if num_envs == 1 else SerialEnv(num_envs, one)
            base.full_action_spec  # builds the copies: an unknown id fails here
        except Exception as err:  # gymnasium raises several error types for an unknown id
            raise ConfigError(f"task.env_id: gymnasium could not make {cfg.task.env_id!r}: {err}") from err
        stages = [DoubleToFloat()]
        action = base.full_action_spec_unbatched["action"]
        if isinstance(action, Bounded):
            levels = cfg.task.action_levels
            stages.append(self.action_adapter([int(levels)] * action.shape[-1] if isinstance(levels, int) else list(levels)))
        elif isinstance(action, Categorical):
            stages.append(CategoricalActionCheck())
        stages += [RewardSum(), InitTracker()]
        env = TransformedEnv(base, Compose(*stages))
        env.set_seed(seed)
        return env

    def horizon(self, env) -> int:
        return int(self.cfg.task.max_episode_steps)

    def evaluate(self, actor, episodes: int | None = None, seed: int | None = None) -> tuple[dict, dict]:
        episodes, seed = self._eval_counts(episodes, seed)
        td, _ = self.rollout(actor, episodes, seed)
        metrics, traces, alive = episode_metrics(td)
        terminated = td.get(("next", "terminated")).squeeze(-1)
        metrics["lost_rate"] = float((terminated & alive).any(-1).float().mean())
        return metrics, traces
