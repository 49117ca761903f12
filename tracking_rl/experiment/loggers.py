"""``metrics.csv`` (always) plus, by ``logger.backend``, a TorchRL logger (tensorboard, wandb, mlflow).

``metrics.csv`` has one row per log step; columns are the union of every row's keys, so evaluation and
loss columns appear once they exist. On resume the rows past the checkpoint's frame count are dropped,
so the file matches an uninterrupted run's.

A TorchRL logger needs its package (``tensorboard``: the ``tensorboard`` extra; ``wandb``, ``mlflow``: their own):
:func:`check_logger` names what to install, at start-up (the train app runs it before it claims the run directory,
and ``validate`` again), instead of the logger's traceback halfway into the run.
"""
from __future__ import annotations

import csv
import importlib.util
import math
from pathlib import Path

from tracking_rl.core import atomic
from tracking_rl.core.config import ConfigError
from tracking_rl.core.schema import LOGGER_BACKENDS

#: logger.backend -> (the package its TorchRL logger imports, how to install it)
LOGGER_PACKAGES = {
    "tensorboard": ("tensorboard", "pip install 'tracking-rl[tensorboard]'"),
    "wandb": ("wandb", "pip install wandb"),
    "mlflow": ("mlflow", "pip install mlflow"),
}


def _installed(backend: str) -> bool:
    return backend not in LOGGER_PACKAGES or importlib.util.find_spec(LOGGER_PACKAGES[backend][0]) is not None


def check_logger(cfg) -> None:
    """``ConfigError`` naming ``logger.backend`` and what to install when the logger's package is missing."""
    backend = cfg.logger.backend
    if backend in LOGGER_PACKAGES and not _installed(backend):
        package, install = LOGGER_PACKAGES[backend]
        others = " | ".join(b for b in LOGGER_BACKENDS if b != backend and _installed(b))
        raise ConfigError(f"logger.backend: expected a logger whose package is installed, got {backend!r}: the "
                          f"{package} package is not installed here ({install}), or choose another logger "
                          f"(logger={others})")


class MetricsLog:
    def __init__(self, out: Path, cfg, start_frames: int = 0):
        self.path = Path(out) / "metrics.csv"
        self.rows: list[dict] = []
        if start_frames > 0 and self.path.is_file():
            with self.path.open(newline="") as f:
                self.rows = [r for r in csv.DictReader(f) if float(r["frames"]) <= start_frames]
        backend = cfg.logger.backend
        self.logger = None
        if backend not in ("csv", "none"):
            from torchrl.record.loggers import get_logger  # lazy: the train app checks loggers before torch loads

            self.logger = get_logger(backend, logger_name=str(out), experiment_name=cfg.logger.project)
        self._flush()

    def write(self, row: dict) -> None:
        self.rows.append(dict(row))
        if self.logger is not None:
            step = int(row["frames"])
            for k, v in row.items():
                if k != "frames" and isinstance(v, (int, float)) and not math.isnan(v):
                    self.logger.log_scalar(k, float(v), step=step)
        self._flush()

    def _flush(self) -> None:
        columns: list[str] = []
        for r in self.rows:
            columns += [k for k in r if k not in columns]
        with atomic.writing(self.path) as tmp, tmp.open("w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=columns or ["frames"])
            w.writeheader()
            for r in self.rows:
                w.writerow({k: _fmt(r.get(k, "")) for k in columns})

    def close(self) -> None:
        self._flush()


def _fmt(v):
    return repr(v) if isinstance(v, float) else v
