"""``python -m tracking_rl.train``: one training loop for every task and algorithm (a Hydra app).

collect (TorchRL ``Collector``) -> replay buffer -> ``agent.update`` -> target update -> log / validate /
checkpoint, then a final held-out evaluation that writes ``eval.json`` and the plots. With
``eval.select=best`` (default) the final evaluation uses the policy that scored best (``objective``) on the
periodic validation episodes (``eval.val_seed``), which are disjoint from the held-out test episodes
(``eval.seed``); ``eval.select=last`` takes the policy as it is at the end. The run directory
holds Hydra's resolved config (``.hydra/``), ``metrics.csv``, ``checkpoints/``, ``eval.json`` and PNG plots.
"""
from __future__ import annotations

import json
import logging
import math
from pathlib import Path

import hydra
import torch
from omegaconf import DictConfig, OmegaConf
from torchrl.collectors import Collector

from tracking_rl import checkpoint as ckpt
from tracking_rl.agents.factory import make_agent
from tracking_rl.buffers import TRANSITION_KEYS, make_buffer
from tracking_rl.config import run_dir, validate
from tracking_rl.evaluation import evaluate_policy
from tracking_rl.loggers import MetricsLog
from tracking_rl.plots import plot_errors, plot_returns
from tracking_rl.tasks import make_env

log = logging.getLogger("tracking_rl.train")


def train(cfg: DictConfig, out: Path) -> dict:
    validate(cfg)
    torch.set_num_threads(int(cfg.threads))
    ckpt.seed_everything(int(cfg.seed))
    env = make_env(cfg)
    agent = make_agent(cfg.algo, env)
    buffer = make_buffer(cfg.buffer, int(cfg.optim.batch_size))
    prioritized = cfg.buffer.kind == "prioritized"
    total = int(cfg.collector.total_frames)
    fpb = int(cfg.collector.frames_per_batch)
    if fpb % env.batch_size.numel():
        raise ValueError(f"collector.frames_per_batch: expected a multiple of env.num_envs={env.batch_size.numel()}, got {fpb}")

    state = {"frames": 0, "batches": 0, "next_eval": int(cfg.eval.every_frames), "next_ckpt": int(cfg.checkpointing.every_frames),
             "episode_frames": [], "episode_returns": [], "losses": {}, "best": None}
    last = out / "checkpoints" / "last.pt"
    last.parent.mkdir(parents=True, exist_ok=True)
    resumed = None
    if cfg.resume and last.is_file():
        resumed = ckpt.load(last)
        agent.load_state_dict(resumed["agent"])
        buffer.load_state_dict(resumed["buffer"])
        state.update(resumed["train"])
        log.info("resumed from %s at %d frames", last, state["frames"])
    elif cfg.resume:
        log.info("resume=true but %s does not exist: starting a new run", last)
    metrics = MetricsLog(out, cfg, start_frames=state["frames"])

    remaining = max(total - state["frames"], 0)
    collector = None
    if remaining > 0:
        collector = Collector(
            env, agent.policy, frames_per_batch=fpb, total_frames=remaining,
            init_random_frames=max(int(cfg.collector.init_random_frames) - state["frames"], 0),
            trust_policy=True, auto_register_policy_transforms=False,
        )
        if resumed is not None:
            load_env_state(env, resumed["env"])
            ckpt.set_rng_state(resumed["rng"])
            collector.reset()

    bar = None
    if cfg.progress and collector is not None:
        from tqdm import tqdm

        bar = tqdm(total=total, initial=state["frames"], unit="frames", dynamic_ncols=True, desc=f"{cfg.task.name}/{cfg.algo.name}")
    losses: dict[str, list[float]] = state["losses"]  # since the last log row (kept in checkpoints)
    for batch in collector or ():
        n = batch.numel()
        state["frames"] += n
        state["batches"] += 1
        agent.exploration.step(n)
        buffer.extend(batch.select(*TRANSITION_KEYS).reshape(-1))
        done = batch.get(("next", "done")).squeeze(-1)
        if done.any():
            state["episode_returns"] += batch.get(("next", "episode_reward")).squeeze(-1)[done].tolist()
            state["episode_frames"] += [state["frames"]] * int(done.sum())
        if state["frames"] >= int(cfg.collector.learning_starts):
            for _ in range(int(cfg.optim.updates_per_batch)):
                sample = buffer.sample()
                for k, v in agent.update(sample).items():
                    losses.setdefault(k, []).append(v)
                if prioritized:
                    buffer.update_tensordict_priority(sample)
        if bar is not None:
            bar.update(n)
        row = training_row(state, agent, losses) if state["batches"] % int(cfg.log.every_batches) == 0 else None
        if state["frames"] >= state["next_eval"]:
            ev = validate_and_keep_best(cfg, agent, state, out)
            row = row or {"frames": state["frames"], "updates": agent.num_updates}
            row.update({f"eval_{k}": v for k, v in ev.items()})
            if bar is not None:
                bar.set_postfix(eval_return=f"{ev['mean_return']:.1f}")
        if row is not None:
            metrics.write(row)
        if state["frames"] >= state["next_ckpt"] and state["frames"] < total:
            state["next_ckpt"] += int(cfg.checkpointing.every_frames)
            save_checkpoint(last, cfg, agent, buffer, env, state)
            collector.reset()  # start fresh episodes, exactly as a resumed run does
    if bar is not None:
        bar.close()
    if collector is not None:
        collector.shutdown()
        save_checkpoint(last, cfg, agent, buffer, env, state)
    metrics.close()

    final = policy_weights(cfg, agent)
    selected = state["frames"]
    if cfg.eval.select == "best" and state["best"] is not None:
        final = torch.load(out / "checkpoints" / "best.pt", weights_only=False)
        agent.loss.load_state_dict(final["agent"]["loss"])
        selected = state["best"]["frames"]
    torch.save(final, out / "checkpoints" / "final.pt")
    results, traces = evaluate_policy(cfg, agent.actor)
    results["train_frames"] = state["frames"]
    results["selected_frames"] = selected
    (out / "eval.json").write_text(json.dumps(results, indent=2, sort_keys=True))
    plot_errors(traces, out / "errors.png", title=f"{cfg.algo.name}: normalised image error (held-out episodes)")
    plot_returns(state["episode_frames"], state["episode_returns"], out / "returns.png",
                 title=f"{cfg.task.name} / {cfg.algo.name}: return per training episode")
    log.info("eval: %s", json.dumps(results))
    return results


def training_row(state: dict, agent, losses: dict[str, list[float]]) -> dict:
    """One ``metrics.csv`` row: counters, the mean return of the last 20 episodes, mean losses since the last row."""
    recent = state["episode_returns"][-20:]
    row = {"frames": state["frames"], "updates": agent.num_updates,
           "train_return": sum(recent) / len(recent) if recent else math.nan,
           "episodes": len(state["episode_returns"]),
           **{k: sum(v) / len(v) for k, v in losses.items()}}
    eps = getattr(agent.exploration, "eps", getattr(agent.exploration, "sigma", None))
    if eps is not None:
        row["exploration"] = float(eps)
    losses.clear()
    return row


def validate_and_keep_best(cfg, agent, state: dict, out: Path) -> dict:
    """Score the greedy policy on the validation episodes (seeds apart from training and from the held-out test);
    keep it as ``checkpoints/best.pt`` when it beats the best so far on ``cfg.objective``."""
    ev, _ = evaluate_policy(cfg, agent.actor, episodes=int(cfg.eval.train_episodes), seed=int(cfg.eval.val_seed))
    if state["best"] is None or ev[cfg.objective] > state["best"]["value"]:
        state["best"] = {"value": ev[cfg.objective], "frames": state["frames"]}
        torch.save(policy_weights(cfg, agent), out / "checkpoints" / "best.pt")
    state["next_eval"] += int(cfg.eval.every_frames)
    return ev


def policy_weights(cfg, agent) -> dict:
    """What ``tracking_rl.evaluate`` needs: the networks (with targets) and the config."""
    return {"agent": {"loss": agent.loss.state_dict(), "policy": agent.policy.state_dict()},
            "config": OmegaConf.to_container(cfg, resolve=True)}


def env_state(env) -> dict | None:
    """The simulator's state and generator (gymnasium tasks keep theirs inside gymnasium: not saved)."""
    world = getattr(env.base_env, "world", None)
    return None if world is None else world.state_dict()


def load_env_state(env, state: dict | None) -> None:
    if state is not None:
        env.base_env.world.load_state_dict(state)


def save_checkpoint(path: Path, cfg, agent, buffer, env, state) -> None:
    ckpt.save(path, {
        "config": OmegaConf.to_container(cfg, resolve=True),
        "agent": agent.state_dict(),
        "buffer": buffer.state_dict(),
        "env": env_state(env),
        "rng": ckpt.rng_state(),
        "train": dict(state),
    })


@hydra.main(config_path="../conf", config_name="config", version_base="1.3")
def main(cfg: DictConfig) -> float:
    results = train(cfg, run_dir())
    return float(results[cfg.objective])


if __name__ == "__main__":
    main()
