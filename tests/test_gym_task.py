"""``task=gym``: the same agents and loop on standard gymnasium tasks through TorchRL's GymEnv."""
import json

import pytest
from torchrl.envs.utils import check_env_specs

from tests.test_train import TINY
from tracking_rl.tasks import make_env
from tracking_rl.experiment.training import train

GYM_TINY = [o for o in TINY if not o.startswith(("env.max_steps", "env.num_envs"))] + ["env.num_envs=1", "task.max_episode_steps=50"]


@pytest.mark.parametrize("env_id,algo", [("CartPole-v1", "dddqn"), ("Pendulum-v1", "td3"), ("Pendulum-v1", "dqn")])
def test_gym_tasks_train_with_both_families(compose, tmp_path, env_id, algo):
    cfg = compose("task=gym", f"task.env_id={env_id}", f"algo={algo}", *GYM_TINY)
    check_env_specs(make_env(cfg))
    res = train(cfg, tmp_path)
    assert json.loads((tmp_path / "eval.json").read_text()) == res
    assert res["episodes"] == 3 and res["train_frames"] == 400
    if env_id == "Pendulum-v1":  # 50 steps of reward in [-16.3, 0]
        assert -16.3 * 50 <= res["mean_return"] <= 0
    else:  # CartPole: +1 per step, at most 50 steps
        assert 1 <= res["mean_return"] <= 50


def test_gym_errors_name_the_key(compose):
    with pytest.raises(ValueError, match="task.env_id"):
        make_env(compose("task=gym", "task.env_id=NoSuchEnv-v9"))
    from tracking_rl.agents import make_agent

    cfg = compose("task=gym", "task.env_id=CartPole-v1", "algo=ddpg", "env.num_envs=1")
    with pytest.raises(ValueError, match="algo=ddpg needs a bounded continuous action"):
        make_agent(cfg.algo, make_env(cfg))
