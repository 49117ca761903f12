"""Run directories: one writer at a time, and nothing a user ran is silently replaced.

``open_run(out, cfg, ...)`` (a context manager) is how every app that writes results into a run directory
starts:

1. **Lock.** ``<out>/.lock`` is held with ``flock`` for the life of the process (the kernel drops it when the
   process dies, however it dies). A second process opening the directory stops at once with
   ``RunDirInUse`` naming the directory and the holder's process id. The file keeps the holder's pid while it
   runs and is emptied on a clean exit, so a pid found in an unlocked file is a stale lock: its process is
   gone, and the lock is taken over with a warning.
2. **No overwriting.** A directory that already holds a run's outputs (``outputs`` names them per app) is
   refused unless ``resume`` (the caller continues it) or ``overwrite`` (``overwrite=true``: the old outputs are
   deleted first, for scripts that mean it). The error names the directory and the ways on.
3. **Hydra's files.** The configs set ``hydra.output_subdir: null``, because Hydra writes ``.hydra/`` before
   the app runs, i.e. before the lock could be taken; ``open_run`` writes ``.hydra/config.yaml``,
   ``hydra.yaml`` and ``overrides.yaml`` itself (atomically) once the directory is its own.
"""
from __future__ import annotations

import contextlib
import errno
import fcntl
import logging
import os
import shutil
from pathlib import Path
from typing import Iterable, Iterator

from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from tracking_rl.core import atomic

log = logging.getLogger("tracking_rl.core.rundir")

LOCK = ".lock"
REPORT_LOCK = ".report.lock"  # tracking_rl.report writing into a run or sweep directory
#: what marks a directory as holding a training run (finished or started)
TRAIN_OUTPUTS = (".hydra/config.yaml", "checkpoints", "metrics.csv", "eval.json")


class RunDirError(RuntimeError):
    """A run directory cannot be used as asked."""


class RunDirInUse(RunDirError):
    """Another live process holds the run directory."""


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # pragma: no cover - someone else's process
        return True
    return True


#: locks this process holds, by path, with their nesting depth (an app takes the lock before the library it calls
#: takes it again: ``flock`` would refuse a second descriptor of the same process)
_HELD: dict[Path, int] = {}


class RunLock:
    """``flock`` on ``<directory>/.lock`` holding this process's id (see the module docstring); re-entrant within
    one process."""

    def __init__(self, directory: str | Path, name: str = LOCK):
        self.directory = Path(directory)
        self.path = self.directory / name
        self.fd: int | None = None
        self.nested = False

    def acquire(self) -> "RunLock":
        key = self.path.resolve()
        if key in _HELD:
            _HELD[key] += 1
            self.nested = True
            return self
        self.directory.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as err:
            holder = os.pread(fd, 64, 0).decode(errors="replace").strip() or "unknown"
            os.close(fd)
            if err.errno in (errno.EAGAIN, errno.EACCES):
                raise RunDirInUse(
                    f"run directory {self.directory} is in use by process {holder} (lock {self.path}); wait for it to "
                    "end, or choose another directory (hydra.run.dir=...)") from None
            raise
        previous = os.pread(fd, 64, 0).decode(errors="replace").strip()
        if previous and previous != str(os.getpid()):
            alive = previous.isdigit() and _pid_alive(int(previous))
            log.warning("run directory %s: taking over the stale lock of process %s (%s)", self.directory, previous,
                        "that pid now belongs to another process" if alive else "it is gone")
        os.ftruncate(fd, 0)
        os.pwrite(fd, str(os.getpid()).encode(), 0)
        os.fsync(fd)
        self.fd = fd
        _HELD[key] = 1
        return self

    def release(self) -> None:
        key = self.path.resolve()
        if self.nested:
            _HELD[key] -= 1
            self.nested = False
            return
        if self.fd is None:
            return
        _HELD.pop(key, None)
        try:
            os.ftruncate(self.fd, 0)  # a clean exit: no stale pid left behind
            fcntl.flock(self.fd, fcntl.LOCK_UN)
        finally:
            os.close(self.fd)
            self.fd = None

    def __enter__(self) -> "RunLock":
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()


def existing_outputs(directory: Path, outputs: Iterable[str]) -> list[str]:
    return [name for name in outputs if (directory / name).exists()]


def clear_outputs(directory: Path, keep: Iterable[str] = ()) -> list[str]:
    """Delete everything in ``directory`` but the lock, log files and ``keep``; returns what was deleted."""
    keep = {LOCK, REPORT_LOCK, *keep}
    gone = []
    for entry in sorted(directory.iterdir()):
        if entry.name in keep or entry.suffix == ".log":
            continue
        shutil.rmtree(entry) if entry.is_dir() and not entry.is_symlink() else entry.unlink()
        gone.append(entry.name)
    return gone


def remove_stale_temporaries(directory: Path) -> list[Path]:
    """Delete the temporary files (``tracking_rl.core.atomic``'s ``.<name>.<pid>.<random>.tmp``) that writers killed
    mid-write left under ``directory``: those whose process is gone. Returns them."""
    gone = []
    for tmp in directory.rglob(".*.tmp"):
        parts = tmp.name.rsplit(".", 3)  # [".<name>", "<pid>", "<random>", "tmp"]
        if len(parts) == 4 and parts[1].isdigit() and not _pid_alive(int(parts[1])):
            tmp.unlink(missing_ok=True)
            gone.append(tmp)
    return gone


def write_hydra_files(directory: Path, cfg: DictConfig) -> None:
    """What Hydra writes into ``<run>/.hydra/`` (``config.yaml``, ``hydra.yaml``, ``overrides.yaml``), written
    atomically, when a Hydra app is running (nothing otherwise)."""
    if not HydraConfig.initialized():
        return
    hydra_cfg = HydraConfig.get()
    target = directory / ".hydra"
    atomic.write_text(target / "config.yaml", OmegaConf.to_yaml(cfg))
    atomic.write_text(target / "hydra.yaml", OmegaConf.to_yaml(OmegaConf.create({"hydra": hydra_cfg})))
    atomic.write_text(target / "overrides.yaml", OmegaConf.to_yaml(hydra_cfg.overrides.task))


@contextlib.contextmanager
def open_run(out: str | Path, cfg: DictConfig, *, outputs: Iterable[str] = TRAIN_OUTPUTS, resume: bool = False,
             overwrite: bool = False, write_config: bool = True) -> Iterator[Path]:
    """Hold ``out`` for this process while the block runs (see the module docstring); yields ``out``.

    ``write_config=False``: the caller writes ``.hydra/`` (``write_hydra_files``) itself, once it has checked
    what it resumes, so a refused resumption leaves the run's recorded config as it was."""
    out = Path(out)
    if resume and overwrite:
        raise RunDirError("resume=true and overwrite=true: pass one of them (continue the run, or replace it)")
    with RunLock(out):
        for tmp in remove_stale_temporaries(out):
            log.info("removed %s, left by a writer that was killed", tmp)
        found = existing_outputs(out, outputs)
        if found and not resume:
            if not overwrite:
                raise RunDirError(
                    f"run directory {out} already holds a run ({', '.join(found)}); continue it with resume=true, "
                    "or write to a new directory (hydra.run.dir=...); overwrite=true replaces it")
            log.warning("overwrite=true: deleting the previous run's outputs in %s: %s", out,
                        ", ".join(clear_outputs(out)))
        if write_config:
            write_hydra_files(out, cfg)
        yield out
