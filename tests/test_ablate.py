"""ablate=NAME (conf/ablate/) switches exactly one disturbance of a difficulty preset off, and says so in
`ablation`; on preset=ideal, which has none, it is an error naming the key."""
from __future__ import annotations

import pytest
from omegaconf import OmegaConf

from tracking_rl.core.config import ConfigError
from tests.configs import leaves
from tracking_rl.experiment.validate import validate



def changed(compose, preset, option):
    base = leaves(OmegaConf.to_container(compose(f"preset={preset}"), resolve=True))
    cut = leaves(OmegaConf.to_container(compose(f"preset={preset}", f"ablate={option}"), resolve=True))
    assert base.keys() == cut.keys()
    return {k: (base[k], cut[k]) for k in base if base[k] != cut[k]}


@pytest.mark.parametrize("option, expected", [
    ("quadrotor", {"env.uav.model": ("quadrotor", "point_mass")}),
    ("attitude_lag", {"env.uav.attitude_tau": (0.2, 0.0)}),
    ("body_camera", {"env.camera.mount": ("body", "gimbal")}),
    ("wind", {"env.wind.mean": ([1.5, 1.0], [0.0, 0.0]), "env.wind.gust_std": (0.7, 0.0)}),
    ("latency", {"sensing.latency": (1, 0)}),  # realistic has no action latency: only the perception's changes
    ("dropout", {"sensing.dropout.p_enter": (0.02, 0.0)}),
    ("attitude_noise", {"sensing.attitude_noise_deg": (0.5, 0.0), "sensing.attitude_bias_deg": (1.0, 0.0)}),
])
def test_each_ablation_switches_off_one_disturbance_of_realistic(compose, option, expected):
    assert changed(compose, "realistic", option) == {"ablation": (None, option), **expected}
    validate(compose("preset=realistic", f"ablate={option}"))


def test_latency_ablation_on_hard_removes_both_latencies(compose):
    assert changed(compose, "hard", "latency") == {"ablation": (None, "latency"), "sensing.latency": (1, 0),
                                                   "env.uav.action_latency": (1, 0)}


def test_an_ablation_on_ideal_is_an_error_naming_the_key(compose):
    with pytest.raises(ConfigError, match=r"^ablate: expected a preset with disturbances .* got 'ideal'"):
        validate(compose("ablate=wind"))
