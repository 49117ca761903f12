"""The one training loop for every task and algorithm (the library behind the ``python -m tracking_rl.train`` app).

collect (TorchRL ``Collector``) -> the family's learning step (``agent.learn``: the replay buffer and its updates
for the off-policy families, the epochs over the rollout for ``ppo``) -> log / validate / checkpoint, then a final held-out evaluation that writes ``eval.json`` and the plots. With
``eval.select=best`` (default) the final evaluation uses the policy that scored best (``objective``) on the
periodic validation episodes (``eval.val_seed``), which are disjoint from the held-out test episodes
(``eval.seed``); ``eval.select=last`` takes the policy as it is at the end. The run directory
holds Hydra's resolved config (``.hydra/``), ``metrics.csv``, ``checkpoints/``, ``eval.json``, ``timing.json`` (the
wall-clock seconds the loop spent, ``TIMING``: summed over the sessions of a resumed run) and PNG plots, and with ``eval.video`` / ``logger.video_every_frames`` episode videos (``tracking_rl.experiment.videos``).
"""
from __future__ import annotations

import errno
import json
import logging
import math
import os
import shutil
import time
from pathlib import Path

import torch
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf
from torchrl.collectors import Collector
from tqdm import tqdm

from tracking_rl.agents import make_agent
from tracking_rl.core import atomic
from tracking_rl.core.rundir import (
    TRAIN_OUTPUTS,
    TRAIN_RESULTS,
    RunDirError,
    clear_failed_start,
    existing_outputs,
    open_run,
    write_hydra_files,
)
from tracking_rl.experiment import checkpoint as ckpt
from tracking_rl.experiment.loggers import MetricsLog, check_logger
from tracking_rl.experiment.validate import validate
from tracking_rl.experiment.videos import training_video, write_videos
from tracking_rl.tasks import make_task
from tracking_rl.tasks.plots import plot_returns

log = logging.getLogger("tracking_rl.train")


#: the parts of the training loop's wall-clock time in ``timing.json`` (seconds, summed over the sessions of a run):
#: waiting for the collector's next batch, the family's learning step, the periodic validation, the rest (log rows,
#: checkpoints, videos)
TIMING = ("collect", "learn", "validate", "other")

#: keys that may differ between a run and its resumption (they change how it is shown, or extend it)
RESUMABLE = ("resume", "overwrite", "progress", "logger", "report", "collector.total_frames")


def train(cfg: DictConfig, out: Path) -> dict:
    """Train and evaluate into the run directory ``out``, which this process holds for the whole run
    (``tracking_rl.core.rundir.open_run``: a lock, and no overwriting of a run without ``resume`` or ``overwrite``)."""
    validate(cfg)
    check_logger(cfg)
    out = Path(out)
    resume = bool(cfg.resume)
    with open_run(out, cfg, resume=resume, overwrite=bool(cfg.overwrite), write_config=False,
                  results=TRAIN_RESULTS):  # a directory without a checkpoint or a result is taken again
        if resume and in_sweep() and not existing_outputs(out, TRAIN_RESULTS):
            # a sweep continued with resume=true: its jobs that never started, or stopped before their first
            # checkpoint, start (a single run stays an error)
            if not clear_failed_start(out, TRAIN_OUTPUTS, TRAIN_RESULTS):
                log.info("resume=true: %s holds no run yet (a job of the sweep that never started); starting it", out)
            resume = False
        return _train(cfg, out, resume=resume)


def in_sweep() -> bool:
    """Whether this process runs a job of a Hydra multirun (``-m``)."""
    return HydraConfig.initialized() and HydraConfig.get().mode == RunMode.MULTIRUN


def resume_conflicts(saved: dict, current: dict, prefix: str = "") -> list[str]:
    """Every key (full dotted name) whose value differs between the saved and the current config, as
    ``key: saved -> current``, except the ``RESUMABLE`` ones."""
    out = []
    for key in sorted(set(saved) | set(current), key=str):
        name = f"{prefix}{key}"
        if name in RESUMABLE:
            continue
        a, b = saved.get(key, "<absent>"), current.get(key, "<absent>")
        if isinstance(a, dict) and isinstance(b, dict):
            if "name" in a and "name" in b and a["name"] != b["name"]:  # another option of a config group
                out.append(f"{name}: {a['name']!r} -> {b['name']!r}")
            else:
                out += resume_conflicts(a, b, prefix=f"{name}.")
        elif a != b and not {repr(a), repr(b)} <= {"None", "'<absent>'"}:  # a key added since, left at null
            out.append(f"{name}: {a!r} -> {b!r}")
    return out


def load_for_resume(last: Path, cfg: DictConfig, out: Path) -> dict:
    """The checkpoint to resume from, after checking that the current config can continue it."""
    if not last.is_file():
        found = existing_outputs(out, TRAIN_OUTPUTS)
        if found and not existing_outputs(out, TRAIN_RESULTS):
            raise RunDirError(f"resume=true: {out} has no checkpoint to resume (expected {last}; it holds "
                              f"{', '.join(found)}): the run there stopped before its first checkpoint: drop "
                              "resume=true to start it again")
        if found:
            raise RunDirError(f"resume=true: {out} has no checkpoint to resume (expected {last}; it holds "
                              f"{', '.join(found)}); start again with overwrite=true, or in a new directory")
        raise RunDirError(f"resume=true: {out} has no checkpoint to resume (expected {last}); drop resume=true "
                          "to start a new run there")
    resumed = ckpt.load(last)
    conflicts = resume_conflicts(resumed["config"], OmegaConf.to_container(cfg, resolve=True))
    if conflicts:
        shown = "; ".join(conflicts[:12]) + (f"; and {len(conflicts) - 12} more" if len(conflicts) > 12 else "")
        raise RunDirError(f"resume=true: the config differs from the one {last} was trained with, in keys that "
                          f"cannot change during a run: {shown}. Resume with the same settings "
                          f"(only {', '.join(RESUMABLE)} may change), or start a new run in a new directory")
    if resumed["train"]["frames"] > int(cfg.collector.total_frames):
        raise RunDirError(f"collector.total_frames: expected at least the {resumed['train']['frames']} frames "
                          f"{last} has already trained, got {cfg.collector.total_frames}")
    return resumed


def _train(cfg: DictConfig, out: Path, resume: bool) -> dict:
    last = out / "checkpoints" / "last.pt"
    resumed = load_for_resume(last, cfg, out) if resume else None
    if resumed is not None and resumed["train"]["frames"] >= int(cfg.collector.total_frames) \
            and (out / "eval.json").is_file():
        # finished: the held-out evaluation would give the same eval.json (eval.* cannot change on a resume)
        log.info("resume=true: %s finished its %d frames and holds eval.json; nothing to do", out,
                 resumed["train"]["frames"])
        return json.loads((out / "eval.json").read_text())
    write_hydra_files(out, cfg)
    torch.set_num_threads(int(cfg.threads))
    ckpt.seed_everything(int(cfg.seed))
    task = make_task(cfg)
    env = task.make_env(training=True)  # the only env with env.randomize's draws: every evaluation runs fixed values
    agent = make_agent(cfg.algo, env, compile=bool(cfg.optim.compile))
    agent.init_storage(cfg, device=env.device)  # the family owns its data: a replay buffer, or none (ppo)
    total = int(cfg.collector.total_frames)
    fpb = int(cfg.collector.frames_per_batch)

    state = _initial_state(cfg, agent, resumed, last)
    video_every = int(cfg.logger.video_every_frames)
    last.parent.mkdir(parents=True, exist_ok=True)
    metrics = MetricsLog(out, cfg, start_frames=state["frames"])

    remaining = max(total - state["frames"], 0)
    collector = _make_collector(cfg, task, env, agent, state, resumed, remaining, fpb)

    bar = None
    if cfg.progress and collector is not None:
        bar = tqdm(total=total, initial=state["frames"], unit="frames", dynamic_ncols=True, desc=f"{cfg.task.name}/{cfg.algo.name}")
    losses: dict[str, list[float]] = state["losses"]  # since the last log row (kept in checkpoints)
    seconds = state["seconds"]
    tick = time.perf_counter()
    for batch in collector or ():
        tick = _lap(seconds, "collect", tick)
        n = batch.numel()
        state["frames"] += n
        state["batches"] += 1
        agent.exploration.step(n)
        done = batch.get(("next", "done")).squeeze(-1)
        if done.any():
            state["episode_returns"] += batch.get(("next", "episode_reward")).squeeze(-1)[done].tolist()
            state["episode_frames"] += [state["frames"]] * int(done.sum())
        for k, v in agent.learn(batch, state["frames"], total).items():  # the family's learning step
            losses.setdefault(k, []).extend(v)
        tick = _lap(seconds, "learn", tick)
        if bar is not None:
            bar.update(n)
        row = training_row(state, agent, losses) if state["batches"] % int(cfg.log.every_batches) == 0 else None
        if state["frames"] >= state["next_eval"]:
            tick = _lap(seconds, "other", tick)
            ev = validate_and_keep_best(cfg, task, agent, state, out)
            tick = _lap(seconds, "validate", tick)
            row = row or {"frames": state["frames"], "updates": agent.num_updates}
            row.update({f"eval_{k}": v for k, v in ev.items()})
            if bar is not None:
                bar.set_postfix(eval_return=f"{ev['mean_return']:.1f}")
        if video_every and state["frames"] >= state["next_video"]:
            training_video(task, agent.actor, state["frames"], out, logger=metrics.logger)
            state["next_video"] += video_every
        if row is not None:
            metrics.write(row)
        if state["frames"] >= state["next_ckpt"] and state["frames"] < total:
            state["next_ckpt"] += int(cfg.checkpointing.every_frames)
            save_checkpoint(last, cfg, agent, task.env_state(env), state)
            collector.reset()  # start fresh episodes, exactly as a resumed run does
        tick = _lap(seconds, "other", tick)
    if bar is not None:
        bar.close()
    if collector is not None:
        save_checkpoint(last, cfg, agent, task.env_state(env), state)  # before shutdown: a shut-down env has no state
        collector.shutdown()
    metrics.close()

    return _final_evaluation(cfg, task, agent, state, out)


def _initial_state(cfg: DictConfig, agent, resumed: dict | None, last: Path) -> dict:
    """The training loop's counters and logs: fresh, or those of the checkpoint ``resumed`` (``last``), whose agent
    and storage it loads into ``agent`` (a ``RunDirError`` if they do not fit)."""
    state = {"frames": 0, "batches": 0, "next_eval": int(cfg.eval.every_frames), "next_ckpt": int(cfg.checkpointing.every_frames),
             "episode_frames": [], "episode_returns": [], "losses": {}, "best": None,
             "seconds": dict.fromkeys(TIMING, 0.0)}  # a checkpoint older than timing.json: counted from its resume
    video_every = int(cfg.logger.video_every_frames)
    state["next_video"] = video_every  # older checkpoints have none: the resumed state keeps this
    if resumed is not None:
        try:
            agent.load_state_dict(resumed["agent"])
            agent.load_storage_state_dict(resumed["buffer"])
        except (RuntimeError, KeyError, ValueError) as err:
            raise RunDirError(f"resume=true: {last} does not fit the agent and buffer built from this config "
                              f"(a checkpoint of another version?): {str(err)[:300]}") from err
        state.update(resumed["train"])
        log.info("resumed from %s at %d frames", last, state["frames"])
    return state


def _make_collector(cfg: DictConfig, task, env, agent, state: dict, resumed: dict | None, remaining: int, fpb: int):
    """The ``Collector`` of the ``remaining`` frames (``None`` when none remain); on a resume, the env's state and the
    random generators of the checkpoint, and fresh episodes."""
    collector = None
    if remaining > 0:
        collector = Collector(
            env, agent.policy, frames_per_batch=fpb, total_frames=remaining,
            init_random_frames=0 if agent.on_policy else max(int(cfg.collector.init_random_frames) - state["frames"], 0),
            trust_policy=True, auto_register_policy_transforms=False,
        )
        if resumed is not None:
            task.load_env_state(env, resumed["env"])
            ckpt.set_rng_state(resumed["rng"])
            collector.reset()
    return collector


def _final_evaluation(cfg: DictConfig, task, agent, state: dict, out: Path) -> dict:
    """The run's end: the selected policy (the last, or the best validated with ``eval.select=best``) saved as
    ``final.pt`` and evaluated on the held-out episodes; plots, videos, the returns plot and ``eval.json``
    (written last: a run with ``eval.json`` is complete)."""
    final = policy_weights(cfg, agent)
    selected = state["frames"]
    if cfg.eval.select == "best" and state["best"] is not None:
        final = ckpt.load(out / "checkpoints" / "best.pt")
        agent.load_policy_state_dict(final["agent"])  # with algo.normalize_obs also the statistics it validated with
        selected = state["best"]["frames"]
    save_torch(out / "checkpoints" / "final.pt", final)
    results, traces = task.evaluate(agent.actor)
    results["train_frames"] = state["frames"]
    results["selected_frames"] = selected
    task.plots(traces, out, title=cfg.algo.name)
    write_videos(task, traces, out)
    plot_returns(state["episode_frames"], state["episode_returns"], out / "returns.png",
                 title=f"{cfg.task.name} / {cfg.algo.name}: return per training episode")
    atomic.write_json(out / "timing.json", timing(state))
    atomic.write_json(out / "eval.json", results)  # last: a run with eval.json is complete (resume=true skips it)
    log.info("eval: %s", json.dumps(results))
    return results


def _lap(seconds: dict, part: str, since: float) -> float:
    """Add the time since ``since`` to ``seconds[part]``; the time now."""
    now = time.perf_counter()
    seconds[part] += now - since
    return now


def timing(state: dict) -> dict:
    """``timing.json``: the loop's wall-clock seconds (``train_seconds``, and each part of ``TIMING`` as
    ``<part>_seconds``), its frames and the training frames/s (collection and learning, the validation left out)."""
    seconds = state["seconds"]
    busy = seconds["collect"] + seconds["learn"]
    return {"train_seconds": sum(seconds.values()), **{f"{k}_seconds": v for k, v in seconds.items()},
            "train_frames": state["frames"], "train_frames_per_s": state["frames"] / busy if busy > 0 else None}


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


def validate_and_keep_best(cfg, task, agent, state: dict, out: Path) -> dict:
    """Score the greedy policy on the validation episodes (seeds apart from training and from the held-out test);
    keep it as ``checkpoints/best.pt`` when it beats the best so far on ``cfg.objective``."""
    ev, _ = task.evaluate(agent.actor, episodes=int(cfg.eval.train_episodes), seed=int(cfg.eval.val_seed))
    if state["best"] is None or ev[cfg.objective] > state["best"]["value"]:
        state["best"] = {"value": ev[cfg.objective], "frames": state["frames"]}
        save_torch(out / "checkpoints" / "best.pt", policy_weights(cfg, agent))
    state["next_eval"] += int(cfg.eval.every_frames)
    return ev


def policy_weights(cfg, agent) -> dict:
    """What ``tracking_rl.evaluate`` needs: the networks (with targets), with ``algo.normalize_obs`` the observation
    statistics (``Agent.policy_state_dict``), and the config."""
    return {"agent": agent.policy_state_dict(),
            "config": OmegaConf.to_container(cfg, resolve=True)}


def _tensor_bytes(obj) -> int:
    """The bytes of the tensors in a checkpoint payload (nested dicts, lists, TensorDicts)."""
    if isinstance(obj, torch.Tensor):
        return obj.untyped_storage().nbytes()
    if hasattr(obj, "values") and callable(obj.values):
        return sum(_tensor_bytes(v) for v in obj.values())
    if isinstance(obj, (list, tuple)):
        return sum(_tensor_bytes(v) for v in obj)
    return 0


def save_torch(path: Path, payload, save=atomic.save_torch) -> None:
    """``save(path, payload)``, a torch writer. torch reports a full disk as ``RuntimeError: ... unexpected pos``,
    with no errno: when the file system has less room than the payload's tensors, that is raised as the ``OSError``
    (ENOSPC) it is, which the app reports in one line (``tracking_rl.core.errors``). The writer's temporary file
    is gone either way (``tracking_rl.core.atomic``)."""
    try:
        save(path, payload)
    except RuntimeError as err:
        if shutil.disk_usage(path.parent).free < _tensor_bytes(payload):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path)) from err
        raise


def save_checkpoint(path: Path, cfg, agent, env_state: dict | None, state) -> None:
    save_torch(path, {
        "config": OmegaConf.to_container(cfg, resolve=True),
        "agent": agent.state_dict(),
        "buffer": agent.storage_state_dict(),  # the family's data: the replay buffer (none for ppo)
        "env": env_state,
        "rng": ckpt.rng_state(),
        "train": dict(state),
    }, save=ckpt.save)
