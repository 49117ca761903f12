"""Config helpers: validation with errors that name the key, and the run directory."""
from __future__ import annotations

from pathlib import Path

from omegaconf import DictConfig

from envs.config import ConfigError


def section(cfg: DictConfig, key: str) -> dict:
    """``cfg.<key>`` (a dotted key) as a plain dict; ``{}`` when absent (e.g. configs saved before the key existed)."""
    from omegaconf import OmegaConf

    node = OmegaConf.select(cfg, key, default=None)
    return OmegaConf.to_container(node, resolve=True) if node is not None else {}


def run_dir() -> Path:
    """The Hydra run (or sweep job) directory."""
    from hydra.core.hydra_config import HydraConfig

    return Path(HydraConfig.get().runtime.output_dir)


def _positive_int(cfg: DictConfig, key: str) -> None:
    node, name = cfg, key
    for part in key.split(".")[:-1]:
        node = node[part]
    name = key.split(".")[-1]
    value = node[name]
    if not isinstance(value, int) or isinstance(value, bool) or value < 1:
        raise ConfigError(f"{key}: expected a positive integer, got {value!r}")


def validate(cfg: DictConfig) -> None:
    """Check the keys the training loop reads before anything is built."""
    for key in ("env.num_envs", "collector.total_frames", "collector.frames_per_batch", "optim.batch_size",
                "optim.updates_per_batch", "eval.episodes", "eval.every_frames", "checkpointing.every_frames",
                "log.every_batches", "threads"):
        _positive_int(cfg, key)
    if not 0.0 <= float(cfg.algo.gamma) <= 1.0:
        raise ConfigError(f"algo.gamma: expected a discount in [0, 1], got {cfg.algo.gamma}")
    if cfg.algo.family == "dqn":
        for key in ("eps_init", "eps_end"):
            if not 0.0 <= float(cfg.algo[key]) <= 1.0:
                raise ConfigError(f"algo.{key}: expected a probability in [0, 1], got {cfg.algo[key]}")
    if cfg.eval.select not in ("best", "last"):
        raise ConfigError(f"eval.select: expected 'best' or 'last', got {cfg.eval.select!r}")
    if cfg.objective is None:
        raise ConfigError("objective: expected an eval.json key for sweepers to optimise, got null")
