import os
import sys
from pathlib import Path

import pytest
import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
os.environ.setdefault("HYDRA_FULL_ERROR", "1")
torch.set_num_threads(2)

import tracking_rl.core.schema  # noqa: E402,F401  (registers the config schema for tests that call hydra.compose directly)


@pytest.fixture
def compose():
    """``compose(*overrides)``: the project's Hydra config, composed for real (no hydra app run)."""
    from tracking_rl.tasks.gymnasium import compose_config

    return lambda *overrides: compose_config(overrides)


from tests.slurm_cluster import slurm_cluster  # noqa: F401  (session fixture: a single-node SLURM, tests/slurm_cluster.py)
