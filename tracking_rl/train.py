"""``python -m tracking_rl.train``: one training loop for every task and algorithm (a Hydra app).

collect (TorchRL ``Collector``) -> replay buffer -> ``agent.update`` -> target update -> log / validate /
checkpoint, then a final held-out evaluation that writes ``eval.json`` and the plots (``tracking_rl.experiment.training``).
With ``eval.select=best`` (default) the final evaluation uses the policy that scored best (``objective``) on the
periodic validation episodes (``eval.val_seed``), which are disjoint from the held-out test episodes
(``eval.seed``); ``eval.select=last`` takes the policy as it is at the end. The run directory holds the resolved
config (``.hydra/``), ``metrics.csv``, ``checkpoints/``, ``eval.json`` and PNG plots.

The app takes the run directory's lock before it imports torch and TorchRL (about 5 s here), so a second process
given a directory in use stops at once.
"""
from __future__ import annotations

from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

import tracking_rl.core.schema  # noqa: F401  (registers the config schema)
from tracking_rl.core.errors import user_errors
from tracking_rl.core.orphan import end_with_parent
from tracking_rl.core.rundir import RunLock


@hydra.main(config_path="../conf", config_name="config", version_base="1.3")
def main(cfg: DictConfig) -> float:
    end_with_parent()  # a parallel sweep's worker stops with its sweep (tracking_rl/core/orphan.py)
    out = Path(HydraConfig.get().runtime.output_dir)
    with user_errors(), RunLock(out):
        from tracking_rl.experiment.training import train  # lazy: start-up time (torch loads after the lock)

        results = train(cfg, out)
    return float(results[cfg.objective])


if __name__ == "__main__":
    main()
