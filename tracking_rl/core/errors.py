"""How the apps end on a user's mistake: one line naming the key, file or line, and exit status 2; and on Ctrl-C.

The project's checks raise ``ValueError`` (``envs.config.ConfigError`` among them), ``FileNotFoundError``,
``FileExistsError`` or ``tracking_rl.core.rundir.RunDirError`` with a message that names what is wrong and what was
expected; a file operation that the file system refuses (a path under a file, a read-only file system, a refused
permission, a full disk: ``rundir.DISK_ERRNOS``) raises an ``OSError``, described in one line naming the path and
the cause (``rundir.describe_os_error``, prefixed with ``hydra.run.dir`` / ``hydra.sweep.dir`` for a file of the
run). Inside ``with user_errors():`` such an error is written to the run's log file, printed to stderr as
``error: <message>``, and the process exits with status 2 instead of printing a traceback; any other exception is
a bug and keeps its traceback. ``HYDRA_FULL_ERROR=1`` keeps every traceback, and in a multirun the error goes into
the job's log and is raised for the sweep's launcher to report with the job. A process writes into no log of a
directory that another process holds (``rundir.may_write``): a second run refused a busy directory leaves the
running one's log alone.

``with interrupts(describe):`` ends a ``KeyboardInterrupt`` (Ctrl-C, or a parallel sweep's parent gone:
``tracking_rl.core.orphan``) with one line, ``interrupted: <describe()>``, on stderr and in the log, and exit
status 130 (128 + SIGINT), instead of the traceback.
"""
from __future__ import annotations

import contextlib
import errno
import logging
import os
import sys
from pathlib import Path
from typing import Callable, Iterator

from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode

from tracking_rl.core.rundir import DISK_ERRNOS, RunDirError, describe_os_error, may_write

log = logging.getLogger("tracking_rl")

USER_ERRORS = (ValueError, FileNotFoundError, FileExistsError, RunDirError)
#: the exit status after Ctrl-C (128 + SIGINT, as a shell reports a process SIGINT ended)
INTERRUPTED = 130


def in_multirun() -> bool:
    return HydraConfig.initialized() and HydraConfig.get().mode == RunMode.MULTIRUN


def _full_error() -> bool:
    return os.environ.get("HYDRA_FULL_ERROR") == "1"


def _to_log_files(message: str, level: int = logging.ERROR) -> None:
    """The message into the run's log file (Hydra's ``<app>.log``), not a second time onto the terminal; not into
    the log of a directory another process holds (``rundir.may_write``)."""
    record = log.makeRecord(log.name, level, __file__, 0, "%s", (message,), None)
    for handler in logging.getLogger().handlers:
        if isinstance(handler, logging.FileHandler) and may_write(Path(handler.baseFilename).parent):
            handler.handle(record)


def _describe(err: OSError) -> str:
    """A refused file operation in one line; a file of the run directory is named after its key."""
    out = Path(HydraConfig.get().runtime.output_dir) if HydraConfig.initialized() else None
    line = describe_os_error(err, out)  # a failed write names no file: the run directory it wrote into
    if out is not None:
        with contextlib.suppress(OSError, ValueError):
            Path(os.path.abspath(err.filename or out)).relative_to(os.path.abspath(out))
            line = f"hydra.{'sweep' if in_multirun() else 'run'}.dir: {line}"
    if err.errno in (errno.ENOSPC, getattr(errno, "EDQUOT", errno.ENOSPC)):
        line += "; free some space, then run the same command again (with resume=true once the run has a checkpoint)"
    return line


@contextlib.contextmanager
def user_errors() -> Iterator[None]:
    try:
        yield
    except (*USER_ERRORS, OSError) as err:
        if not isinstance(err, USER_ERRORS) and err.errno not in DISK_ERRNOS:
            raise  # an OSError of the program, not of the user's input: a bug, with its traceback
        if _full_error():
            raise
        message = " ".join((str(err) if isinstance(err, USER_ERRORS) else _describe(err)).split("\n"))
        _to_log_files(message)
        if in_multirun():
            raise  # a sweep's launcher reports each failed job itself; the job's log has the line
        print(f"error: {message}", file=sys.stderr, flush=True)
        raise SystemExit(2) from None


@contextlib.contextmanager
def interrupts(describe: Callable[[], str]) -> Iterator[None]:
    """A ``KeyboardInterrupt`` ends the process with ``interrupted: <describe()>`` (stderr and log) and status 130."""
    try:
        yield
    except KeyboardInterrupt:
        if _full_error():
            raise
        message = f"interrupted: {describe()}"
        _to_log_files(message, logging.WARNING)
        print(message, file=sys.stderr, flush=True)
        raise SystemExit(INTERRUPTED) from None
