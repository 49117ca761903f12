"""The ``update`` section: updates/s of ``agent.update(buffer.sample())`` against a plain-torch update."""
from __future__ import annotations

import statistics
import time

import torch
from tensordict import TensorDict
from torchrl.data import Categorical

from tracking_rl.agents import make_agent
from tracking_rl.agents.buffers import make_buffer
from tracking_rl.bench.reference import PlainDDQN, PlainTD3
from tracking_rl.bench.timing import _rate, compose
from tracking_rl.tasks import make_env

UPDATE_ALGOS = ("dddqn", "td3")  # the update section: each beside a plain-torch update of the same networks


def bench_update(algo: str, min_time: float, quick: bool, compile: bool, rounds: int = 5, size: int = 20_000) -> dict:
    """Updates/s of ``agent.update(buffer.sample())`` and of the plain-torch reference on the same transitions
    (random ones of the IBVS task's shapes: the cost of an update does not depend on the values), batch
    ``optim.batch_size``, alternated ``rounds`` times (the medians are reported, ``ratio`` = project / plain).
    With ``compile``, also an agent built with ``optim.compile=true`` (``compiled_*``; ``compile_s``: the first
    calls, which compile its steps)."""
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
    if compile:
        agents["compiled"] = make_agent(cfg.algo, env, compile=True)
        start = time.perf_counter()
        for _ in range(max(3, int(getattr(cfg.algo, "policy_delay", 1)) + 1)):  # every compiled step, both kinds
            updater(agents["compiled"])()
        out["compile_s"] = time.perf_counter() - start
    env.close()
    rates: dict[str, list[float]] = {name: [] for name in [*agents, "plain"]}
    for _ in range(rounds):
        for name, agent in agents.items():
            rates[name].append(_rate(updater(agent), 1, min_time)["per_s"])
        rates["plain"].append(_rate(lambda: plain.update(batch_size), 1, min_time)["per_s"])
    med = {name: statistics.median(r) for name, r in rates.items()}
    out.update({"project_updates_per_s": med["project"], "plain_updates_per_s": med["plain"],
                "ratio": med["project"] / med["plain"]})
    if compile:
        out.update({"compiled_updates_per_s": med["compiled"], "compiled_ratio": med["compiled"] / med["plain"]})
    return out
