"""The ``update`` section: updates/s of ``agent.update(buffer.sample())`` (PPO: of a rollout's minibatch) against a
plain-torch update."""
from __future__ import annotations

import statistics
import time

import torch
from tensordict import TensorDict
from torchrl.data import Categorical

from tracking_rl.agents import make_agent
from tracking_rl.agents.buffers import make_buffer
from tracking_rl.bench.reference import PlainDDQN, PlainPPO, PlainTD3
from tracking_rl.bench.timing import _rate, compose
from tracking_rl.tasks import make_env

UPDATE_ALGOS = ("dddqn", "td3", "ppo")  # the update section: each beside a plain-torch update of the same networks


def bench_update(algo: str, min_time: float, quick: bool, compile: bool, rounds: int = 5, size: int = 20_000) -> dict:
    """Updates/s of ``agent.update(buffer.sample())`` and of the plain-torch reference on the same transitions
    (random ones of the IBVS task's shapes: the cost of an update does not depend on the values), batch
    ``optim.batch_size``, alternated ``rounds`` times (the medians are reported, ``ratio`` = project / plain).
    With ``compile``, also an agent built with ``optim.compile=true`` (``compiled_*``; ``compile_s``: the first
    calls, which compile its steps)."""
    if algo == "ppo":
        return bench_ppo_update(min_time, quick, compile, rounds, size)
    cfg = compose(["perception=oracle", f"algo={algo}", "env.num_envs=2"])
    env = make_env(cfg)
    agents = {"project": make_agent(cfg.algo, env)}
    batch_size = int(cfg.optim.batch_size)
    buffer = make_buffer(cfg.buffer, batch_size)
    spec = env.full_action_spec_unbatched["action"]
    obs_dim = int(env.observation_spec["observation"].shape[-1])
    gen = torch.Generator().manual_seed(0)
    n = 2_000 if quick else size
    obs, nobs = torch.randn(n, obs_dim, generator=gen), torch.randn(n, obs_dim, generator=gen)
    if isinstance(spec, Categorical):
        act = torch.randint(int(spec.space.n), (n,), generator=gen)
        plain = PlainDDQN(cfg.algo, obs_dim, int(spec.space.n), None)
    else:
        act = torch.rand(n, spec.shape[-1], generator=gen) * 2 - 1
        plain = PlainTD3(cfg.algo, obs_dim, int(spec.shape[-1]), None)
    rew = torch.randn(n, 1, generator=gen)
    term = torch.rand(n, 1, generator=gen) < 0.01
    buffer.extend(TensorDict({"observation": obs, "action": act,
                              "next": {"observation": nobs, "reward": rew, "done": term, "terminated": term}},
                             batch_size=[n]))
    plain.data = {"obs": obs, "act": act[:, None] if act.ndim == 1 else act, "nobs": nobs, "rew": rew,
                  "term": term.float()}
    prioritized = cfg.buffer.kind == "prioritized"

    def updater(agent):
        def update():
            sample = buffer.sample()
            agent.update(sample)
            if prioritized:
                buffer.update_tensordict_priority(sample)
        return update

    out: dict = {"batch_size": batch_size, "rounds": rounds}
    if compile:  # enough calls for every compiled step (TD3's delayed actor: both kinds)
        out["compile_s"] = _compile(agents, cfg, env, updater, max(3, int(getattr(cfg.algo, "policy_delay", 1)) + 1))
    env.close()
    return out | _alternated({name: updater(agent) for name, agent in agents.items()},
                             lambda: plain.update(batch_size), rounds, min_time)


def bench_ppo_update(min_time: float, quick: bool, compile: bool, rounds: int, size: int) -> dict:
    """PPO's row: ``agent.update`` on a minibatch of ``experiment=ibvs_ppo`` (``frames_per_batch / minibatches``
    frames) drawn from a rollout of random values in the IBVS task's shapes, against :class:`PlainPPO`."""
    cfg = compose(["perception=oracle", "experiment=ibvs_ppo", "env.num_envs=2"])
    env = make_env(cfg)
    agents = {"project": make_agent(cfg.algo, env)}
    batch_size = int(cfg.collector.frames_per_batch) // int(cfg.algo.minibatches)
    project = agents["project"]
    with torch.no_grad():  # the keys and shapes the loss reads, from a short real rollout
        short = env.rollout(4, project.policy, break_when_any_done=False)
        project.advantage(short)
    short = short.select(*project.loss_keys()).reshape(-1)
    gen = torch.Generator().manual_seed(0)
    n = 2_000 if quick else size
    rollout = short[torch.randint(short.numel(), (n,), generator=gen)].clone()
    spec = env.full_action_spec_unbatched["action"]
    low, high = spec.space.low, spec.space.high
    for key in ("observation", "advantage", "value_target"):
        rollout.set(key, torch.randn(rollout.get(key).shape, generator=gen))
    rollout.set("action", low + (high - low) * (0.05 + 0.9 * torch.rand(rollout.get("action").shape, generator=gen)))
    with torch.no_grad():  # the collecting policy's log-prob of those actions
        rollout.set(project.loss.tensor_keys.sample_log_prob,
                    project.actor.get_dist(rollout.select("observation")).log_prob(rollout.get("action")))
    plain = PlainPPO(cfg.algo, rollout.get("observation").shape[-1], low, high, None)
    plain.data = {"obs": rollout.get("observation"), "act": rollout.get("action"),
                  "logp": rollout.get(project.loss.tensor_keys.sample_log_prob), "adv": rollout.get("advantage"),
                  "target": rollout.get("value_target")}

    def updater(agent):
        return lambda: agent.update(rollout[torch.randint(n, (batch_size,))])

    out: dict = {"batch_size": batch_size, "rounds": rounds}
    if compile:
        out["compile_s"] = _compile(agents, cfg, env, updater, 3)
    env.close()
    return out | _alternated({name: updater(agent) for name, agent in agents.items()},
                             lambda: plain.update(batch_size), rounds, min_time)


def _compile(agents: dict, cfg, env, updater, calls: int) -> float:
    """Add ``agents["compiled"]`` (``optim.compile=true``) and the seconds its first ``calls`` updates take."""
    agents["compiled"] = make_agent(cfg.algo, env, compile=True)
    start = time.perf_counter()
    for _ in range(calls):
        updater(agents["compiled"])()
    return time.perf_counter() - start


def _alternated(updates: dict, plain, rounds: int, min_time: float) -> dict:
    """Updates/s of each of ``updates`` (``project``, and ``compiled`` if there) and of ``plain``, alternated
    ``rounds`` times; the medians and their ratios to the plain update."""
    rates: dict[str, list[float]] = {name: [] for name in [*updates, "plain"]}
    for _ in range(rounds):
        for name, update in updates.items():
            rates[name].append(_rate(update, 1, min_time)["per_s"])
        rates["plain"].append(_rate(plain, 1, min_time)["per_s"])
    med = {name: statistics.median(r) for name, r in rates.items()}
    out = {"project_updates_per_s": med["project"], "plain_updates_per_s": med["plain"],
           "ratio": med["project"] / med["plain"]}
    if "compiled" in med:
        out.update({"compiled_updates_per_s": med["compiled"], "compiled_ratio": med["compiled"] / med["plain"]})
    return out
