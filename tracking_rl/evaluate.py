"""``python -m tracking_rl.evaluate checkpoint=PATH [overrides]``: evaluate a trained agent on held-out seeds.

The agent and task are rebuilt from the config stored in the checkpoint; each override on the command line
replaces that part of it (``perception=classical`` swaps the whole perception group, ``eval.episodes=50``
one key), so a policy trained with one perception backend can be evaluated with another.
``python -m tracking_rl.evaluate policy=follow|dodge [overrides]`` evaluates a scripted, privileged reference
(``tracking_rl.agents.scripted``) on the configured task instead, ``policy=pid|ibvs`` a classical controller that
reads only the IBVS state and the altitude (``tracking_rl.agents.classical``; gains ``controller.*``),
``policy=dodge_kf`` the classical dodger of the occlusion task, which reads the Kalman estimate of the target and the
occluder discs (``tracking_rl.agents.dodge_kf``; gains ``controller.dodge_kf.*``). Returns
``objective`` of the results to a sweeper (``-m experiment=tune_pid``). Writes
``eval.json`` and ``errors.png`` to the Hydra run directory, and with ``eval.video=N`` the first N held-out
episodes as annotated videos in its ``videos/`` (``video.*``; ``tracking_rl.viz``).
"""
from __future__ import annotations

import json
import logging
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

import tracking_rl.core.schema  # noqa: F401  (registers the config schema)
from tracking_rl.agents import classical, dodge_kf, scripted
from tracking_rl.core import atomic
from tracking_rl.core.config import run_dir
from tracking_rl.core.errors import user_errors
from tracking_rl.core.orphan import end_with_parent
from tracking_rl.core.rundir import open_run
from tracking_rl.experiment import checkpoint as ckpt
from tracking_rl.experiment.policies import (
    EVAL_ONLY,
    EVAL_OUTPUTS,
    classical_policy,
    load_agent,
    merged_config,
)
from tracking_rl.experiment.validate import validate
from tracking_rl.experiment.videos import write_videos
from tracking_rl.tasks import make_task

log = logging.getLogger("tracking_rl.evaluate")

def write_results(task, results: dict, traces: dict, out: Path, title: str) -> dict:
    atomic.write_json(out / "eval.json", results)
    task.plots(traces, out, title=title)
    log.info("eval: %s", json.dumps(results))
    write_videos(task, traces, out)
    return results


def evaluate_scripted(cfg: DictConfig, out: Path) -> dict:
    """``policy=follow|dodge``: a privileged scripted reference (``tracking_rl.agents.scripted``) on the task."""
    task = make_task(cfg, action_adapter=scripted.action_adapter)
    results, traces = task.evaluate(scripted.scripted_policy(cfg.policy, cfg))
    return write_results(task, results, traces, out, f"scripted {cfg.policy}")


def evaluate_classical(cfg: DictConfig, out: Path) -> dict:
    """``policy=pid|ibvs|dodge_kf``: a classical, non-privileged controller (``tracking_rl.agents.classical``,
    ``tracking_rl.agents.dodge_kf``)."""
    task = make_task(cfg, action_adapter=classical.action_adapter)
    results, traces = task.evaluate(classical_policy(cfg, task))
    return write_results(task, results, traces, out, f"classical {cfg.policy}")


def checkpoint_config(cfg: DictConfig, overrides: list[str]) -> tuple[dict, DictConfig]:
    """``(payload, config)``: the checkpoint and the config it is evaluated with, its own with the command line's
    keys and groups merged in (``merged_config``)."""
    if not cfg.get("checkpoint"):
        raise ValueError("checkpoint: expected the path of a checkpoint (checkpoint=outputs/train/<run>/checkpoints/final.pt)")
    payload = ckpt.load(cfg.checkpoint)
    keep = [o for o in overrides if not o.startswith(EVAL_ONLY)]
    merged = merged_config(payload["config"], cfg, keep, cfg.checkpoint)
    return payload, merged


def evaluate_checkpoint(cfg: DictConfig, payload: dict, out: Path) -> dict:
    """A trained agent, evaluated with ``cfg`` (``checkpoint_config``'s)."""
    agent, cfg = load_agent(cfg.checkpoint, cfg, payload)
    task = make_task(cfg)
    results, traces = task.evaluate(agent.actor)
    return write_results(task, results, traces, out, cfg.algo.name)


@hydra.main(config_path="../conf", config_name="config", version_base="1.3")
def main(cfg: DictConfig) -> float:
    end_with_parent()  # a parallel sweep's worker stops with its sweep (tracking_rl/core/orphan.py)
    payload, overwrite = None, bool(cfg.overwrite)
    with user_errors():
        if cfg.get("policy") and cfg.get("checkpoint"):
            raise ValueError(f"policy={cfg.policy} and checkpoint=...: pass one of them")
        if cfg.get("policy"):
            validate(cfg)
        else:  # the config evaluated (and recorded in .hydra/) is the checkpoint's with the command line's merged in
            payload, cfg = checkpoint_config(cfg, list(HydraConfig.get().overrides.task))
            validate(cfg, typed=False)  # its keys and types were checked when it was trained and composed
    with user_errors(), open_run(run_dir(), cfg, outputs=EVAL_OUTPUTS, resume=False, overwrite=overwrite,
                                 resumable=False) as out:
        if cfg.get("policy") in classical.POLICIES + dodge_kf.POLICIES:
            results = evaluate_classical(cfg, out)
        elif cfg.get("policy"):
            results = evaluate_scripted(cfg, out)
        else:
            results = evaluate_checkpoint(cfg, payload, out)
    return float(results[cfg.objective])


if __name__ == "__main__":
    main()
