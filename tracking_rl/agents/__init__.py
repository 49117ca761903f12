"""Agents, one class per algorithm family (chosen by ``algo._target_``), replay buffers, networks and the
scripted references."""
from __future__ import annotations

from hydra.utils import get_class
from omegaconf import DictConfig

from tracking_rl.agents.base import Agent
from tracking_rl.core.config import ConfigError


def agent_class(algo: DictConfig) -> type[Agent]:
    """The family class an ``algo`` config names with ``_target_`` (e.g. ``tracking_rl.agents.value.ValueAgent``)."""
    target = algo.get("_target_")
    try:
        cls = get_class(target)
    except Exception as err:  # Hydra raises ImportError / ValueError variants for a bad path
        raise ConfigError(f"algo._target_: expected the import path of an Agent class, got {target!r} ({err})") from err
    if not (isinstance(cls, type) and issubclass(cls, Agent)):
        raise ConfigError(f"algo._target_: expected a subclass of tracking_rl.agents.base.Agent, got {target!r}")
    return cls


def make_agent(algo: DictConfig, env) -> Agent:
    """Build the agent ``algo`` names for ``env``'s specs."""
    return agent_class(algo).from_env(algo, env)


__all__ = ["Agent", "agent_class", "make_agent"]
