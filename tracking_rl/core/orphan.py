"""A worker of a local parallel sweep ends when the sweep does.

joblib's loky workers (``hydra/launcher=parallel``) outlive their parent: stop the ``python -m tracking_rl.train -m``
process alone (``kill PID``, a closed terminal, an out-of-memory kill) and its workers go on training and writing
into the sweep directory, with nobody to collect their results. :func:`end_with_parent`, called as a job starts
(or :func:`job`, around the whole job), watches the parent from a daemon thread, in a worker process only
(``multiprocessing.parent_process()`` is set in a loky worker; a single run, an in-process sweep job and a SLURM job
are left alone), every ``poll_s`` (0.5 s). Once the parent is gone (the worker has been re-parented), a job that is
running gets a ``KeyboardInterrupt``, as on Ctrl-C: it stops where it is, its run lock is released, and its last
checkpoint continues with ``resume=true``. The worker ends (``os._exit``) as soon as the job has unwound: when no
:func:`job` block is running and no run directory is held (``tracking_rl.core.rundir.held``), so a fraction of a
second after training stops; a job that does not unwind within ``grace_s`` (10 s) is ended all the same. Left to
itself, loky's loop would wait for the next job of a parent that is gone. A loky worker ignores SIGINT (Ctrl-C is
its parent's to handle), so the interrupt comes as SIGUSR1, whose handler this installs.
"""
from __future__ import annotations

import _thread
import contextlib
import multiprocessing
import os
import signal
import threading
import time
from typing import Iterator

from tracking_rl.core.rundir import held

#: the exit status of a worker the watchdog ends (128 + SIGINT, as after Ctrl-C)
EXIT_STATUS = 130
_watching = False
_jobs = 0  # job() blocks running in this process


def _interrupted(signum, frame):
    raise KeyboardInterrupt("the sweep's parent process is gone (tracking_rl/core/orphan.py)")


def _busy() -> bool:
    return _jobs > 0 or bool(held())


def end_with_parent(poll_s: float = 0.5, grace_s: float = 10.0) -> bool:
    """Start the watchdog in a worker process (once per process, from its main thread); ``True`` if it watches."""
    global _watching
    if _watching or multiprocessing.parent_process() is None:
        return _watching
    parent = os.getppid()
    signal.signal(signal.SIGUSR1, _interrupted)

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(poll_s)
        if _busy():
            _thread.interrupt_main(signal.SIGUSR1)
            deadline = time.monotonic() + grace_s
            while _busy() and time.monotonic() < deadline:
                time.sleep(0.02)
        os._exit(EXIT_STATUS)

    threading.Thread(target=watch, name="end-with-parent", daemon=True).start()
    _watching = True
    return True


@contextlib.contextmanager
def job() -> Iterator[None]:
    """One job of this process (``end_with_parent`` included): while it runs, a watchdog that finds the parent gone
    interrupts it and waits for the block to end (its error line printed, its log written) before it exits."""
    global _jobs
    end_with_parent()
    _jobs += 1
    try:
        yield
    finally:
        _jobs -= 1
