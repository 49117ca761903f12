"""The timing helpers of the benchmarks: configs, a rate measured over a minimum time, timed calls."""
from __future__ import annotations

import time
from typing import Callable, Sequence

from tracking_rl.tasks.gymnasium import compose_config


def compose(overrides: Sequence[str] = ()):
    """The composed config of ``conf/`` with ``overrides``."""
    return compose_config(overrides)


def _rate(fn: Callable[[], None], items_per_call: int, min_time: float, warmup: int = 3, min_calls: int = 3) -> dict:
    """Items/s of ``fn`` (each call handles ``items_per_call`` items), timed for at least ``min_time`` s."""
    for _ in range(warmup):
        fn()
    calls, start = 0, time.perf_counter()
    while True:
        fn()
        calls += 1
        elapsed = time.perf_counter() - start
        if calls >= min_calls and elapsed >= min_time:
            break
    return {"per_s": calls * items_per_call / elapsed, "seconds": elapsed, "calls": calls}


def _timed(fn: Callable, timers: dict, key: str, count: str | None = None) -> Callable:
    """``fn`` wrapped so that each call adds its seconds to ``timers[key]`` (and 1 to ``timers[count]``)."""
    def timed(*args, **kwargs):
        t0 = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            timers[key] += time.perf_counter() - t0
            if count is not None:
                timers[count] += 1

    return timed
