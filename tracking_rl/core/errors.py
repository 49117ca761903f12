"""How the apps end on a user's mistake: one line naming the key, file or line, and exit status 2.

The project's checks raise ``ValueError`` (``envs.config.ConfigError`` among them), ``FileNotFoundError``,
``FileExistsError`` or ``tracking_rl.core.rundir.RunDirError`` with a message that names what is wrong and what was
expected. Inside ``with user_errors():`` such an error is written to the run's log file, printed
to stderr as ``error: <message>``, and the process exits with status 2 instead of printing a traceback; any
other exception is a bug and keeps its traceback. ``HYDRA_FULL_ERROR=1`` keeps every traceback, and in a
multirun the error is raised for the sweep's launcher to report with the job.
"""
from __future__ import annotations

import contextlib
import logging
import os
import sys
from typing import Iterator

from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode

from tracking_rl.core.rundir import RunDirError

log = logging.getLogger("tracking_rl")

USER_ERRORS = (ValueError, FileNotFoundError, FileExistsError, RunDirError)


def _multirun() -> bool:
    return HydraConfig.initialized() and HydraConfig.get().mode == RunMode.MULTIRUN


def _to_log_files(message: str) -> None:
    """The error into the run's log file (Hydra's ``<app>.log``), not a second time onto the terminal."""
    record = log.makeRecord(log.name, logging.ERROR, __file__, 0, "%s", (message,), None)
    for handler in logging.getLogger().handlers:
        if isinstance(handler, logging.FileHandler):
            handler.handle(record)


@contextlib.contextmanager
def user_errors() -> Iterator[None]:
    try:
        yield
    except USER_ERRORS as err:
        if os.environ.get("HYDRA_FULL_ERROR") == "1" or _multirun():
            raise  # a sweep's launcher reports each failed job itself
        message = " ".join(str(err).split("\n"))
        _to_log_files(message)
        print(f"error: {message}", file=sys.stderr, flush=True)
        raise SystemExit(2) from None
