import math

import pytest
import torch
from tensordict import TensorDict
from torch import nn
from torchrl.data import Categorical
from torchrl.modules import QValueActor
from torchrl.objectives import DQNLoss, HardUpdate

from tracking_rl.agents import make_agent
from tracking_rl.agents.networks import DuelingQNet, dueling_q
from tracking_rl.agents.buffers import TRANSITION_KEYS
from tracking_rl.tasks import make_env


def test_dueling_combination_is_eq_5():
    v, a = torch.tensor([[2.0]]), torch.tensor([[1.0, 2.0, 6.0]])
    assert torch.allclose(dueling_q(v, a), torch.tensor([[0.0, 1.0, 5.0]]))
    # identifiable: a constant added to every advantage changes nothing
    assert torch.allclose(dueling_q(v, a + 7.0), dueling_q(v, a))


@pytest.mark.parametrize("double", [False, True])
def test_double_estimate_uses_online_argmax_and_target_value(double):
    spec = Categorical(2)
    net = nn.Linear(1, 2, bias=False)
    loss = DQNLoss(QValueActor(net, in_keys=["observation"], spec=spec), delay_value=True, double_dqn=double,
                   action_space=spec, loss_function="l2")
    loss.make_value_estimator(gamma=0.5)
    HardUpdate(loss, value_network_update_interval=1000)  # targets are set by hand below
    with torch.no_grad():
        net.weight.copy_(torch.tensor([[1.0], [2.0]]))                     # online: Q(s') = [1, 2] -> argmax 1
        loss.target_value_network_params["module", "0", "module", "weight"].copy_(torch.tensor([[5.0], [3.0]]))  # target: [5, 3]
    td = TensorDict({"observation": torch.ones(1, 1), "action": torch.tensor([0]),
                     "next": {"observation": torch.ones(1, 1), "reward": torch.zeros(1, 1),
                              "done": torch.zeros(1, 1, dtype=torch.bool), "terminated": torch.zeros(1, 1, dtype=torch.bool)}}, [1])
    # Q(s, a=0) = 1; DQN: y = 0.5 * max target = 2.5; DDQN: y = 0.5 * target[argmax online] = 1.5
    y = 1.5 if double else 2.5
    assert loss(td)["loss"].item() == pytest.approx((1.0 - y) ** 2)


@pytest.mark.parametrize("algo,double,dueling", [("dqn", False, False), ("ddqn", True, False), ("dddqn", True, True)])
def test_dqn_family_configs_pick_the_estimator_and_head(compose, algo, double, dueling):
    cfg = compose(f"algo={algo}")
    agent = make_agent(cfg.algo, make_env(cfg, num_envs=2))
    assert agent.loss.double_dqn is double
    assert any(isinstance(m, DuelingQNet) for m in agent.actor.modules()) is dueling


def _batch(env, n=64):
    td = env.rollout(n // env.batch_size.numel(), break_when_any_done=False)
    return td.select(*TRANSITION_KEYS).reshape(-1)


@pytest.mark.parametrize("algo", ["dqn", "ddqn", "dddqn", "ddpg", "td3", "per_ddpg"])
def test_each_algorithm_updates_its_networks_and_targets(compose, algo):
    torch.manual_seed(0)
    cfg = compose(f"algo={algo}")
    env = make_env(cfg, num_envs=4)
    agent = make_agent(cfg.algo, env)
    before = {k: v.clone() for k, v in agent.loss.state_dict().items()}
    batch = _batch(env)
    logs = agent.update(batch)
    after = agent.loss.state_dict()
    online = [k for k in before if "target" not in k and before[k].is_floating_point()]
    target = [k for k in before if "target" in k]
    assert any(not torch.equal(before[k], after[k]) for k in online)
    assert target, "the loss keeps target networks"
    if cfg.algo.target.kind == "soft":
        assert any(not torch.equal(before[k], after[k]) for k in target)
    assert all(torch.isfinite(torch.tensor(v)) for v in logs.values())
    # the loss wrote |TD error| for prioritized replay
    assert batch["td_error"].shape == batch.shape and (batch["td_error"] >= 0).all()


@pytest.mark.parametrize("algo", ["dqn", "td3", "ppo"])
def test_grad_clip_zero_steps_unclipped_and_a_negative_bound_is_an_error(compose, algo, monkeypatch):
    """algo.grad_clip: each update clips every optimizer's gradients to the bound; 0 clips none (the RL Zoo's TD3 and
    DDPG, as Stable-Baselines3's); a negative bound is a one-line error naming the key."""
    from tracking_rl.core.config import ConfigError
    from tracking_rl.experiment.validate import validate

    calls = []
    real = torch.nn.utils.clip_grad_norm_
    monkeypatch.setattr(torch.nn.utils, "clip_grad_norm_",
                        lambda params, bound: calls.append(bound) or real(params, bound))
    for bound in (0, 3):
        cfg = compose(f"algo={algo}", f"algo.grad_clip={bound}", "collector.frames_per_batch=40")
        validate(cfg)
        env = make_env(cfg, num_envs=4)
        agent = make_agent(cfg.algo, env)
        calls.clear()
        if algo == "ppo":
            agent.update(_ppo_minibatch(agent, env))
        else:
            agent.update(_batch(env))
        assert calls == ([] if bound == 0 else [3.0] * (2 if algo == "td3" else 1))  # td3's first update: both nets
    with pytest.raises(ConfigError, match=r"^algo.grad_clip: expected a gradient norm bound > 0, or 0 \(no clipping\), "
                                          r"got -1.0$"):
        validate(compose(f"algo={algo}", "algo.grad_clip=-1"))


def _ppo_minibatch(agent, env):
    """A rollout of ``agent``'s policy with GAE's advantages, flattened: what a PPO update reads."""
    with torch.no_grad():
        batch = env.rollout(5, agent.policy, break_when_any_done=False)
        agent.advantage(batch)
    return batch.reshape(-1)


def test_family_mismatch_is_a_clear_error(compose):
    cfg = compose("algo=td3")
    env = make_env(compose("algo=dqn"), num_envs=2)  # categorical action
    with pytest.raises(ValueError, match="algo=td3 needs a bounded continuous action"):
        make_agent(cfg.algo, env)


def _td3_parts(agent):
    """(actor, critic, target) parameters of a TD3 agent's loss, cloned."""
    sd = agent.loss.state_dict()
    pick = lambda word, exclude=None: {k: v.clone() for k, v in sd.items()
                                       if k.startswith(word) and (exclude is None or exclude not in k)}
    return pick("actor_network_params"), pick("qvalue_network_params"), pick("target_")


def _changed(a, b):
    return any(not torch.equal(a[k], b[k]) for k in a)


def test_td3_delays_the_actor_and_the_target_updates(compose):
    """Fujimoto et al. (2018) / TorchRL's td3.py: the critics step every update; the actor and the targets only
    on every policy_delay-th update; a critic-only update computes no actor loss."""
    torch.manual_seed(0)
    cfg = compose("algo=td3", "algo.policy_delay=3")
    env = make_env(cfg, num_envs=4)
    agent = make_agent(cfg.algo, env)
    batch = _batch(env)
    moved = []
    for k in range(7):
        actor, critic, target = _td3_parts(agent)
        assert actor and critic and target
        logs = agent.update(batch.clone())
        actor2, critic2, target2 = _td3_parts(agent)
        assert _changed(critic, critic2), k                      # the critics step on every update
        delayed = k % 3 == 0
        assert _changed(actor, actor2) is delayed, k
        assert _changed(target, target2) is delayed, k           # soft update of actor and critic targets
        assert set(logs) == ({"loss_value", "loss_actor"} if delayed else {"loss_value"}), k
        moved += [k] * _changed(target, target2)
    assert moved == [0, 3, 6] and len(moved) == math.ceil(7 / 3)


@pytest.mark.parametrize("algo", ["td3", "ddpg"])
def test_critic_warmup_holds_the_actor_still_while_the_critic_and_targets_learn(compose, algo):
    """algo.critic_warmup=N: updates 0..N-1 step the critic alone (the targets still follow on the delayed ones);
    from update N on, the schedule is the usual one (TD3: the actor on every policy_delay-th update)."""
    torch.manual_seed(0)
    cfg = compose(f"algo={algo}", "algo.critic_warmup=4")
    env = make_env(cfg, num_envs=4)
    agent = make_agent(cfg.algo, env)
    batch = _batch(env)
    delay = int(cfg.algo.policy_delay) if cfg.algo.td3 else 1
    actor_moved, target_moved = [], []
    for k in range(8):
        sd = {n: v.clone() for n, v in agent.loss.state_dict().items()}
        b = batch.clone()
        logs = agent.update(b)
        assert b["td_error"].shape == b.shape and (b["td_error"] >= 0).all(), k  # prioritized replay's |delta|
        after = agent.loss.state_dict()
        moved = lambda word: any(not torch.equal(sd[n], after[n]) for n in sd if n.startswith(word))  # noqa: E731
        assert moved("qvalue_network_params" if cfg.algo.td3 else "value_network_params"), k
        actor_moved += [k] * moved("actor_network_params")
        target_moved += [k] * moved("target_value_network_params" if not cfg.algo.td3 else "target_qvalue")
        assert ("loss_actor" in logs) is (k in actor_moved), k
    assert actor_moved == [k for k in range(4, 8) if k % delay == 0]
    assert target_moved == [k for k in range(8) if k % delay == 0]


def test_td3_critic_only_update_writes_priorities_and_matches_the_full_loss(compose):
    """A critic-only TD3 update writes |delta| of the critic loss (max over the twin critics) for PER, the
    same value TD3Loss.forward gives, and the critic loss it logs is forward's loss_qvalue."""
    torch.manual_seed(0)
    cfg = compose("algo=td3", "buffer=prioritized")
    env = make_env(cfg, num_envs=4)
    agent = make_agent(cfg.algo, env)
    batch = _batch(env)
    agent.update(batch.clone())                              # update 0: actor + targets
    ref = batch.clone()
    state = torch.get_rng_state()
    full = agent.loss(ref)                                    # what forward computes on the same noise draw
    torch.set_rng_state(state)
    logs = agent.update(batch)                                # update 1: critic only
    assert logs["loss_value"] == pytest.approx(full["loss_qvalue"].item(), rel=1e-6)
    assert torch.allclose(batch["td_error"], ref["td_error"].sqrt().reshape(batch.shape))
    assert batch["td_error"].shape == batch.shape and (batch["td_error"] >= 0).all()


@pytest.mark.parametrize("algo", ["ddpg", "dqn"])
def test_ddpg_and_dqn_update_their_targets_every_step(compose, algo):
    torch.manual_seed(0)
    cfg = compose(f"algo={algo}", "algo.target.kind=soft")
    env = make_env(cfg, num_envs=4)
    agent = make_agent(cfg.algo, env)
    batch = _batch(env)
    for k in range(4):
        before = {n: v.clone() for n, v in agent.loss.state_dict().items() if "target" in n}
        agent.update(batch.clone())
        after = agent.loss.state_dict()
        assert before and _changed(before, after), k


def test_td3_updates_are_deterministic(compose):
    def run():
        torch.manual_seed(0)
        cfg = compose("algo=td3")
        env = make_env(cfg, num_envs=4)
        agent = make_agent(cfg.algo, env)
        batch = _batch(env)
        logs = [agent.update(batch.clone()) for _ in range(3)]
        return logs, agent.loss.state_dict()

    (la, sa), (lb, sb) = run(), run()
    assert la == lb and all(torch.equal(sa[k], sb[k]) for k in sa)


@pytest.mark.xdist_group("torch_compile")  # one worker: two compiles at once share inductor's cache dir
def test_compiled_update_matches_eager(compose):
    """``optim.compile=true`` (``make_agent(..., compile=True)``) compiles the same gradient step: from the same
    initial networks and batches, the losses and the networks after three updates match the eager agent's
    (to float tolerance: the compiled kernels may sum in another order)."""
    cfg = compose("algo=dddqn")
    env = make_env(cfg, num_envs=4)
    torch.manual_seed(0)
    eager = make_agent(cfg.algo, env)
    compiled = make_agent(cfg.algo, env, compile=True)
    compiled.loss.load_state_dict(eager.loss.state_dict())
    batches = [_batch(env, 256) for _ in range(3)]  # the bench's batch: its compile reuses these graphs
    for batch in batches:
        a, b = eager.update(batch.clone()), compiled.update(batch.clone())
        assert b["loss_value"] == pytest.approx(a["loss_value"], rel=1e-4, abs=1e-6)
    for k, v in eager.loss.state_dict().items():
        assert torch.allclose(compiled.loss.state_dict()[k], v, rtol=1e-4, atol=1e-6), k
    assert compiled.num_updates == eager.num_updates == 3
