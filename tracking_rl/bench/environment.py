"""The ``env`` and ``occlusion`` sections: env steps/s of the raw world, the TorchRL env and the whole chain."""
from __future__ import annotations

from typing import Sequence

import torch

from tracking_rl.bench.timing import _rate, compose
from tracking_rl.tasks import make_env


def bench_env(num_envs: int, min_time: float, overrides: Sequence[str] = ()) -> dict:
    """Steps/s (env steps: one per environment per batched step) of the raw world and of the full chain."""
    cfg = compose(["perception=oracle", "algo=td3", *overrides])
    env = make_env(cfg, num_envs=num_envs, seed=0)
    gen = torch.Generator().manual_seed(0)
    space = env.action_spec.space
    action = space.low + (space.high - space.low) * torch.rand(space.low.shape, generator=gen)
    world = env.base_env.world

    with torch.no_grad():
        td = env.reset()

        def raw():
            world.step(action)
            world.project_targets()

        def stepper(e, start):
            state = {"td": start}

            def step():
                cur = state["td"]
                cur.set("action", action)
                _, state["td"] = e.step_and_maybe_reset(cur)

            return step

        # the TorchRL loops first: the raw loop moves the world without the env seeing it
        w = _rate(stepper(env, td), num_envs, min_time)
        base = env.base_env
        b = _rate(stepper(base, base.reset()), num_envs, min_time)
        r = _rate(raw, num_envs, min_time)
    env.close()
    return {
        "raw_steps_per_s": r["per_s"],
        "env_steps_per_s": b["per_s"],
        "wrapped_steps_per_s": w["per_s"],
        "env_overhead": r["per_s"] / b["per_s"],
        "chain_cost": r["per_s"] / w["per_s"],
        "ratio": w["per_s"] / r["per_s"],
        "raw_batched_steps": r["calls"],
        "wrapped_batched_steps": w["calls"],
    }
