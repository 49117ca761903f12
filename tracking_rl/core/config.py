"""Small helpers for composed configs, shared by every layer: sections, the run directory, and the checks
whose errors name the key (``KEY: expected ..., got VALUE``)."""
from __future__ import annotations

from pathlib import Path
from typing import Any

from hydra.core.hydra_config import HydraConfig
from hydra.utils import get_class
from omegaconf import DictConfig, ListConfig, OmegaConf


class ConfigError(ValueError):
    """A configuration value is unknown, missing or out of range."""


def class_at(target, base: type, key: str) -> type:
    """The class at the import path ``target`` (a config's ``_target_``), which must be a subclass of ``base``;
    ``ConfigError`` naming ``key`` otherwise."""
    try:
        cls = get_class(target)
    except Exception as err:  # Hydra raises ImportError / ValueError variants for a bad path
        raise ConfigError(f"{key}: expected the import path of a {base.__name__} class, got {target!r} ({err})") from err
    if not (isinstance(cls, type) and issubclass(cls, base)):
        raise ConfigError(f"{key}: expected a subclass of {base.__module__}.{base.__name__}, got {target!r}")
    return cls


def section(cfg: DictConfig, key: str) -> dict:
    """``cfg.<key>`` (a dotted key) as a plain dict; ``{}`` when absent (e.g. configs saved before the key existed)."""
    node = OmegaConf.select(cfg, key, default=None)
    return OmegaConf.to_container(node, resolve=True) if node is not None else {}


def run_dir() -> Path:
    """The Hydra run (or sweep job) directory."""
    return Path(HydraConfig.get().runtime.output_dir)


# ---------------------------------------------------------------------------------------------------- checks
def need(cond: bool, key: str, expected: str, value: Any) -> None:
    if not cond:
        raise ConfigError(f"{key}: expected {expected}, got {value!r}")


def get(cfg: DictConfig, key: str):
    value = OmegaConf.select(cfg, key, throw_on_missing=True)
    return OmegaConf.to_container(value, resolve=True) if isinstance(value, (DictConfig, ListConfig)) else value


def positive(cfg, *keys: str) -> None:
    for key in keys:
        v = get(cfg, key)
        need(isinstance(v, int) and not isinstance(v, bool) and v >= 1, key, "a positive integer", v)


def at_least_zero(cfg, *keys: str) -> None:
    for key in keys:
        v = get(cfg, key)
        need(v >= 0, key, "a value >= 0", v)


def in_unit(cfg, *keys: str, what: str = "a value in [0, 1]") -> None:
    for key in keys:
        v = get(cfg, key)
        need(0.0 <= v <= 1.0, key, what, v)


def greater_zero(cfg, *keys: str) -> None:
    for key in keys:
        v = get(cfg, key)
        need(v > 0, key, "a value > 0", v)


def choice(cfg, key: str, choices) -> None:
    v = get(cfg, key)
    need(v in choices, key, "one of " + " | ".join(choices), v)


def pair(cfg, key: str, low: float | None = None) -> None:
    v = get(cfg, key)
    ok = isinstance(v, list) and len(v) == 2 and v[0] <= v[1] and (low is None or v[0] >= low)
    need(ok, key, "a [low, high] pair with low <= high" + (f" and low >= {low}" if low is not None else ""), v)
