"""Full-state checkpoints: networks, optimizers, targets, replay buffer, RNG states, counters.

``save`` writes atomically (temporary file, then rename) so a run killed mid-write keeps its last
good checkpoint.
"""
from __future__ import annotations

import copy
import dataclasses
import random
from pathlib import Path

import numpy as np
import torch

from tracking_rl.core import atomic
from tracking_rl.core import schema as S


def rng_state() -> dict:
    return {"torch": torch.get_rng_state(), "numpy": np.random.get_state(), "python": random.getstate()}


def set_rng_state(state: dict) -> None:
    torch.set_rng_state(state["torch"])
    np.random.set_state(state["numpy"])
    random.setstate(state["python"])


def seed_everything(seed: int) -> None:
    torch.manual_seed(seed)
    np.random.seed(seed % 2**32)
    random.seed(seed)


def save(path: str | Path, payload: dict) -> Path:
    return atomic.save_torch(path, payload)


def load(path: str | Path) -> dict:
    """Load a checkpoint, with an error that names the path when it is missing or not a checkpoint."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"checkpoint: no file at {path} (expected a .pt file written by tracking_rl.train)")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as err:
        raise ValueError(f"checkpoint: {path} is not a readable torch checkpoint: {err}") from err
    if not isinstance(payload, dict) or "agent" not in payload or "config" not in payload:
        raise ValueError(f"checkpoint: {path} lacks the 'agent' and 'config' entries tracking_rl.train writes")
    payload["config"] = upgrade_config(payload["config"])
    return payload


#: configs saved before tasks and agents were classes named by ``_target_`` (0.1.0) name the task and the
#: algorithm family by string; these are the classes those names meant
LEGACY_TASK_CLASSES = {"ibvs": "tracking_rl.tasks.ibvs.IBVSTask", "occlusion": "tracking_rl.tasks.occlusion.OcclusionTask",
                       "gym": "tracking_rl.tasks.gym.GymTask", "mot": "tracking_rl.tasks.mot.MOTTask"}
LEGACY_AGENT_CLASSES = {"dqn": "tracking_rl.agents.value.ValueAgent",
                        "ddpg": "tracking_rl.agents.actor_critic.ActorCriticAgent"}


def upgrade_config(config: dict) -> dict:
    """A checkpoint's config as today's schema has it: an older one gets ``task._target_`` from its task name and
    ``algo._target_`` in place of the ``family`` key of ``algo``, ``task.peers.supervision`` in place of
    ``task.supervision`` and the :data:`ADDED_KEYS`, so that it can be evaluated and resumed."""
    task, algo = config.get("task"), config.get("algo")
    if isinstance(task, dict) and "_target_" not in task and task.get("name") in LEGACY_TASK_CLASSES:
        config["task"] = {"name": task["name"], "_target_": LEGACY_TASK_CLASSES[task["name"]],
                          **{k: v for k, v in task.items() if k != "name"}}
    if isinstance(algo, dict) and "_target_" not in algo and algo.get("family") in LEGACY_AGENT_CLASSES:
        rest = {k: v for k, v in algo.items() if k not in ("name", "family")}
        config["algo"] = {"name": algo.get("name"), "_target_": LEGACY_AGENT_CLASSES[algo["family"]], **rest}
    if isinstance(task, dict) and task.get("name") == "mot" and "supervision" in config["task"]:
        # task.supervision (trackers' ByteTrack keyword arguments) became task.peers.supervision
        config["task"].setdefault("peers", {"sort": {}, "supervision": {}, "ocsort": {}, "botsort": {}})
        config["task"]["peers"]["supervision"] = config["task"].pop("supervision")
    for section, key, value, *only in ADDED_KEYS:  # keys added since: an older run ran with their defaults
        tasks, agents = (list(only) + [None, None])[:2]
        if tasks and (config.get("task") or {}).get("name") not in tasks:
            continue
        if agents and (config.get("algo") or {}).get("_target_") not in agents:
            continue
        if "." in section:  # a nested section, where the config has it (a scene without targets gains none)
            node = config
            for part in section.split("."):
                node = node.get(part) if isinstance(node, dict) else None
        else:
            node = config.setdefault(section, {}) if section else config
        if isinstance(node, dict) and key not in node:
            node[key] = copy.deepcopy(value)
    return config


#: keys added to the schema since checkpoints were first written, with the default that reproduces an older run:
#: (section, key, value[, the task names it belongs to[, the agent classes (algo._target_) it belongs to]]); section
#: "" is the root, a dotted one ("scene.targets") is filled in only where the config has it
ADDED_KEYS = (
    ("optim", "compile", False),
    ("", "sensing", {"latency": 0, "dropout": {"p_enter": 0.0, "p_exit": 0.5, "miss_bad": 1.0},
                     "attitude_noise_deg": 0.0, "attitude_bias_deg": 0.0}),
    ("", "preset", "ideal"),
    ("task", "state_attitude", False, ("ibvs", "occlusion")),
    ("task", "state_command", False, ("ibvs", "occlusion")),
    ("task", "state_found", False, ("ibvs", "occlusion")),
    ("task", "state_altitude", False, ("ibvs", "occlusion")),
    ("task", "history", 0, ("ibvs", "occlusion")),
    ("task", "residual", None, ("ibvs", "occlusion")),
    ("task", "residual_scale", 0.5, ("ibvs", "occlusion")),
    ("algo", "zero_init", False, None, ("tracking_rl.agents.actor_critic.ActorCriticAgent",)),
    ("algo", "critic_warmup", 0, None, ("tracking_rl.agents.actor_critic.ActorCriticAgent",)),
    ("algo", "privileged_critic", False, None, ("tracking_rl.agents.value.ValueAgent",
                                                "tracking_rl.agents.actor_critic.ActorCriticAgent",
                                                "tracking_rl.agents.ppo.PPOAgent")),
    ("algo", "normalize_obs", False, None, ("tracking_rl.agents.value.ValueAgent",
                                            "tracking_rl.agents.actor_critic.ActorCriticAgent",
                                            "tracking_rl.agents.ppo.PPOAgent")),
    ("algo", "n_step", 1, None, ("tracking_rl.agents.value.ValueAgent",
                                 "tracking_rl.agents.actor_critic.ActorCriticAgent")),  # an older run: one-step TD
    ("algo.noise", "scale_range", None, None, ("tracking_rl.agents.actor_critic.ActorCriticAgent",)),  # one std
    ("algo", "clip_anneal", False, None, ("tracking_rl.agents.ppo.PPOAgent",)),  # an older run: a constant clip range
    ("eval", "video", 0),
    ("eval", "visible_threshold", 0.5),  # an older run had no occlusion task; its visible fraction counted at 0.5
    ("", "video", {"codec": "vp8", "fps": None, "inset": True}),
    ("logger", "video_every_frames", 0),
    ("scene.targets", "stop_prob", 0.0),  # an older run's targets never stopped
    ("scene.targets", "stop_mean_s", 2.0),
    ("scene.mot", "burst", {"miss_rate": 0.0, "mean_length": 8.0}),  # an older run's detector had no miss bursts
    ("scene.mot", "ego", {"translation_std": 0.0, "rotation_std": 0.0, "scale_std": 0.0,
                          "correlation": 0.95}),  # an older run's camera was static
    ("task.association", "cmc", "none", ("mot",)),  # an older run's trackers had no camera-motion compensation
    ("env", "randomize", {"attitude_tau": None, "wind_speed": None, "gust_std": None, "latency": None,
                          "dropout": {"p_enter": None, "p_exit": None, "miss_bad": None}}),  # an older run: fixed values
    ("controller", "dodge_kf", dataclasses.asdict(S.DodgeKFController())),  # no older run used it: the schema's
)
