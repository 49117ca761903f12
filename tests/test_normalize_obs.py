"""``algo.normalize_obs`` for the off-policy families (issue 27, item 1): the DQN family's Q network, the DDPG family's
actor and critics, and all their target copies read the observation over one ``RunningNorm`` of the agent
(tracking_rl/agents/normalization.py), updated from each collected batch before its updates, stored in the
checkpoints and used unchanged at evaluation. ``algo=ppo``'s is tests/test_ppo.py's."""
import json
import sys

import pytest
import torch
from omegaconf import OmegaConf

from tests import apps
from tracking_rl.agents import make_agent
from tracking_rl.agents.networks import QCritic
from tracking_rl.agents.normalization import RunningNorm, SharedNormInput
from tracking_rl.experiment import checkpoint as ckpt
from tracking_rl.experiment.policies import load_agent
from tracking_rl.experiment.training import train
from tracking_rl.experiment.validate import validate
from tracking_rl.tasks import make_task

from test_train import ROOT, TINY

ON = "algo.normalize_obs=true"
PRIVILEGED = ("privileged", "state")


def _built(compose, *overrides):
    cfg = compose(*TINY, *overrides)
    validate(cfg)
    env = make_task(cfg).make_env(num_envs=2, seed=0)
    agent = make_agent(cfg.algo, env)
    agent.init_storage(cfg, env.device)
    torch.manual_seed(0)
    with torch.no_grad():  # as the collector collects
        batch = env.rollout(20, agent.policy, break_when_any_done=False)
    return cfg, agent, batch


def _shifted(batch):
    """``batch`` with observations far from zero mean and unit variance (the norm then changes every input)."""
    out = batch.clone()
    out.set("observation", 3.0 * batch.get("observation") + 2.0)
    out.set(("next", "observation"), 3.0 * batch.get(("next", "observation")) + 2.0)
    return out


def _networks(agent):
    """``(module, online params, target params, output key)`` of each network of the loss that has a target copy;
    TD3's twin critics: the first of each."""
    loss = agent.loss
    if hasattr(loss, "qvalue_network_params"):  # TD3
        return [(loss.actor_network, loss.actor_network_params, loss.target_actor_network_params, "action"),
                (loss.qvalue_network, loss.qvalue_network_params[0], loss.target_qvalue_network_params[0],
                 "state_action_value")]
    if hasattr(loss, "actor_network_params"):  # DDPG
        return [(loss.actor_network, loss.actor_network_params, loss.target_actor_network_params, "action"),
                (loss.value_network, loss.value_network_params, loss.target_value_network_params,
                 "state_action_value")]
    return [(loss.value_network, loss.value_network_params, loss.target_value_network_params, "action_value")]


def _output(module, params, td, key):
    with params.to_module(module):
        return module(td.clone()).get(key)


@pytest.mark.parametrize("algo", ["dddqn", "ddpg", "td3", "td3 algo.privileged_critic=true"])
def test_the_target_networks_read_the_current_statistics(compose, algo):
    """One RunningNorm, outside every network's parameters and buffers (TorchRL copies those into the targets, and
    its updaters would leave statistics among them frozen there): after the statistics and the weights have moved,
    a target network given its online network's weights gives the online output, also after a further update of
    the statistics."""
    cfg, agent, batch = _built(compose, *f"algo={algo}".split(), ON, "collector.learning_starts=0")
    norm = agent.obs_norm
    assert isinstance(norm, RunningNorm) and norm.count.item() == 0
    keys = {k for _, online, target, _ in _networks(agent) for p in (online, target) for k in p.keys(True, True)}
    assert not any(k[-1] in ("count", "mean", "var") for k in keys)  # the statistics are no network's state
    agent.learn(_shifted(batch), frames=batch.numel(), total_frames=10 * batch.numel())  # statistics, then 2 updates
    assert agent.num_updates == 2 and norm.count.item() == batch.numel()
    td = _shifted(batch)[:, :5].reshape(-1)
    assert (norm(td.get("observation")) - td.get("observation")).abs().max() > 0.1  # not the identity
    for module, online, target, key in _networks(agent):
        assert any(not torch.equal(a, b) for a, b in zip(online.values(True, True), target.values(True, True)))
        target.data.update_(online.data)  # equal weights
        torch.testing.assert_close(_output(module, target, td, key), _output(module, online, td, key), rtol=0, atol=0)
    norm.update(3.0 * td.get("observation"))  # the statistics move again: the targets follow at once
    for module, online, target, key in _networks(agent):
        torch.testing.assert_close(_output(module, target, td, key), _output(module, online, td, key), rtol=0, atol=0)


@pytest.mark.parametrize("privileged", [False, True])
def test_a_critic_normalises_the_observation_and_not_the_privileged_state(compose, privileged):
    extra = ["algo.privileged_critic=true"] if privileged else []
    _, agent, batch = _built(compose, "algo=td3", ON, *extra)
    agent.obs_norm.update(3.0 * batch.get("observation") + 2.0)
    critic = next(m for m in agent.loss.qvalue_network.modules() if isinstance(m, SharedNormInput))
    assert critic.norm is agent.obs_norm and isinstance(critic.module, QCritic)
    actor = next(m for m in agent.actor.modules() if isinstance(m, SharedNormInput))
    assert actor.norm is agent.obs_norm
    obs, action = batch.get("observation"), batch.get("action")
    rest = [batch.get(PRIVILEGED)] if privileged else []
    with torch.no_grad():
        torch.testing.assert_close(critic(obs, *rest, action), critic.module(agent.obs_norm(obs), *rest, action),
                                   rtol=0, atol=0)


@pytest.mark.parametrize("algo", ["dddqn", "ddpg"])
def test_the_statistics_count_each_batch_before_its_updates_and_keep_the_raw_observations(compose, algo):
    """Also the batches before collector.learning_starts (random warm-up frames) enter the statistics; the updates of
    a batch see its frames counted; the replay buffer holds the raw observations."""
    _, agent, batch = _built(compose, f"algo={algo}", ON, "collector.learning_starts=80")
    seen = []
    update = agent.update
    agent.update = lambda sample: (seen.append(agent.obs_norm.count.item()), update(sample))[1]
    n = batch.numel()
    agent.learn(batch, frames=n, total_frames=10 * n)  # 40 frames: before learning_starts, no update
    assert agent.obs_norm.count.item() == n and seen == []
    second = _shifted(batch)
    agent.learn(second, frames=2 * n, total_frames=10 * n)  # 80 frames: two updates
    assert seen == [2 * n, 2 * n]
    obs = batch.get("observation")
    both = torch.cat([obs, second.get("observation")]).reshape(-1, obs.shape[-1])
    torch.testing.assert_close(agent.obs_norm.mean, both.mean(0), atol=1e-5, rtol=0)
    torch.testing.assert_close(agent.obs_norm.var, both.var(0, unbiased=False), atol=1e-4, rtol=1e-5)
    stored = agent.buffer[:2 * n].get("observation")
    assert torch.equal(stored.sort(0).values, both.sort(0).values)


@pytest.mark.parametrize("algo", ["dddqn", "td3"])
def test_default_off_leaves_the_networks_as_they_were(compose, algo):
    cfg, agent, _ = _built(compose, f"algo={algo}")
    assert cfg.algo.normalize_obs is False and agent.obs_norm is None
    modules = [agent.policy] + [module for module, *_ in _networks(agent)]
    assert not any(isinstance(m, SharedNormInput) for net in modules for m in net.modules())
    assert set(agent.policy_state_dict()) == {"loss", "policy"}


@pytest.mark.parametrize("algo", ["dddqn", "td3"])
def test_a_checkpoint_older_than_the_key_evaluates_without_normalisation(compose, tmp_path, algo):
    """checkpoint.ADDED_KEYS: a DQN or DDPG checkpoint written before algo.normalize_obs loads with it false."""
    cfg, agent, _ = _built(compose, f"algo={algo}")
    config = OmegaConf.to_container(cfg, resolve=True)
    del config["algo"]["normalize_obs"]
    path = tmp_path / "old.pt"
    ckpt.save(path, {"agent": agent.policy_state_dict(), "config": config})
    loaded, loaded_cfg = load_agent(path)
    assert loaded_cfg.algo.normalize_obs is False and loaded.obs_norm is None
    for a, b in zip(agent.actor.parameters(), loaded.actor.parameters()):
        assert torch.equal(a, b)


@pytest.mark.parametrize("algo", ["dddqn", "td3"])
def test_a_normalised_run_stores_its_statistics_and_evaluate_reproduces_it(compose, tmp_path, algo):
    """TINY (400 frames, 80 of them random warm-up): the statistics count every collected frame and none of the
    validations' and the evaluation's; last.pt, best.pt and final.pt hold them; final.pt evaluated by the evaluate
    app with the run's settings gives the run's eval.json."""
    run = tmp_path / "run"
    results = train(compose(f"algo={algo}", ON, *TINY), run)
    assert results["train_frames"] == 400
    last = ckpt.load(run / "checkpoints" / "last.pt")["agent"]["obs_norm"]
    assert last["count"].item() == 400
    assert (last["mean"].abs() > 0).any() and (last["var"] != 1.0).any()
    final = ckpt.load(run / "checkpoints" / "final.pt")["agent"]["obs_norm"]
    best = ckpt.load(run / "checkpoints" / "best.pt")["agent"]["obs_norm"]
    assert all(torch.equal(final[k], best[k]) for k in final)  # eval.select=best: the best's statistics
    agent, _ = load_agent(run / "checkpoints" / "final.pt")
    assert all(torch.equal(getattr(agent.obs_norm, k), final[k]) for k in final)
    out = tmp_path / "eval"
    proc = apps.run([sys.executable, "-m", "tracking_rl.evaluate", f"checkpoint={run / 'checkpoints' / 'final.pt'}",
                     f"hydra.run.dir={out}"], cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[-3000:]
    again = json.loads((out / "eval.json").read_text())
    own = json.loads((run / "eval.json").read_text())
    assert again == {k: v for k, v in own.items() if k not in ("train_frames", "selected_frames")}
