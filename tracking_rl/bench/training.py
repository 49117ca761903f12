"""The ``train`` section: one short ``train()`` run per algorithm, its frames/s and its time split."""
from __future__ import annotations

import json
import tempfile
import time
from pathlib import Path

import tracking_rl.experiment.training as train_mod
from tracking_rl.agents import agent_class
from tracking_rl.bench.timing import _timed, compose

TRAIN_ALGOS = ("dddqn", "td3", "ppo", "td3_recipe")
#: ppo's section: the on-policy family at many envs on preset=realistic (rollouts of num_envs x T frames)
PPO_TRAIN = {"num_envs": 1024, "steps": 16, "batches": 4, "quick_num_envs": 64}
#: td3_recipe's section: experiment=ibvs_td3_recipe (TD3 at 256 envs x 8 steps a batch, 8 updates of 4096, n_step 3,
#: history, privileged critic, running statistics, preset=realistic): a batch at random, then ``batches`` more; the
#: updates start after the first
TD3_RECIPE_TRAIN = {"batches": 4, "quick_num_envs": 16, "quick_batch_size": 64}


def train_overrides(algo: str, quick: bool, threads: int) -> list[str]:
    common = [f"algo={algo}", "progress=false", "logger=none", f"threads={threads}",
              "eval.every_frames=100000", "checkpointing.every_frames=100000"]
    if algo == "ppo":
        n = PPO_TRAIN["quick_num_envs"] if quick else PPO_TRAIN["num_envs"]
        fpb = n * PPO_TRAIN["steps"]
        return common + ["preset=realistic", f"env.num_envs={n}", f"collector.frames_per_batch={fpb}",
                         f"collector.total_frames={fpb * PPO_TRAIN['batches']}", "algo.epochs=5",
                         "algo.minibatches=4", "eval.episodes=2", "log.every_batches=1"]
    if algo == "td3_recipe":
        common = ["experiment=ibvs_td3_recipe"] + common[1:]
        n = TD3_RECIPE_TRAIN["quick_num_envs"] if quick else 256
        fpb = n * 8
        sizes = [f"env.num_envs={n}", f"optim.batch_size={TD3_RECIPE_TRAIN['quick_batch_size']}"] if quick else []
        return common + sizes + [f"collector.frames_per_batch={fpb}", f"collector.init_random_frames={fpb}",
                                 f"collector.learning_starts={fpb}",
                                 f"collector.total_frames={fpb * (1 + TD3_RECIPE_TRAIN['batches'])}",
                                 "eval.episodes=2", "eval.train_episodes=2", "log.every_batches=1"]
    if quick:
        return common + ["collector.total_frames=400", "collector.frames_per_batch=200",
                         "collector.init_random_frames=200", "collector.learning_starts=200",
                         "optim.updates_per_batch=5", "optim.batch_size=32", "eval.episodes=1", "env.max_steps=50"]
    return common + ["collector.total_frames=4000", "eval.episodes=2"]


def bench_train(algo: str, quick: bool, threads: int) -> dict:
    """Throughput of one short ``train()`` run and its time split. ``train_frames_per_s`` is the training loop's own
    figure (its ``timing.json``): frames over the seconds spent collecting (``collect_s``: the env and the policy's
    forward passes) and learning (``learn_s``: the family's learning step, a replay buffer's extend and samples or
    PPO's GAE and epochs; ``update_s`` of it in the gradient steps). The rest of the loop is ``validate_s`` (the
    periodic validations) and ``other_s`` (log rows, checkpoints); ``outside_s`` is the run's set-up, its final
    checkpoint and its held-out evaluation. ``frames_per_s`` counts every second of the run (``run_s``), a short
    run's set-up included; ``eval_s`` is the time in every evaluation, validations and the held-out one."""
    cfg = compose(train_overrides(algo, quick, threads))
    timers = {"update_s": 0.0, "updates": 0, "eval_s": 0.0}
    make_agent, make_task = train_mod.make_agent, train_mod.make_task

    def timed_make_agent(*args, **kwargs):
        agent = make_agent(*args, **kwargs)
        agent.update = _timed(agent.update, timers, "update_s", count="updates")
        return agent

    def timed_make_task(*args, **kwargs):
        task = make_task(*args, **kwargs)
        task.evaluate = _timed(task.evaluate, timers, "eval_s")
        return task

    train_mod.make_agent, train_mod.make_task = timed_make_agent, timed_make_task
    try:
        with tempfile.TemporaryDirectory(prefix="tracking_rl_bench_") as tmp:
            t0 = time.perf_counter()
            results = train_mod.train(cfg, Path(tmp))
            run_s = time.perf_counter() - t0
            loop = json.loads((Path(tmp) / "timing.json").read_text())
    finally:
        train_mod.make_agent, train_mod.make_task = make_agent, make_task
    frames = int(results["train_frames"])
    return {
        "frames": frames,
        "run_s": run_s,
        "frames_per_s": frames / run_s,
        "train_frames_per_s": loop["train_frames_per_s"],
        "collect_s": loop["collect_seconds"],
        "learn_s": loop["learn_seconds"],
        "update_s": timers["update_s"],
        "updates": timers["updates"],
        "updates_per_s": timers["updates"] / timers["update_s"] if timers["update_s"] > 0 else None,
        "validate_s": loop["validate_seconds"],
        "other_s": loop["other_seconds"],
        "outside_s": run_s - loop["train_seconds"],
        "eval_s": timers["eval_s"],
        "num_envs": int(cfg.env.num_envs),
        "preset": str(cfg.preset),
        "batch_size": (int(cfg.collector.frames_per_batch) // int(cfg.algo.minibatches) if cfg.algo.name == "ppo"
                       else int(cfg.optim.batch_size)),  # ppo: its minibatch
        "agent": agent_class(cfg.algo).__name__,
    }
