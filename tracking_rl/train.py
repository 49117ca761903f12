"""``python -m tracking_rl.train``: one training loop for every task and algorithm (a Hydra app).

collect (TorchRL ``Collector``) -> replay buffer -> ``agent.update`` -> target update -> log / validate /
checkpoint, then a final held-out evaluation that writes ``eval.json`` and the plots (``tracking_rl.experiment.training``).
With ``eval.select=best`` (default) the final evaluation uses the policy that scored best (``objective``) on the
periodic validation episodes (``eval.val_seed``), which are disjoint from the held-out test episodes
(``eval.seed``); ``eval.select=last`` takes the policy as it is at the end. The run directory holds the resolved
config (``.hydra/``), ``metrics.csv``, ``checkpoints/``, ``eval.json`` and PNG plots.

Before Hydra creates the run directory, a ``hydra.run.dir`` / ``hydra.sweep.dir`` given on the command line is
checked (``tracking_rl.core.rundir.check_writable``: a path under a file, a read-only file system, a full disk
end in one line). The app then checks the config's keys, types and ranges (``validate.check_config``, which needs
no torch) and that the logger's package is installed, and takes the run directory's lock
before it imports torch and TorchRL (about 5 s here), so a second process given a directory in use stops at once.
Ctrl-C ends it with one line, where its last checkpoint is and the ``resume=true`` command that continues it, and
exit status 130.
"""
from __future__ import annotations

import re
import shlex
import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

import tracking_rl.core.schema  # noqa: F401  (registers the config schema)
from tracking_rl.core.errors import in_multirun, interrupts, user_errors
from tracking_rl.core.orphan import job
from tracking_rl.core.rundir import RunLock, check_writable
from tracking_rl.experiment.loggers import check_logger
from tracking_rl.experiment.validate import check_config

#: a run or sweep directory given on the command line (``hydra.run.dir=...``, ``++hydra.sweep.dir=...``)
_DIR_ARG = re.compile(r"^\+{0,2}hydra\.(run|sweep)\.dir=(.*)$")
#: arguments the printed ``resume=true`` command replaces
_REPLACED = re.compile(r"^\+{0,2}(resume|overwrite|hydra\.run\.dir|hydra\.sweep\.dir)=")


def check_output_dirs(args: list[str]) -> None:
    """Each run or sweep directory named in ``args`` can be created and written (its part before the first
    ``${...}``, when it has one); else ``RunDirError``, one line naming the path and the cause."""
    multirun = any(a in ("-m", "--multirun") for a in args)
    for arg in args:
        m = _DIR_ARG.match(arg)
        if m is None or (m.group(1) == "sweep") != multirun:
            continue
        value = m.group(2).strip("'\"")
        if "${" in value:  # an interpolation (${now:...}): the directory above it
            value = value.split("${", 1)[0].rpartition("/")[0]
        if value:
            check_writable(value, f"hydra.{m.group(1)}.dir")


def how_to_continue(out: Path) -> str:
    """Where the interrupted run's last checkpoint is, and the command that continues it."""
    last = out / "checkpoints" / "last.pt"
    if in_multirun():
        sweep = HydraConfig.get().sweep.dir
        return (f"{out}: the last checkpoint is {last}; continue the sweep with its command and "
                f"hydra.sweep.dir={sweep} resume=true" if last.is_file() else
                f"{out} holds no checkpoint yet; the sweep's command with hydra.sweep.dir={sweep} resume=true "
                "starts it again")
    args = [a for a in sys.argv[1:] if not _REPLACED.match(a)] + [f"hydra.run.dir={out}"]
    if last.is_file():
        return f"the last checkpoint is {last}; continue with: python -m tracking_rl.train {shlex.join(args + ['resume=true'])}"
    return f"{out} holds no checkpoint yet; start it again with: python -m tracking_rl.train {shlex.join(args)}"


@hydra.main(config_path="../conf", config_name="config", version_base="1.3")
def _app(cfg: DictConfig) -> float:
    with job():  # a parallel sweep's worker stops with its sweep (tracking_rl/core/orphan.py)
        out = Path(HydraConfig.get().runtime.output_dir)
        with interrupts(lambda: how_to_continue(out)), user_errors():
            check_config(cfg)  # keys, types, ranges: before torch loads (validate's first stage)
            check_logger(cfg)  # before the directory is claimed: a missing package leaves it as it was
            with RunLock(out):
                from tracking_rl.experiment.training import train  # lazy: start-up time (torch loads after the lock)

                results = train(cfg, out)
    return float(results[cfg.objective])


def main() -> None:
    """The app: the command line's run or sweep directory checked, then Hydra (``_app``)."""
    with user_errors():
        check_output_dirs(sys.argv[1:])
    _app()


if __name__ == "__main__":
    main()
