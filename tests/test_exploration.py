"""Exploration for many envs in the DDPG family: per-env noise scales (``algo.noise.scale_range``) and n-step
returns (``algo.n_step``, also the DQN family's)."""

import pytest
import torch
from omegaconf import OmegaConf
from tensordict import TensorDict
from torchrl.collectors import Collector
from torchrl.data import Bounded
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.modules import AdditiveGaussianModule

from tests.test_config_schema import composition_error, rejected
from tracking_rl.agents import make_agent
from tracking_rl.agents.base import check_n_step
from tracking_rl.agents.buffers import STEPS_KEY, TRANSITION_KEYS, n_step_postproc, n_step_transitions
from tracking_rl.agents.exploration import SCALE_KEY, PerEnvGaussianModule
from tracking_rl.core.config import ConfigError
from tracking_rl.tasks import make_task

LOW, HIGH = 0.1, 0.5


def _module(sigma_init=1.0, sigma_end=1.0, anneal=1, act_dim=3):
    spec = Bounded(-torch.ones(act_dim), torch.ones(act_dim))
    return PerEnvGaussianModule(spec, LOW, HIGH, sigma_init=sigma_init, sigma_end=sigma_end, annealing_num_steps=anneal)


def _step(module, action, is_init, scale=None):
    td = TensorDict({"action": action.clone(), "is_init": is_init}, action.shape[:-1])
    if scale is not None:
        td.set(SCALE_KEY, scale)
    with set_exploration_type(ExplorationType.RANDOM):
        return module(td)


# ------------------------------------------------------------------ per-env noise scales
def test_scales_are_drawn_per_env_at_reset_and_redrawn_only_where_an_episode_starts():
    m, n = _module(), 64
    first = _step(m, torch.zeros(n, 3), torch.ones(n, 1, dtype=torch.bool)).get(SCALE_KEY)
    assert first.shape == (n, 1)
    assert ((first >= LOW) & (first <= HIGH)).all() and first.unique().numel() == n
    assert first.std() > 0.08  # U[0.1, 0.5] has std 0.115
    is_init = (torch.arange(n) % 2 == 0).unsqueeze(-1)  # the even envs start a new episode
    second = _step(m, torch.zeros(n, 3), is_init, scale=first).get(SCALE_KEY)
    keep = ~is_init.squeeze(-1)
    assert torch.equal(second[keep], first[keep])
    assert (second[~keep] != first[~keep]).all() and ((second >= LOW) & (second <= HIGH)).all()


def test_the_noise_is_the_unit_draw_times_the_env_scale_times_the_annealing_factor():
    m, n = _module(sigma_init=0.8, sigma_end=0.2, anneal=100), 64
    m.step(50)  # sigma: 0.8 -> 0.5
    sigma = m.sigma.item()
    assert sigma == pytest.approx(0.5, abs=1e-5)
    actor = torch.full((n, 3), 0.1)
    torch.manual_seed(3)
    td = _step(m, actor, torch.ones(n, 1, dtype=torch.bool))
    torch.manual_seed(3)
    scale = LOW + (HIGH - LOW) * torch.rand(n, 1)   # the same global generator: the scales, then the unit noise
    eps = torch.randn(n, 3)
    assert torch.allclose(td.get(SCALE_KEY), scale)
    assert torch.allclose(td.get("action"), (actor + sigma * scale * eps).clamp(-1, 1))


def test_the_noise_std_of_each_env_is_its_scale():
    m, n, steps = _module(), 64, 600
    actor = torch.full((n, 3), 0.05)
    scale = _step(m, actor, torch.ones(n, 1, dtype=torch.bool)).get(SCALE_KEY)
    noise = torch.stack([_step(m, actor, torch.zeros(n, 1, dtype=torch.bool), scale=scale).get("action") - actor
                         for _ in range(steps)])                 # [steps, n, 3], the scales kept
    std = noise.transpose(0, 1).reshape(n, -1).std(-1)         # per env, over steps and action axes
    assert torch.allclose(std, scale.squeeze(-1), rtol=0.08)
    assert noise.mean().abs() < 0.01


def test_the_policy_explores_per_env_in_a_real_rollout_and_the_actor_does_not(compose):
    cfg = compose("algo=td3", f"algo.noise.scale_range=[{LOW},{HIGH}]", "env.max_steps=6")
    torch.manual_seed(0)
    env = make_task(cfg).make_env(num_envs=64, seed=0, training=True)
    agent = make_agent(cfg.algo, env)
    assert isinstance(agent.exploration, PerEnvGaussianModule)
    assert not any(isinstance(m, AdditiveGaussianModule) for m in agent.actor.modules())
    collector = Collector(env, agent.policy, frames_per_batch=64 * 10, total_frames=64 * 10, trust_policy=True,
                          auto_register_policy_transforms=False)
    batch = next(iter(collector))
    collector.shutdown()
    scale, is_init = batch.get(SCALE_KEY).squeeze(-1), batch.get("is_init").squeeze(-1)   # [64, 10]
    assert ((scale >= LOW) & (scale <= HIGH)).all() and scale[:, 0].unique().numel() == 64
    assert is_init[:, 0].all() and is_init[:, 6].all() and is_init.sum() == 2 * 64   # episodes of 6 steps
    changed = scale[:, 1:] != scale[:, :-1]
    assert torch.equal(changed, is_init[:, 1:])       # a new draw exactly where an episode starts
    greedy = agent.actor(batch.select("observation").clone()).get("action")
    assert torch.equal(greedy, agent.actor(batch.select("observation").clone()).get("action"))
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        assert torch.equal(agent.policy(batch.select("observation", "is_init").clone()).get("action"), greedy)
    assert (batch.get("action") != greedy).float().mean() > 0.9   # the collected actions explored


# ------------------------------------------------------------------ n-step transitions
GAMMA, N = 0.9, 3


def _hand_batch(obs_dim=1, act_dim=3):
    """Two envs of 6 steps: env 0 terminates at t=2; env 1 is truncated at t=1 and terminates at t=4."""
    torch.manual_seed(1)
    n, t = 2, 6
    done = torch.zeros(n, t, 1, dtype=torch.bool)
    terminated = torch.zeros_like(done)
    done[0, 2] = terminated[0, 2] = True
    done[1, 1] = True
    done[1, 4] = terminated[1, 4] = True
    return TensorDict({
        "observation": torch.randn(n, t, obs_dim), "action": torch.rand(n, t, act_dim) * 2 - 1,
        "next": {"observation": torch.randn(n, t, obs_dim), "reward": torch.arange(1.0, 13.0).reshape(n, t, 1),
                 "done": done, "terminated": terminated},
    }, [n, t])


def _reference(batch):
    """sum_{i<k} gamma^i r_{t+i}, k and the index of the merged transition's last step, step by step."""
    n, t = batch.shape
    r, d = batch.get(("next", "reward")).squeeze(-1), batch.get(("next", "done")).squeeze(-1)
    ret, ks, last = torch.zeros(n, t), torch.zeros(n, t, dtype=torch.long), torch.zeros(n, t, dtype=torch.long)
    for e in range(n):
        for s in range(t):
            k = 0
            while k < N and s + k < t:
                ret[e, s] += GAMMA ** k * r[e, s + k]
                k += 1
                if d[e, s + k - 1]:
                    break
            ks[e, s], last[e, s] = k, s + k - 1
    return ret, ks, last


def test_n_step_transitions_sum_the_rewards_and_jump_to_the_obs_k_steps_ahead_cut_at_a_done():
    batch = _hand_batch()
    out = n_step_transitions(n_step_postproc(GAMMA, N), batch)
    ret, ks, last = _reference(batch)
    assert ks[0].tolist() == [3, 2, 1, 3, 2, 1] and ks[1].tolist() == [2, 1, 3, 2, 1, 1]
    assert out.shape == batch.shape and set(out.keys(True, True)) == set(TRANSITION_KEYS) | {STEPS_KEY}
    assert torch.equal(out.get(STEPS_KEY), ks)
    assert torch.allclose(out.get(("next", "reward")).squeeze(-1), ret)
    idx = last.unsqueeze(-1)
    for key in ("observation", "done", "terminated"):   # s_{t+k} and whether the merged transition ends there
        assert torch.equal(out.get(("next", key)), batch.get(("next", key)).gather(1, idx))
    assert torch.equal(out.get("observation"), batch.get("observation"))
    assert torch.equal(out.get("action"), batch.get("action"))
    # env 1, t=0: the truncation at t=1 cuts it (k=2) but does not terminate it: it bootstraps from s_2
    assert out.get(("next", "done"))[1, 0].item() and not out.get(("next", "terminated"))[1, 0].item()
    # the batch's last steps merge what is left of it: env 0, t=4 -> k=2, s_6 (the last next observation)
    assert torch.equal(out.get(("next", "observation"))[0, 4], batch.get(("next", "observation"))[0, 5])


def _transitions(env):
    """The hand-made batch as n-step transitions, with the env's observation and action sizes (actions in [-1, 1])."""
    batch = _hand_batch(env.observation_spec["observation"].shape[-1], env.full_action_spec_unbatched["action"].shape[-1])
    return n_step_transitions(n_step_postproc(GAMMA, N), batch).reshape(-1)


def _perturb_targets(params):
    with torch.no_grad():
        for p in params.values(True, True):
            p.add_(0.3 * torch.randn_like(p))


@pytest.mark.parametrize("algo", ["ddpg", "td3"])
def test_the_critic_target_discounts_the_bootstrap_by_gamma_to_the_k(compose, algo):
    cfg = compose(f"algo={algo}", f"algo.gamma={GAMMA}", f"algo.n_step={N}", "algo.policy_noise=0")
    env = make_task(cfg).make_env(num_envs=2, seed=0)
    torch.manual_seed(0)
    agent = make_agent(cfg.algo, env)
    loss = agent.loss
    td = _transitions(env)
    nxt = TensorDict({"observation": td.get(("next", "observation"))}, td.shape)
    if algo == "td3":
        _perturb_targets(loss.target_actor_network_params)
        _perturb_targets(loss.target_qvalue_network_params)
        _, meta = loss.value_loss(td.clone())
        with loss.target_actor_network_params.to_module(loss.actor_network):
            a = loss.actor_network(nxt.clone()).get("action")
        qs = []
        for i in range(2):
            with loss.target_qvalue_network_params[i].to_module(loss.qvalue_network):
                qs.append(loss.qvalue_network(nxt.clone().set("action", a)).get("state_action_value"))
        q_next = torch.minimum(*qs).squeeze(-1)
    else:
        _perturb_targets(loss.target_actor_network_params)
        _perturb_targets(loss.target_value_network_params)
        _, meta = loss.loss_value(td.clone())
        with loss.target_actor_network_params.to_module(loss.actor_network):
            a = loss.actor_network(nxt.clone()).get("action")
        with loss.target_value_network_params.to_module(loss.value_network):
            q_next = loss.value_network(nxt.clone().set("action", a)).get("state_action_value").squeeze(-1)
    k = td.get(STEPS_KEY).float()
    live = 1.0 - td.get(("next", "terminated")).squeeze(-1).float()
    expected = td.get(("next", "reward")).squeeze(-1) + GAMMA ** k * live * q_next
    assert torch.allclose(meta["target_value"], expected, atol=1e-5)
    assert not torch.allclose(expected, td.get(("next", "reward")).squeeze(-1) + GAMMA * live * q_next)


def test_the_dqn_target_discounts_the_bootstrap_by_gamma_to_the_k(compose):
    cfg = compose("algo=dqn", f"algo.gamma={GAMMA}", f"algo.n_step={N}")
    env = make_task(cfg).make_env(num_envs=2, seed=0)
    torch.manual_seed(0)
    loss = make_agent(cfg.algo, env).loss
    _perturb_targets(loss.target_value_network_params)
    td = _hand_batch(env.observation_spec["observation"].shape[-1])
    td.set("action", torch.randint(0, int(env.full_action_spec_unbatched["action"].space.n), td.shape))
    td = n_step_transitions(n_step_postproc(GAMMA, N), td).reshape(-1)
    target = loss.value_estimator.value_estimate(td.clone(), target_params=loss.target_value_network_params).squeeze(-1)
    with loss.target_value_network_params.to_module(loss.value_network):
        q_next = loss.value_network(TensorDict({"observation": td.get(("next", "observation"))}, td.shape)
                                    ).get("action_value").max(-1).values
    live = 1.0 - td.get(("next", "terminated")).squeeze(-1).float()
    expected = td.get(("next", "reward")).squeeze(-1) + GAMMA ** td.get(STEPS_KEY).float() * live * q_next
    assert torch.allclose(target, expected, atol=1e-5)


# ------------------------------------------------------------------ defaults: today's behaviour
@pytest.mark.parametrize("algo", ["ddpg", "td3"])
def test_the_defaults_keep_one_std_and_one_step_transitions(compose, algo):
    cfg = compose(f"algo={algo}")
    assert cfg.algo.n_step == 1 and cfg.algo.noise.scale_range is None
    env = make_task(cfg).make_env(num_envs=2, seed=0)
    agent = make_agent(cfg.algo, env)
    assert type(agent.exploration) is AdditiveGaussianModule and agent.exploration.std.item() == pytest.approx(cfg.algo.noise.scale)
    agent.init_storage(cfg, device=env.device)
    assert agent.multi_step is None
    batch = env.rollout(5, break_when_any_done=False)
    agent.learn(batch, 0, 100)
    stored = agent.buffer[:].exclude("index")  # the buffer adds the sampled indices on reading
    assert set(stored.keys(True, True)) == set(TRANSITION_KEYS)
    assert (stored == batch.select(*TRANSITION_KEYS).reshape(-1)).all()


# ------------------------------------------------------------------ bad values
@pytest.mark.parametrize("overrides,message", [
    (["algo=td3", "algo.noise.scale_range=[0.5,0.1]"],
     "algo.noise.scale_range: expected a [low, high] pair with low <= high and low >= 0.0, got [0.5, 0.1]"),
    (["algo=td3", "algo.noise.scale_range=[-0.1,0.2]"],
     "algo.noise.scale_range: expected a [low, high] pair with low <= high and low >= 0.0, got [-0.1, 0.2]"),
    (["algo=ddpg", "algo.noise.scale_range=[0.1]"],
     "algo.noise.scale_range: expected a [low, high] pair with low <= high and low >= 0.0, got [0.1]"),
    (["algo=td3", "algo.noise.kind=ou", "algo.noise.scale_range=[0.1,0.2]"],
     "algo.noise.scale_range: expected null with algo.noise.kind=ou (per-env scales are drawn for the gaussian "
     "noise only), got [0.1, 0.2]"),
    (["algo=td3", "algo.n_step=0"], "algo.n_step: expected a positive integer, got 0"),
    (["algo=dqn", "algo.n_step=-2"], "algo.n_step: expected a positive integer, got -2"),
    (["algo=per_ddpg", "algo.n_step=3", "algo.gamma=0"], "algo.gamma: expected a discount > 0 with algo.n_step=3, got 0.0"),
])
def test_bad_values_are_one_line_errors_naming_the_key(compose, overrides, message):
    assert rejected(compose, *overrides) == message


def test_a_fractional_n_step_is_refused_naming_the_key(compose):
    msg = composition_error(compose, "algo=td3", "algo.n_step=1.5")   # the schema's int, as every integer key
    assert "full_key: algo.n_step" in msg and "Integer" in msg
    with pytest.raises(ConfigError, match=r"^algo.n_step: expected a positive integer, got 1.5$"):
        check_n_step(OmegaConf.create({"algo": {"n_step": 1.5, "gamma": 0.99}}))   # a config outside the schema


def test_an_older_checkpoint_config_gains_the_defaults_of_its_family():
    from tracking_rl.experiment.checkpoint import upgrade_config  # lazy: test-local

    ddpg = upgrade_config({"algo": {"name": "td3", "_target_": "tracking_rl.agents.actor_critic.ActorCriticAgent",
                                    "noise": {"kind": "gaussian", "scale": 0.2}}})["algo"]
    assert ddpg["n_step"] == 1 and ddpg["noise"]["scale_range"] is None
    dqn = upgrade_config({"algo": {"name": "dqn", "_target_": "tracking_rl.agents.value.ValueAgent"}})["algo"]
    assert dqn["n_step"] == 1 and "noise" not in dqn
