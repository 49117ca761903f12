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
   deleted first, for scripts that mean it). The error names the directory and the ways on. With ``results``
   (the train app: ``checkpoints/last.pt``, ``eval.json``), a directory holding none of them is not a run: one
   that failed or was killed before its first checkpoint has nothing to resume and no result, so its leftovers
   are deleted (with a warning naming them) and the same command starts it again.
3. **Hydra's files.** The configs set ``hydra.output_subdir: null``, because Hydra writes ``.hydra/`` before
   the app runs, i.e. before the lock could be taken; ``open_run`` writes ``.hydra/config.yaml``,
   ``hydra.yaml`` and ``overrides.yaml`` itself (atomically) once the directory is its own.
4. **Unwritable directories.** ``check_writable`` (the train app runs it on ``hydra.run.dir`` / ``hydra.sweep.dir``
   before Hydra creates anything) and ``describe_os_error`` turn a path under a file, a read-only file system, a
   permission refusal or a full disk into one line naming the path and the cause.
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
TRAIN_OUTPUTS = (".hydra/config.yaml", "checkpoints", "metrics.csv", "timing.json", "eval.json")
#: what a training run leaves that is worth keeping: a checkpoint to resume, a result. A directory with neither
#: holds a run that stopped before its first checkpoint, and the same command may start it again
TRAIN_RESULTS = ("checkpoints/last.pt", "eval.json")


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
#: every lock this process has held (a process writes into no directory it has not held: its error line into the
#: log of a run another process holds, say)
_EVER_HELD: set[Path] = set()


def held() -> list[Path]:
    """The lock files this process holds now."""
    return list(_HELD)


def may_write(directory: str | Path) -> bool:
    """Whether this process may write into ``directory`` (its log file, say): it has held the directory, or no
    process holds it now."""
    directory = Path(directory).resolve()
    if directory / LOCK in _EVER_HELD:
        return True
    try:
        fd = os.open(directory / LOCK, os.O_RDONLY)
    except OSError:  # no lock file: nobody ever held it
        return True
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except OSError:
        return False  # held by another process
    else:
        fcntl.flock(fd, fcntl.LOCK_UN)
        return True
    finally:
        os.close(fd)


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
        _EVER_HELD.add(key)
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


def clear_failed_start(directory: Path, outputs: Iterable[str], results: Iterable[str]) -> list[str]:
    """Delete ``outputs`` from ``directory`` when it holds none of ``results`` (a run that stopped before its first
    checkpoint: nothing to resume, no result), with a warning naming them; returns what was deleted."""
    if existing_outputs(directory, results):
        return []
    found = existing_outputs(directory, outputs)
    for name in found:
        path = directory / name
        shutil.rmtree(path) if path.is_dir() and not path.is_symlink() else path.unlink()
    if found:
        log.warning("run directory %s: the run there stopped before its first checkpoint (no %s); deleted what it "
                    "left (%s) and starting it again", directory, ", no ".join(results), ", ".join(found))
    return found


@contextlib.contextmanager
def open_run(out: str | Path, cfg: DictConfig, *, outputs: Iterable[str] = TRAIN_OUTPUTS, resume: bool,
             overwrite: bool, write_config: bool = True, resumable: bool = True,
             results: Iterable[str] | None = None) -> Iterator[Path]:
    """Hold ``out`` for this process while the block runs (see the module docstring); yields ``out``.

    ``write_config=False``: the caller writes ``.hydra/`` (``write_hydra_files``) itself, once it has checked
    what it resumes, so a refused resumption leaves the run's recorded config as it was. ``resumable=False``: an
    app without ``resume`` (the evaluations), whose refusal does not suggest it. ``results``: the outputs that make
    a directory hold a run; without any of them the other ``outputs`` are the leftovers of a start that failed,
    deleted (not with ``resume``, whose caller checks what there is to resume)."""
    out = Path(out)
    if resume and overwrite:
        raise RunDirError("resume=true and overwrite=true: pass one of them (continue the run, or replace it)")
    with RunLock(out):
        for tmp in remove_stale_temporaries(out):
            log.info("removed %s, left by a writer that was killed", tmp)
        if results is not None and not resume and not overwrite:
            clear_failed_start(out, outputs, results)
        found = existing_outputs(out, outputs)
        if found and not resume:
            if not overwrite:
                hint = "continue it with resume=true, or write" if resumable else "write it"
                raise RunDirError(
                    f"run directory {out} already holds a run ({', '.join(found)}); {hint} to a new directory "
                    "(hydra.run.dir=...); overwrite=true replaces it")
            log.warning("overwrite=true: deleting the previous run's outputs in %s: %s", out,
                        ", ".join(clear_outputs(out)))
        if write_config:
            write_hydra_files(out, cfg)
        yield out


# ---------------------------------------------------------------------------------------------- unwritable paths
def _mount_of(path: Path) -> str:
    """The file system holding ``path``, in words: ``tmpfs mounted at /mnt``, ``/dev/sda1 (ext4 mounted at /)``."""
    real = os.path.realpath(path)
    best = None
    try:
        with open("/proc/self/mountinfo", encoding="utf-8") as f:
            for line in f:
                left, _, right = line.partition(" - ")
                point = left.split()[4].replace("\\040", " ").replace("\\011", "\t").replace("\\134", "\\")
                fstype, source = right.split()[:2]
                inside = real == point or real.startswith(point.rstrip("/") + "/")
                if inside and (best is None or len(point) >= len(best[0])):
                    best = (point, fstype, source)
    except (OSError, IndexError, ValueError):  # no /proc (not Linux): the device numbers
        best = None
    if best is None:
        try:
            dev = os.stat(real).st_dev
        except OSError:
            return "its device"
        return f"device {os.major(dev)}:{os.minor(dev)}"
    point, fstype, source = best
    return f"{fstype} mounted at {point}" if source == fstype else f"{source} ({fstype} mounted at {point})"


def _existing_ancestor(path: Path) -> Path:
    while not os.path.lexists(path) and path != path.parent:
        path = path.parent
    return path


#: the errors of a file operation that are the user's to fix (the file system and the path, not the program)
DISK_ERRNOS = frozenset(e for e in (errno.ENOTDIR, errno.EROFS, errno.EACCES, errno.EPERM, errno.ENOSPC,
                                    getattr(errno, "EDQUOT", None)) if e is not None)


def describe_os_error(err: OSError, path: str | Path | None = None) -> str:
    """``<path>: <cause>``, one line, for the ``OSError`` of a file operation: a path under a file (ENOTDIR) or that
    is a file, a read-only file system (EROFS), a refused permission (EACCES, EPERM), a full disk or quota (ENOSPC,
    EDQUOT, with the file system that is full). ``path``: where the operation wrote, for an error that names no
    file (a failed ``write`` names none)."""
    path = Path(err.filename) if err.filename else Path(path) if path is not None else None
    where = _existing_ancestor(path if path is not None else Path.cwd())
    code = err.errno
    if code == errno.ENOTDIR and path is not None:
        blocker = next((p for p in path.parents if os.path.lexists(p) and not os.path.isdir(p)), None)
        cause = f"{blocker} is a file, not a directory" if blocker is not None else "not a directory"
    elif code == errno.EEXIST and path is not None and os.path.lexists(path) and not os.path.isdir(path):
        cause = "a file, not a directory"
    elif code == errno.ENOSPC:
        cause = f"no space left on {_mount_of(where)}"
    elif code == getattr(errno, "EDQUOT", None):
        cause = f"disk quota exceeded on {_mount_of(where)}"
    elif code == errno.EROFS:
        cause = f"read-only file system ({_mount_of(where)})"
    elif code in (errno.EACCES, errno.EPERM):
        cause = "permission denied"
    else:
        cause = (err.strerror or str(err)).lower()
    return f"{path}: {cause}" if path is not None else cause


def check_writable(path: str | Path, key: str) -> None:
    """Check that the directory ``path`` (the value of config key ``key``) can be created and written, before
    anything is: else ``RunDirError``, one line naming the path and the cause. Writes nothing (not even into a
    directory another process holds): it asks the file system about ``path``, or about its nearest existing
    ancestor, where creating it writes: a file in the way, a read-only mount, no write permission, no free block
    or inode."""
    target = Path(os.path.abspath(path))
    expected = "expected a directory this process can create and write"
    base = _existing_ancestor(target)
    if not os.path.isdir(base):
        what = "a file" if os.path.isfile(base) else "a dangling link or a special file"
        cause = f"{base} is {what}, not a directory" if base != target else f"{what}, not a directory"
        raise RunDirError(f"{key}: {target}: {cause}; {expected}")
    code = None
    try:
        fs = os.statvfs(base)
    except OSError as err:
        code = err.errno
    else:
        if fs.f_flag & os.ST_RDONLY:
            code = errno.EROFS
        elif not os.access(base, os.W_OK | os.X_OK):
            code = errno.EACCES
        elif (fs.f_bfree if os.geteuid() == 0 else fs.f_bavail) == 0 or (fs.f_files and fs.f_favail == 0):
            code = errno.ENOSPC  # no free block (root may use the reserved ones) or no free inode
    if code is not None:
        cause = describe_os_error(OSError(code, os.strerror(code), str(base))).split(": ", 1)[1]
        raise RunDirError(f"{key}: {target}: {cause}; {expected}")
