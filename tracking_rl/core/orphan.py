"""A worker of a local parallel sweep ends when the sweep does.

joblib's loky workers (``hydra/launcher=parallel``) outlive their parent: stop the ``python -m tracking_rl.train -m``
process alone (``kill PID``, a closed terminal, an out-of-memory kill) and its workers go on training and writing
into the sweep directory, with nobody to collect their results. :func:`end_with_parent`, called as a job starts,
watches the parent from a daemon thread, in a worker process only (``multiprocessing.parent_process()`` is set in a
loky worker; a single run, an in-process sweep job and a SLURM job are left alone). Once the parent is gone (the
worker has been re-parented), the job gets a ``KeyboardInterrupt``, as on Ctrl-C: it stops where it is, its run
lock is released, and its last checkpoint continues with ``resume=true``. A worker still alive ``grace_s`` later
(loky's loop waits for the next job of a parent that is gone) ends with ``os._exit``. A loky worker ignores SIGINT
(Ctrl-C is its parent's to handle), so the interrupt comes as SIGUSR1, whose handler this installs.
"""
from __future__ import annotations

import _thread
import multiprocessing
import os
import signal
import threading
import time

#: the exit status of a worker the watchdog ends (128 + SIGINT, as after Ctrl-C)
EXIT_STATUS = 130
_watching = False


def _interrupted(signum, frame):
    raise KeyboardInterrupt("the sweep's parent process is gone (tracking_rl/core/orphan.py)")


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
        _thread.interrupt_main(signal.SIGUSR1)
        time.sleep(grace_s)
        os._exit(EXIT_STATUS)

    threading.Thread(target=watch, name="end-with-parent", daemon=True).start()
    _watching = True
    return True
