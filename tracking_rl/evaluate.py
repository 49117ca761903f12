"""``python -m tracking_rl.evaluate checkpoint=PATH [overrides]``: evaluate a trained agent on held-out seeds.

The agent and task are rebuilt from the config stored in the checkpoint; each override on the command line
replaces that part of it (``perception=classical`` swaps the whole perception group, ``eval.episodes=50``
one key), so a policy trained with one perception backend can be evaluated with another.
``python -m tracking_rl.evaluate policy=follow|dodge [overrides]`` evaluates a scripted, privileged reference
(``tracking_rl.agents.scripted``) on the configured task instead. Writes
``eval.json`` and ``errors.png`` to the Hydra run directory.
"""
from __future__ import annotations

import json
import logging
from pathlib import Path

import hydra
from omegaconf import DictConfig, OmegaConf, open_dict

import tracking_rl.schema  # noqa: F401  (registers the config schema)
from tracking_rl import atomic
from tracking_rl import checkpoint as ckpt
from tracking_rl.agents.factory import make_agent
from tracking_rl.config import run_dir, validate
from tracking_rl.errors import user_errors
from tracking_rl.evaluation import evaluate_policy
from tracking_rl.plots import plot_errors
from tracking_rl.rundir import open_run
from tracking_rl.tasks import make_env

log = logging.getLogger("tracking_rl.evaluate")

#: keys of the command line that say where and how to evaluate, not what was trained
EVAL_ONLY = ("checkpoint", "policy", "overwrite")
#: what marks a directory as holding an evaluation already (a failed attempt may be retried in place)
EVAL_OUTPUTS = ("eval.json",)


def merged_config(saved: dict, current: DictConfig, overrides: list[str]) -> DictConfig:
    """The checkpoint's config with every key (or group) named in ``overrides`` taken from ``current``."""
    cfg = OmegaConf.create(saved)
    with open_dict(cfg):
        for item in overrides:
            key = item.split("=", 1)[0].lstrip("+~").split("@")[0]
            if key.startswith("hydra"):
                continue
            value = OmegaConf.select(current, key)
            OmegaConf.update(cfg, key, value, merge=False, force_add=True)
        cfg.checkpoint = current.checkpoint
    return cfg


def load_agent(path: str | Path, cfg: DictConfig | None = None, payload: dict | None = None):
    """Rebuild the agent stored at ``path`` (a ``last.pt`` or ``final.pt``; ``payload`` if already loaded)
    and return ``(agent, cfg)``."""
    payload = ckpt.load(path) if payload is None else payload
    cfg = cfg if cfg is not None else OmegaConf.create(payload["config"])
    env = make_env(cfg, num_envs=1)
    agent = make_agent(cfg.algo, env)
    state = payload["agent"]
    try:
        agent.loss.load_state_dict(state["loss"])
        agent.policy.load_state_dict(state["policy"])
    except (RuntimeError, KeyError) as err:
        raise ValueError(f"checkpoint: {path} does not fit algo={cfg.algo.name} on task={cfg.task.name}: {err}") from err
    env.close()
    return agent, cfg


def write_results(results: dict, traces: dict, out: Path, title: str) -> dict:
    atomic.write_json(out / "eval.json", results)
    plot_errors(traces, out / "errors.png", title=f"{title}: normalised image error (evaluation)")
    log.info("eval: %s", json.dumps(results))
    return results


def evaluate_scripted(cfg: DictConfig, out: Path) -> dict:
    """``policy=follow|dodge``: a privileged scripted reference (``tracking_rl.agents.scripted``) on the task."""
    from tracking_rl.agents.scripted import scripted_policy

    results, traces = evaluate_policy(cfg, scripted_policy(cfg.policy, cfg))
    return write_results(results, traces, out, f"scripted {cfg.policy}")


def evaluate_checkpoint(cfg: DictConfig, overrides: list[str], out: Path) -> dict:
    if not cfg.get("checkpoint"):
        raise ValueError("checkpoint: expected the path of a checkpoint (checkpoint=outputs/train/<run>/checkpoints/final.pt)")
    payload = ckpt.load(cfg.checkpoint)
    merged = merged_config(payload["config"], cfg, [o for o in overrides if not o.startswith(EVAL_ONLY)])
    agent, merged = load_agent(cfg.checkpoint, merged, payload)
    results, traces = evaluate_policy(merged, agent.actor)
    return write_results(results, traces, out, merged.algo.name)


@hydra.main(config_path="../conf", config_name="config", version_base="1.3")
def main(cfg: DictConfig) -> float:
    from hydra.core.hydra_config import HydraConfig

    with user_errors():
        validate(cfg)  # the command line's config; the checkpoint's own was checked when it was trained
    with user_errors(), open_run(run_dir(), cfg, outputs=EVAL_OUTPUTS, overwrite=bool(cfg.get("overwrite", False))) as out:
        if cfg.get("policy") and cfg.get("checkpoint"):
            raise ValueError(f"policy={cfg.policy} and checkpoint=...: pass one of them")
        if cfg.get("policy"):
            results = evaluate_scripted(cfg, out)
        else:
            results = evaluate_checkpoint(cfg, list(HydraConfig.get().overrides.task), out)
    return float(results[cfg.objective])


if __name__ == "__main__":
    main()
