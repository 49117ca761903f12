import pytest
import torch
from torchrl.envs.utils import check_env_specs

from envs.config import ConfigError
from envs.uav_env import UAVTrackingEnv
from tracking_rl.tasks import make_env


@pytest.mark.parametrize("n", [1, 64])
def test_bare_env_specs(n):
    check_env_specs(UAVTrackingEnv({"num_envs": n, "targets": {"num": 3, "motion": "mixed"}}, seed=0))


@pytest.mark.parametrize("n", [1, 64])
@pytest.mark.parametrize("algo,perception", [("td3", "oracle"), ("dddqn", "oracle"), ("per_ddpg", "classical")])
def test_full_chain_specs(compose, n, algo, perception):
    env = make_env(compose(f"algo={algo}", f"perception={perception}", "scene=crowd", "camera=small"), num_envs=n, seed=0)
    check_env_specs(env)
    assert env.observation_spec["observation"].shape[-1] == 6
    if perception == "classical":
        assert env.observation_spec["pixels"].shape == (n, 3, 96, 128)


def test_seeding_is_reproducible_and_distinct():
    def roll(seed):
        env = UAVTrackingEnv({"num_envs": 4, "targets": {"motion": "random_turns"}}, seed=seed)
        act = torch.full((4, 3), 0.5)
        td = env.reset()
        out = [td["targets", "position"].clone()]
        for _ in range(20):
            td = env.step(td.set("action", act))["next"]
            out.append(td["targets", "position"].clone())
        return torch.stack(out)

    assert torch.equal(roll(3), roll(3))
    assert not torch.allclose(roll(3), roll(4))


def test_reset_places_target_in_view_with_the_configured_offset():
    env = UAVTrackingEnv({"num_envs": 256, "uav": {"init_offset": 0.5}}, seed=0)
    td = env.reset()
    c = td["truth", "centre"][:, 0]
    ex, ey = (c[:, 0] - 320) / 320, (c[:, 1] - 240) / 240
    assert ex.abs().max() <= 0.5 + 1e-4 and ey.abs().max() <= 0.5 + 1e-4
    assert ex.abs().max() > 0.4  # the offsets really are spread over the range
    z = td["uav", "position"][:, 2]
    assert z.min() >= 8.0 and z.max() <= 12.0


def test_partial_reset_keeps_the_other_envs():
    env = UAVTrackingEnv({"num_envs": 3}, seed=0)
    td = env.reset()
    td = env.step(td.set("action", torch.ones(3, 3)))["next"]
    before = td["uav", "position"].clone()
    mask = torch.tensor([[False], [True], [False]])
    out = env.reset(td.clone().set("_reset", mask))
    after = out["uav", "position"]
    assert torch.equal(after[0], before[0]) and torch.equal(after[2], before[2])
    assert not torch.equal(after[1], before[1])
    assert out["step_count"].flatten().tolist() == [1, 0, 1]


def test_truncation_after_max_steps():
    env = UAVTrackingEnv({"num_envs": 2, "max_steps": 5}, seed=0)
    r = env.rollout(5, break_when_any_done=False)
    assert r["next", "truncated"][:, -1].all() and not r["next", "truncated"][:, :-1].any()


def test_bad_actions_and_config_raise_clear_errors():
    env = UAVTrackingEnv({"num_envs": 2}, seed=0)
    td = env.reset()
    with pytest.raises(ValueError, match="NaN"):
        env.step(td.clone().set("action", torch.tensor([[float("nan"), 0, 0], [0, 0, 0]])))
    with pytest.raises(ValueError, match=r"action: expected velocity commands within"):
        env.step(td.clone().set("action", torch.tensor([[9.0, 0, 0], [0, 0, 0]])))
    with pytest.raises(ConfigError, match="env.num_envs"):
        UAVTrackingEnv({"num_envs": -4})
    with pytest.raises(ConfigError, match="env.uav.v_maxx"):
        UAVTrackingEnv({"uav": {"v_maxx": 1.0}})
    with pytest.raises(ConfigError, match="env.targets.motion"):
        UAVTrackingEnv({"targets": {"motion": "teleport"}})


def test_the_tracked_target_alone_has_class_0():
    env = UAVTrackingEnv({"num_envs": 64, "targets": {"num": 5, "num_classes": 3}}, seed=0)
    cls = env.reset()["targets", "class"]
    assert (cls[:, 0] == 0).all() and (cls[:, 1:] >= 1).all() and (cls[:, 1:] <= 2).all()
    assert set(cls[:, 1:].flatten().tolist()) == {1, 2}
