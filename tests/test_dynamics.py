import math

import pytest
import torch

from envs.dynamics import MOTION_MODELS, point_mass_step, target_step, uav_velocity_update


def test_point_mass_is_eq_10():
    p, v = torch.tensor([[1.0, 2.0, 10.0]]), torch.tensor([[0.5, -1.0, 0.2]])
    assert torch.allclose(point_mass_step(p, v, 0.1), torch.tensor([[1.05, 1.9, 10.02]]))


def test_lag_and_acceleration_limit():
    v = torch.zeros(1, 3)
    cmd = torch.tensor([[3.0, 0.0, 1.0]])
    # no lag, no limit: follows the command at once
    assert torch.allclose(uav_velocity_update(v, cmd, 0.1, 0.0, 0.0, 0.0), cmd)
    # acceleration limit 5 m/s^2 at dt = 0.1: at most 0.5 m/s horizontal change per step
    out = uav_velocity_update(v, cmd, 0.1, 0.0, 5.0, 2.0)
    assert out[0, :2].norm().item() == pytest.approx(0.5) and out[0, 2].item() == pytest.approx(0.2)
    # first-order lag: after t = tau the velocity reaches 1 - 1/e of the step (brute force: 1000 small steps)
    tau, dt = 0.5, 0.005
    v = torch.zeros(1, 3)
    for _ in range(int(tau / dt)):
        v = uav_velocity_update(v, cmd, dt, tau, 0.0, 0.0)
    assert v[0, 0].item() == pytest.approx(3.0 * (1 - math.exp(-1)), rel=1e-4)


def _one(model, pos=(0.0, 0.0), vel=(1.0, 0.5), acc=(0.2, -0.1), rate=0.0, dt=0.1, speed_max=5.0, arena=100.0):
    t = lambda x: torch.tensor([[x]], dtype=torch.float32)  # noqa: E731
    return target_step(t(pos), t(vel), t(acc), torch.tensor([[rate]]), torch.tensor([[MOTION_MODELS.index(model)]]),
                       dt, speed_max, arena)


def test_motion_models_closed_form():
    p, v, _ = _one("static")
    assert torch.equal(p, torch.zeros(1, 1, 2)) and torch.equal(v, torch.zeros(1, 1, 2))
    p, v, _ = _one("constant_velocity")
    assert torch.allclose(p, torch.tensor([[[0.1, 0.05]]])) and torch.allclose(v, torch.tensor([[[1.0, 0.5]]]))
    # constant acceleration over 20 steps equals p0 + v0 t + a t^2 / 2
    pos, vel, acc = torch.zeros(1, 1, 2), torch.tensor([[[1.0, 0.5]]]), torch.tensor([[[0.2, -0.1]]])
    for _ in range(20):
        pos, vel, acc = target_step(pos, vel, acc, torch.zeros(1, 1), torch.tensor([[2]]), 0.1, 5.0, 100.0)
    t = 2.0
    assert torch.allclose(pos, torch.tensor([[[1.0 * t + 0.1 * t * t, 0.5 * t - 0.05 * t * t]]]), atol=1e-5)


def test_speed_cap_turns_and_walls():
    _, v, a = _one("constant_acceleration", vel=(4.99, 0.0), acc=(1.0, 0.0), speed_max=5.0)
    assert v.norm().item() == pytest.approx(5.0) and torch.equal(a, torch.zeros(1, 1, 2))
    # random turns keep the speed and rotate the velocity by rate * dt
    _, v, _ = _one("random_turns", vel=(1.0, 0.0), rate=math.pi / 2, dt=1.0)
    assert torch.allclose(v, torch.tensor([[[0.0, 1.0]]]), atol=1e-6)
    # a wall at 10 m reflects position and velocity
    p, v, _ = _one("constant_velocity", pos=(9.95, 0.0), vel=(1.0, 0.0), arena=10.0)
    assert p[0, 0, 0].item() == pytest.approx(9.95) and v[0, 0, 0].item() == pytest.approx(-1.0)
