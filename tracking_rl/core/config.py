"""Small helpers for composed configs, shared by every layer."""
from __future__ import annotations

from pathlib import Path

from omegaconf import DictConfig, OmegaConf


def section(cfg: DictConfig, key: str) -> dict:
    """``cfg.<key>`` (a dotted key) as a plain dict; ``{}`` when absent (e.g. configs saved before the key existed)."""
    node = OmegaConf.select(cfg, key, default=None)
    return OmegaConf.to_container(node, resolve=True) if node is not None else {}


def run_dir() -> Path:
    """The Hydra run (or sweep job) directory."""
    from hydra.core.hydra_config import HydraConfig

    return Path(HydraConfig.get().runtime.output_dir)
