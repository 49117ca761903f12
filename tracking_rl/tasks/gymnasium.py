"""``UAVTrackingGymEnv``: the IBVS tracking task as a single (unbatched) ``gymnasium.Env``.

For users of other RL libraries (Stable-Baselines3, CleanRL, ...). It is a thin translation layer over the
real TorchRL chain, so the dynamics, perception, state and reward are exactly the ones training uses:

* the Hydra config is composed from ``conf/`` (``overrides`` as on the command line, e.g.
  ``["perception=oracle", "scene=random_turns", "env.max_steps=300"]``),
* ``tracking_rl.tasks.make_env(cfg, num_envs=1, seed=seed)`` builds the world and its transform chain,
* ``reset``/``step`` move tensordicts through that chain and return numpy values.

Spaces: observation ``Box(-inf, inf, (6,), float32)``, the IBVS state ``[e_x, e_y, e_a, de_x, de_y, de_a]``;
action ``Box(-v_max, v_max, (3,), float32)``, the velocity command ``(v_x, v_y, v_z)`` in m/s. An action of
the wrong shape, NaN/inf or outside the bounds raises ``ValueError`` (never clamped). ``terminated`` is true
when the tracked target's centre leaves the image (that step's reward is ``task.lost_reward``, -100 by
default); ``truncated`` after ``env.max_steps`` steps. Registered as ``TrackingRL/IBVS-v0`` when ``tracking_rl.tasks`` is imported::

    import tracking_rl.tasks  # noqa: F401  (registers the id)
    env = gymnasium.make("TrackingRL/IBVS-v0", overrides=["scene=random_turns"], seed=3)
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

import gymnasium as gym
import numpy as np
import torch
from gymnasium import spaces
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from hydra.initialize import get_gh_backup, restore_gh_from_backup
from omegaconf import DictConfig
from torchrl.envs.utils import step_mdp

import tracking_rl.core.schema  # noqa: F401  (registers the config schema)
from tracking_rl.agents.actor_critic import ActorCriticAgent
from tracking_rl.tasks.base import make_task
from tracking_rl.tasks.ibvs import IBVSTask

ENV_ID = "TrackingRL/IBVS-v0"
CONFIG_DIR = Path(__file__).resolve().parents[2] / "conf"


def compose_config(overrides: Sequence[str] = (), config_name: str = "config") -> DictConfig:
    """Compose ``conf/<config_name>.yaml`` with Hydra ``overrides`` without leaving Hydra initialised.

    Works inside a running Hydra app too: an already-initialised ``GlobalHydra`` is set aside and restored.
    """
    backup = get_gh_backup()
    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(version_base="1.3", config_dir=str(CONFIG_DIR)):
            return compose(config_name=config_name, overrides=list(overrides))
    finally:
        restore_gh_from_backup(backup)


class UAVTrackingGymEnv(gym.Env):
    """One IBVS tracking environment with gymnasium's API, built on ``tracking_rl.tasks.make_env``.

    Args:
        overrides: Hydra override strings applied to ``conf/config.yaml``.
        seed: the seed the environment is built with (``reset(seed=...)`` reseeds).
        render_mode: only ``None`` is supported.
    """

    metadata = {"render_modes": [], "render_fps": 10}

    def __init__(self, overrides: Sequence[str] | None = None, seed: int = 0, render_mode: str | None = None):
        if render_mode is not None:
            raise ValueError(f"render_mode: expected None (no render modes are supported), got {render_mode!r}")
        if isinstance(overrides, str):
            raise TypeError(f"overrides: expected a list of override strings, got the string {overrides!r}")
        self.render_mode = None
        self.overrides = list(overrides or [])
        cfg = compose_config(self.overrides)
        # the velocity command goes in as the actor-critic family's does (normalised to [-1, 1]), whatever cfg.algo
        task = make_task(cfg, action_adapter=ActorCriticAgent.action_adapter)
        if not isinstance(task, IBVSTask):
            raise ValueError(f"task: UAVTrackingGymEnv wraps the UAV servoing tasks (task=ibvs | occlusion), "
                             f"got task={task.name!r}")
        self.cfg = cfg
        self._env = task.make_env(num_envs=1, seed=int(seed))
        base = self._env.base_env
        self.max_steps = int(base.cfg.max_steps)
        space = base.action_spec.space  # physical units; the chain's agents see [-1, 1]
        self._low = space.low.reshape(-1, 3)[0].to(torch.float32)
        self._high = space.high.reshape(-1, 3)[0].to(torch.float32)
        self.action_space = spaces.Box(self._low.numpy().copy(), self._high.numpy().copy(), shape=(3,), dtype=np.float32)
        obs_dim = int(self._env.observation_spec["observation"].shape[-1])
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(obs_dim,), dtype=np.float32)
        self._td = None
        self._closed = False

    # ------------------------------------------------------------------ gymnasium API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        if seed is not None:
            self._env.set_seed(int(seed))
        self._td = self._env.reset()
        return self._obs(self._td), self._info(self._td)

    def step(self, action):
        if self._td is None:
            raise RuntimeError("UAVTrackingGymEnv.step: call reset() before step()")
        act = self._check_action(action)
        td = self._td.clone(False)
        # the DDPG-family chain takes the command normalised to [-1, 1] (NormalizedActionTransform)
        td.set("action", (2.0 * (act - self._low) / (self._high - self._low) - 1.0).unsqueeze(0))
        td = self._env.step(td)
        nxt = td.get("next")
        reward = float(nxt.get("reward").reshape(-1)[0])
        terminated = bool(nxt.get("terminated").reshape(-1)[0])
        truncated = bool(nxt.get("truncated").reshape(-1)[0])
        self._td = step_mdp(td, keep_other=True)
        return self._obs(nxt), reward, terminated, truncated, self._info(nxt)

    def render(self):
        return None

    def close(self):
        if not self._closed:
            self._closed = True
            self._env.close()

    # ------------------------------------------------------------------ helpers
    def _check_action(self, action) -> torch.Tensor:
        try:
            a = np.asarray(action, dtype=np.float32)
        except (TypeError, ValueError) as err:
            raise ValueError(f"action: expected a velocity command of shape (3,), got {action!r}") from err
        if a.shape != (3,):
            raise ValueError(f"action: expected a velocity command of shape (3,), got shape {a.shape}")
        t = torch.from_numpy(a.copy())
        if not torch.isfinite(t).all():
            raise ValueError(f"action: expected a finite velocity command, got {a.tolist()}")
        tol = 1e-5
        if ((t < self._low - tol) | (t > self._high + tol)).any():
            raise ValueError(
                f"action: expected a velocity command within [{self._low.tolist()}, {self._high.tolist()}] m/s, "
                f"got {a.tolist()}"
            )
        return t

    @staticmethod
    def _obs(td) -> np.ndarray:
        return td.get("observation").reshape(-1, 6)[0].detach().cpu().numpy().astype(np.float32, copy=True)

    @staticmethod
    def _info(td) -> dict:
        ibvs = td.get("ibvs")
        info = {
            "step": int(td.get("step_count").reshape(-1)[0]),
            "found": bool(ibvs.get("found").reshape(-1)[0]),
            "lost": bool(ibvs.get("lost").reshape(-1)[0]),
            "target_centre": td.get(("truth", "centre"))[0, 0].detach().cpu().numpy().copy(),
            "uav_position": td.get(("uav", "position"))[0].detach().cpu().numpy().copy(),
        }
        return info


def register() -> None:
    """Register ``TrackingRL/IBVS-v0`` with gymnasium (once: a second call, or a reload, does nothing)."""
    if ENV_ID not in gym.registry:  # re-registering makes gymnasium warn
        # no max_episode_steps: the env truncates itself at env.max_steps, which overrides may change
        gym.register(id=ENV_ID, entry_point=f"{__name__}:UAVTrackingGymEnv")
