"""Stored policies: rebuild a trained agent from a checkpoint, and merge an evaluation's overrides into the
config it was trained with (the evaluation apps' shared part); build a classical controller for a task."""
from __future__ import annotations

from pathlib import Path

from omegaconf import DictConfig, OmegaConf, open_dict

from tracking_rl.agents import classical, make_agent
from tracking_rl.experiment import checkpoint as ckpt
from tracking_rl.tasks import make_env

#: keys of the command line that say where and how to evaluate, not what was trained
EVAL_ONLY = ("checkpoint", "policy", "overwrite")
#: what marks a directory as holding an evaluation already (a failed attempt may be retried in place)
EVAL_OUTPUTS = ("eval.json", "videos")


def merged_config(saved: dict, current: DictConfig, overrides: list[str]) -> DictConfig:
    """The checkpoint's config with every key (or group) named in ``overrides`` taken from ``current``."""
    cfg = OmegaConf.create(saved)
    with open_dict(cfg):
        for item in overrides:
            key = item.split("=", 1)[0].lstrip("+~").split("@")[0]
            if key.startswith("hydra"):
                continue
            value = OmegaConf.select(current, key)
            OmegaConf.update(cfg, key, value, merge=False, force_add=True)
        cfg.checkpoint = current.checkpoint
    return cfg


def load_agent(path: str | Path, cfg: DictConfig | None = None, payload: dict | None = None):
    """Rebuild the agent stored at ``path`` (a ``last.pt`` or ``final.pt``; ``payload`` if already loaded)
    and return ``(agent, cfg)``."""
    payload = ckpt.load(path) if payload is None else payload
    cfg = cfg if cfg is not None else OmegaConf.create(payload["config"])
    env = make_env(cfg, num_envs=1)
    agent = make_agent(cfg.algo, env)
    state = payload["agent"]
    try:
        agent.loss.load_state_dict(state["loss"])
        agent.policy.load_state_dict(state["policy"])
    except (RuntimeError, KeyError) as err:
        raise ValueError(f"checkpoint: {path} does not fit algo={cfg.algo.name} on task={cfg.task.name}: {err}") from err
    env.close()
    return agent, cfg


def classical_policy(cfg: DictConfig, task):
    """``policy=pid | ibvs`` for ``task`` (built with ``classical.action_adapter``): hands a one-env copy of its
    simulator to ``tracking_rl.agents.classical.classical_policy``, which reads what the law needs from it."""
    env = task.make_env(num_envs=1)
    policy = classical.classical_policy(cfg.policy, cfg, env.base_env)
    env.close()
    return policy
