import os
import sys
from pathlib import Path

import pytest
import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
os.environ.setdefault("HYDRA_FULL_ERROR", "1")
# one torch thread per pytest-xdist worker (two workers share the two cores; OpenMP's spinning threads, more of them
# than cores, can make element-wise ops far slower), two in a single process (-n 0)
torch.set_num_threads(1 if int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1")) > 1 else 2)

import tracking_rl.core.schema  # noqa: E402,F401  (registers the config schema for tests that call hydra.compose directly)


@pytest.fixture
def compose():
    """``compose(*overrides)``: the project's Hydra config, composed for real (no hydra app run)."""
    from tracking_rl.tasks.gymnasium import compose_config

    return lambda *overrides: compose_config(overrides)


from tests.slurm_cluster import slurm_cluster  # noqa: F401  (session fixture: a single-node SLURM, tests/slurm_cluster.py)

#: modules whose module-scoped fixtures any worker may build (tests/test_readme.py shares its artefacts through a lock)
SHARED_MODULE_FIXTURES = {"tests/test_readme.py"}


def pytest_collection_modifyitems(config, items):
    """Under pytest-xdist's ``--dist loadgroup`` (pyproject.toml), the tests that use a module-scoped fixture run on
    one worker, that of their module's ``xdist_group``, so that the fixture (a training run, a rendered data set, a
    report) is built once; the other tests go to whichever worker is free."""
    for item in items:
        module = item.nodeid.split("::", 1)[0]
        if module in SHARED_MODULE_FIXTURES or item.get_closest_marker("xdist_group"):
            continue
        defs = getattr(item, "_fixtureinfo", None)
        scopes = {d[-1].scope for d in defs.name2fixturedefs.values() if d} if defs else set()
        if scopes & {"module", "class", "package"}:
            item.add_marker(pytest.mark.xdist_group(module))
