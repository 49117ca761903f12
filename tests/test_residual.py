"""task.residual (tracking_rl/transforms/residual_action.py): an agent's action corrects the ibvs law's command.
A zero residual is the law itself, to the last bit of eval.json; a constant one adds exactly k a, saturated at the
bounds; the keys reject bad values."""
import pytest
import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictModule
from torch import nn

from envs.config import ConfigError
from tests.test_classical import classical_rollout
from tracking_rl.agents import classical
from tracking_rl.experiment.policies import classical_policy
from tracking_rl.experiment.validate import validate
from tracking_rl.tasks import make_task


class Constant(nn.Module):
    def __init__(self, value):
        super().__init__()
        self.register_buffer("value", torch.as_tensor(value, dtype=torch.float32))

    def forward(self, observation):
        return self.value.expand(*observation.shape[:-1], 3).clone()


def constant_actor(value):
    return TensorDictModule(Constant(value), in_keys=["observation"], out_keys=["action"])


@pytest.mark.parametrize("preset", ["ideal", "realistic"])
def test_a_zero_residual_is_the_ibvs_law(compose, preset):
    """TD3's action 0 (mid-range, 0 m/s) on task.residual=ibvs scores the same held-out episodes exactly as
    policy=ibvs (de-rotated on realistic) evaluated on the plain task."""
    law_cfg = compose("policy=ibvs", f"preset={preset}", "eval.episodes=6", "env.max_steps=40")
    validate(law_cfg)
    law_task = make_task(law_cfg, action_adapter=classical.action_adapter)
    law_metrics, _ = law_task.evaluate(classical_policy(law_cfg, law_task))

    cfg = compose("algo=td3", f"preset={preset}", "task.residual=ibvs", "eval.episodes=6", "env.max_steps=40")
    validate(cfg)
    metrics, _ = make_task(cfg).evaluate(constant_actor([0.0, 0.0, 0.0]))
    assert metrics == law_metrics
    assert law_metrics["lost_rate"] < 1.0 and law_metrics["mean_error"] > 0  # a real episode, not a trivial one


def test_a_constant_residual_adds_k_times_its_command_saturated_at_the_bounds(compose):
    k = 0.4
    cfg = compose("algo=td3", "task.residual=ibvs", f"task.residual_scale={k}")
    validate(cfg)
    env = make_task(cfg).make_env(num_envs=4, seed=1)
    v_max = torch.tensor([cfg.env.uav.v_max_xy, cfg.env.uav.v_max_xy, cfg.env.uav.v_max_z])
    law_cfg = compose("policy=ibvs")
    law = classical_policy(law_cfg, make_task(law_cfg, action_adapter=classical.action_adapter))
    td = env.reset()
    saturated = 0
    for a in ([0.5, -0.5, 0.25], [1.0, 1.0, -1.0], [-0.2, 0.9, 0.0]):
        action = torch.tensor(a).expand(4, 3)
        expected_law = law(td.clone()).get("action") * v_max  # the law on the state the step starts from, in m/s
        out = env.step(td.set("action", action.clone()))
        want = torch.maximum(torch.minimum(expected_law + k * action * v_max, v_max), -v_max)
        torch.testing.assert_close(out["next", "uav", "command"], want)
        saturated += int((want.abs() == v_max).sum())
        td = out["next"]
    assert saturated > 0  # the second action drives some axis past the bound: the clip was exercised


@pytest.mark.parametrize("override,match", [
    ("task.residual=pid", r"^task\.residual: expected null or one of ibvs, got 'pid'"),
    ("task.residual=nonsense", r"^task\.residual: expected null or one of ibvs, got 'nonsense'"),
    ("task.residual_scale=0", r"^task\.residual_scale: expected a factor in \(0, 1\], got 0"),
    ("task.residual_scale=1.5", r"^task\.residual_scale: expected a factor in \(0, 1\], got 1.5"),
])
def test_residual_keys_reject_bad_values(compose, override, match):
    overrides = ["task.residual=ibvs", override] if "scale" in override else [override]
    with pytest.raises(ConfigError, match=match):
        validate(compose(*overrides))


def test_a_residual_on_a_classical_policy_is_an_error(compose):
    with pytest.raises(ConfigError, match=r"^task\.residual: expected null with policy=ibvs"):
        validate(compose("policy=ibvs", "task.residual=ibvs"))


def test_a_dqn_residual_adds_the_grid_velocity(compose):
    """DDDQN's velocity grid (m/s) is what the residual scales: the index of (0, 0, 0) gives the law."""
    td, _, _ = classical_rollout(compose, "ibvs", 5, num_envs=2, seed=0)
    cfg = compose("algo=dddqn", "task.residual=ibvs", "task.residual_scale=1.0")
    validate(cfg)
    env = make_task(cfg).make_env(num_envs=2, seed=0)
    levels = list(cfg.task.action_levels)  # 5 x 5 x 3: the middle index of each axis is 0 m/s
    middle = (levels[0] // 2) * levels[1] * levels[2] + (levels[1] // 2) * levels[2] + levels[2] // 2
    state = env.reset()
    out = env.step(state.set("action", torch.full((2,), middle)))
    torch.testing.assert_close(out["next", "uav", "command"], td["next", "uav", "command"][:, 0])


def test_a_zero_initialised_actor_starts_as_the_law_it_corrects(compose):
    """algo.zero_init: the actor's output layer is zero, so TD3's untrained actor on task.residual=ibvs scores
    exactly what policy=ibvs scores; without it the untrained actor's output is not zero."""
    from tracking_rl.agents import make_agent

    law_cfg = compose("policy=ibvs", "preset=realistic", "eval.episodes=4", "env.max_steps=30")
    law_task = make_task(law_cfg, action_adapter=classical.action_adapter)
    law_metrics, _ = law_task.evaluate(classical_policy(law_cfg, law_task))
    for zero in (True, False):
        cfg = compose("algo=td3", "preset=realistic", "task.residual=ibvs", f"algo.zero_init={zero}",
                      "eval.episodes=4", "env.max_steps=30")
        validate(cfg)
        task = make_task(cfg)
        torch.manual_seed(0)
        agent = make_agent(cfg.algo, task.make_env(num_envs=1))
        obs = TensorDict({"observation": torch.randn(5, 10)}, batch_size=[5])  # realistic: eq. 8, attitude, found, altitude
        out = agent.actor(obs)["action"]
        metrics, _ = task.evaluate(agent.actor)
        assert (metrics == law_metrics) == zero and (out.abs().max().item() == 0.0) == zero


def test_an_old_checkpoint_config_gains_zero_init_only_for_the_actor_critic_family():
    from tracking_rl.experiment.checkpoint import upgrade_config

    ddpg = upgrade_config({"task": {"name": "ibvs"}, "algo": {"name": "td3", "family": "ddpg"}})
    dqn = upgrade_config({"task": {"name": "ibvs"}, "algo": {"name": "dddqn", "family": "dqn"}})
    assert ddpg["algo"]["zero_init"] is False and "zero_init" not in dqn["algo"]
