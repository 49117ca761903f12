import torch
from torchrl.envs import TransformedEnv
from torchrl.envs.utils import check_env_specs

from envs.uav_env import UAVTrackingEnv
from tracking_rl.transforms.discrete_action import DiscreteVelocityTransform, velocity_grid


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
