import pytest
import torch
from torchrl.envs import TransformedEnv
from torchrl.envs.utils import check_env_specs

from envs.uav_env import UAVTrackingEnv
from tracking_rl.transforms.discrete_action import (
    CategoricalActionCheck,
    DiscreteVelocityTransform,
    check_categorical_action,
    velocity_grid,
)


def test_grid_has_every_combination_and_includes_hover():
    g = velocity_grid(torch.tensor([-3.0, -3.0, -1.5]), torch.tensor([3.0, 3.0, 1.5]), [5, 5, 3])
    assert g.shape == (75, 3)
    assert len({tuple(r) for r in g.tolist()}) == 75
    assert [0.0, 0.0, 0.0] in g.tolist()
    assert set(g[:, 0].tolist()) == {-3.0, -1.5, 0.0, 1.5, 3.0} and set(g[:, 2].tolist()) == {-1.5, 0.0, 1.5}


def test_index_maps_to_the_velocity_command_the_env_applies():
    env = TransformedEnv(UAVTrackingEnv({"num_envs": 2, "uav": {"a_max_xy": 0.0, "a_max_z": 0.0}}, seed=0),
                         DiscreteVelocityTransform([5, 5, 3]))
    check_env_specs(env)
    td = env.reset().set("action", torch.tensor([74, 0]))
    out = env.step(td)
    assert out["action"].tolist() == [74, 0]  # the agent's categorical action is what is recorded
    assert torch.allclose(out["next", "uav", "command"], torch.tensor([[3.0, 3.0, 1.5], [-3.0, -3.0, -1.5]]))


GRID = "action: expected integer indices in [0, 75) (the 5x5x3 action grid), got "


def _grid_env(num_envs=3):
    return TransformedEnv(UAVTrackingEnv({"num_envs": num_envs}, seed=0), DiscreteVelocityTransform([5, 5, 3]))


@pytest.mark.parametrize("action,message", [
    ([0, -1, 3], "[-1] in environments [1]"),                       # used to wrap to the last cell
    ([74, 75, 0], "[75] in environments [1]"),                      # used to be a bare IndexError
    ([0.0, 0.7, 1.0], "[0.7] in environments [1]"),                 # used to be truncated to 0
    ([float("nan"), 1.0, float("inf")], "[nan, inf] in environments [0, 2]"),
    ([-0.5, 80, -3], "[-0.5, 80.0, -3.0] in environments [0, 1, 2]"),
], ids=["negative", "too-large", "fractional", "nan-inf", "all"])
def test_a_bad_index_names_the_environments_and_values(action, message):
    env = _grid_env()
    td = env.reset().set("action", torch.tensor(action))
    with pytest.raises(ValueError) as e:
        env.step(td)
    assert str(e.value) == GRID + message


def test_integer_valued_float_indices_are_accepted():
    env = _grid_env(2)
    a = env.step(env.reset().set("action", torch.tensor([74.0, 0.0])))
    b = env.step(env.reset().set("action", torch.tensor([74, 0])))
    assert torch.equal(a["next", "uav", "command"], b["next", "uav", "command"])


def test_check_categorical_action_unbatched_and_bool():
    assert check_categorical_action(torch.tensor(3), 4).dtype == torch.int64
    with pytest.raises(ValueError, match=r"^action: expected integer indices in \[0, 4\), got \[4\] in environments \[0\]$"):
        check_categorical_action(torch.tensor(4), 4)
    with pytest.raises(ValueError, match=r"got a torch.bool tensor"):
        check_categorical_action(torch.tensor([True]), 4)


@pytest.mark.parametrize("action,message", [
    ([0, -1], "[-1] in environments [1]"),
    ([5, 1], "[5] in environments [0]"),
    ([0.7, 1.0], "[0.7] in environments [0]"),
    ([float("nan"), 0.0], "[nan] in environments [0]"),
], ids=["negative", "too-large", "fractional", "nan"])
def test_a_native_categorical_gym_action_is_checked(action, message):
    """A discrete gymnasium task (task=gym on CartPole with the DQN family): without the check -1 and 5 fail
    inside gymnasium with a bare AssertionError, 0.7 is truncated to 0 and NaN fails in a numpy cast."""
    from torchrl.envs import GymEnv, SerialEnv

    env = TransformedEnv(SerialEnv(2, lambda: GymEnv("CartPole-v1", categorical_action_encoding=True)),
                         CategoricalActionCheck())
    try:
        td = env.reset().set("action", torch.tensor(action))
        with pytest.raises(ValueError) as e:
            env.step(td)
        assert str(e.value) == "action: expected integer indices in [0, 2), got " + message
        env.step(env.reset().set("action", torch.tensor([1, 0])))  # valid indices step
    finally:
        env.close()


def test_level_errors_name_the_task_key():
    """The levels are task.action_levels (conf/task/*.yaml); the errors used to name algo.action_levels."""
    with pytest.raises(ValueError, match=r"^task\.action_levels: expected a positive number of levels per axis"):
        DiscreteVelocityTransform([5, 0, 3])
    env = TransformedEnv(UAVTrackingEnv({"num_envs": 1}, seed=0), DiscreteVelocityTransform([5, 5]))
    with pytest.raises(ValueError, match=r"^task\.action_levels: expected 3 levels \(one per action axis\), got \[5, 5\]"):
        env.full_action_spec


def test_the_gym_task_with_the_dqn_family_checks_its_grid_index(compose):
    """task=gym on a continuous gymnasium task with algo=dqn acts on the task.action_levels grid: checked too."""
    from tracking_rl.tasks import make_env

    env = make_env(compose("task=gym", "task.env_id=Pendulum-v1", "algo=dqn", "env.num_envs=2"))
    n = env.full_action_spec_unbatched["action"].space.n
    try:
        with pytest.raises(ValueError) as e:
            env.step(env.reset().set("action", torch.tensor([0, n])))
        assert str(e.value) == f"action: expected integer indices in [0, {n}) (the {n} action grid), got [{n}] in environments [1]"
    finally:
        env.close()
