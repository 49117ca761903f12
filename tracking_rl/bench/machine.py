"""The ``machine`` section: versions, threads, CPUs, and a probe of starved OpenMP workers."""
from __future__ import annotations

import os
import platform
import time

import tensordict
import torch
import torchrl


def threading_probe(threads: int, reps: int = 20) -> dict:
    """Microseconds per ``torch.sin`` of 4096 floats at ``threads`` and at 1 thread.

    On a small, shared machine OpenMP's spin-waiting workers can make every parallel element-wise op cost
    a scheduler time slice (~ms instead of us); that slows every timing here and is flagged in ``warnings``.
    """
    x = torch.rand(4096)
    out = {}
    for n in (threads, 1):
        torch.set_num_threads(n)
        torch.sin(x)
        t0 = time.perf_counter()
        for _ in range(reps):
            torch.sin(x)
        out[f"sin4096_us_{n}_threads"] = (time.perf_counter() - t0) / reps * 1e6
    torch.set_num_threads(threads)
    return out


def machine_info(threads: int) -> dict:
    probe = threading_probe(threads)
    warnings = []
    slow, fast = probe[f"sin4096_us_{threads}_threads"], probe["sin4096_us_1_threads"]
    if threads > 1 and slow > 20 * fast and slow > 200:
        warnings.append(
            f"parallel element-wise ops are {slow / fast:.0f}x slower with {threads} threads than with 1 "
            f"({slow:.0f} us vs {fast:.0f} us): OpenMP workers are starved (shared/overloaded CPU); every number "
            "below is affected. Try OMP_WAIT_POLICY=PASSIVE or --threads 1."
        )
    return {
        **probe,
        "omp_wait_policy": os.environ.get("OMP_WAIT_POLICY"),
        "omp_num_threads": os.environ.get("OMP_NUM_THREADS"),
        "load_avg_1min": os.getloadavg()[0] if hasattr(os, "getloadavg") else None,
        "warnings": warnings,
        "torch": torch.__version__, "torchrl": torchrl.__version__, "tensordict": tensordict.__version__,
        "python": platform.python_version(), "platform": platform.platform(), "processor": platform.machine(),
        "torch_threads": torch.get_num_threads(), "requested_threads": threads, "cpu_count": os.cpu_count(),
        "affinity_cpus": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None,
    }
