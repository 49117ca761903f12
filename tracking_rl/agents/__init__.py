"""Agents, one class per algorithm family (chosen by ``algo._target_``), replay buffers, networks and the
scripted references."""
from __future__ import annotations

from omegaconf import DictConfig

from tracking_rl.agents.base import Agent
from tracking_rl.core.config import class_at


def agent_class(algo: DictConfig) -> type[Agent]:
    """The family class an ``algo`` config names with ``_target_`` (e.g. ``tracking_rl.agents.value.ValueAgent``)."""
    return class_at(algo.get("_target_"), Agent, "algo._target_")


def make_agent(algo: DictConfig, env, compile: bool = False) -> Agent:
    """Build the agent ``algo`` names for ``env``'s specs; ``compile``: ``torch.compile`` its gradient steps
    (``optim.compile``, :meth:`Agent.compile`)."""
    agent = agent_class(algo).from_env(algo, env)
    if compile:
        agent.compile()
    return agent


__all__ = ["Agent", "agent_class", "make_agent"]
