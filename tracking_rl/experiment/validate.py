"""Config helpers: validation with errors that name the key, and the run directory.

The keys, their types and defaults are the schema's (``tracking_rl/core/schema.py``): Hydra rejects at composition a key
the schema does not have and a value of the wrong type. :func:`validate` (run by the apps before anything is built)
rejects what composition lets through: keys added with ``+`` that the schema does not have, and the values a type
cannot restrict (ranges, choices, keys that depend on each other), each with one line ``KEY: expected ..., got ...``.
"""
from __future__ import annotations

import dataclasses
import re
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, ListConfig, OmegaConf

from envs.config import ConfigError
from tracking_rl.core import schema as S

#: the option schemas whose discriminating key must hold this value (task.name, algo.family, ...)
_DISCRIMINATOR = {
    S.IBVSTask: ("name", "ibvs"), S.OcclusionTask: ("name", "occlusion"), S.GymTask: ("name", "gym"),
    S.MOTTask: ("name", "mot"), S.DQNAlgo: ("family", "dqn"), S.DDPGAlgo: ("family", "ddpg"),
    S.UniformBuffer: ("kind", "uniform"), S.PrioritizedBuffer: ("kind", "prioritized"),
    S.OraclePerception: ("backend", "oracle"), S.ClassicalPerception: ("backend", "classical"),
    S.NanoPerception: ("backend", "nano"), S.UltralyticsPerception: ("backend", "ultralytics"),
}
_CHOICES = {"task.name": S.TASKS, "algo.family": S.ALGO_FAMILIES, "buffer.kind": S.BUFFER_KINDS,
            "perception.backend": S.PERCEPTION_BACKENDS}
_GROUPS = ("task", "scene", "perception", "buffer", "algo", "logger", "data")


# ---------------------------------------------------------------------------------------------------- helpers
def _need(cond: bool, key: str, expected: str, value: Any) -> None:
    if not cond:
        raise ConfigError(f"{key}: expected {expected}, got {value!r}")


def _get(cfg: DictConfig, key: str):
    value = OmegaConf.select(cfg, key, throw_on_missing=True)
    return OmegaConf.to_container(value, resolve=True) if isinstance(value, (DictConfig, ListConfig)) else value


def _positive(cfg, *keys: str) -> None:
    for key in keys:
        v = _get(cfg, key)
        _need(isinstance(v, int) and not isinstance(v, bool) and v >= 1, key, "a positive integer", v)


def _at_least_zero(cfg, *keys: str) -> None:
    for key in keys:
        v = _get(cfg, key)
        _need(v >= 0, key, "a value >= 0", v)


def _in_unit(cfg, *keys: str, what: str = "a value in [0, 1]") -> None:
    for key in keys:
        v = _get(cfg, key)
        _need(0.0 <= v <= 1.0, key, what, v)


def _greater_zero(cfg, *keys: str) -> None:
    for key in keys:
        v = _get(cfg, key)
        _need(v > 0, key, "a value > 0", v)


def _choice(cfg, key: str, choices) -> None:
    v = _get(cfg, key)
    _need(v in choices, key, "one of " + " | ".join(choices), v)


def _pair(cfg, key: str, low: float | None = None) -> None:
    v = _get(cfg, key)
    ok = isinstance(v, list) and len(v) == 2 and v[0] <= v[1] and (low is None or v[0] >= low)
    _need(ok, key, "a [low, high] pair with low <= high" + (f" and low >= {low}" if low is not None else ""), v)


def check_keys(node: DictConfig, prefix: str = "") -> None:
    """Every key of a node typed by a schema dataclass is one of its fields: catches ``+algo.nosuch=1``, which
    Hydra adds even to a structured config."""
    node_type = OmegaConf.get_type(node)
    fields = {f.name for f in dataclasses.fields(node_type)} if dataclasses.is_dataclass(node_type) else None
    for key in node.keys():
        full = f"{prefix}{key}"
        if fields is not None and key not in fields:
            raise ConfigError(f"{full}: unknown key; expected one of {', '.join(sorted(fields))}")
        child = node._get_node(key)
        if child._is_missing():
            raise ConfigError(f"{full}: expected a value (the schema has no default: an option of the group sets it), "
                              "got none")
        if isinstance(child, DictConfig) and not child._is_none() and not child._is_missing():
            check_keys(child, f"{full}.")


def _check_device(device: str) -> None:
    m = re.fullmatch(r"cpu|cuda(?::(\d+))?", str(device))
    _need(m is not None, "device", "cpu, cuda or cuda:N", device)
    if device != "cpu":
        import torch

        if not torch.cuda.is_available():
            raise ConfigError(f"device: expected cpu (CUDA is not available on this machine), got {device!r}")
        n = torch.cuda.device_count()
        _need(m.group(1) is None or int(m.group(1)) < n, "device", f"cuda:N with N < {n} (the CUDA devices here)",
              device)


# ---------------------------------------------------------------------------------------------------- validate
def validate(cfg: DictConfig) -> None:
    """Check a composed ``conf/config.yaml`` (or ``mot_evaluate.yaml``) before anything is built; raise
    ``ConfigError("KEY: expected ..., got VALUE")`` at the first problem."""
    check_keys(cfg)
    for group in _GROUPS:
        node = cfg._get_node(group) if group in cfg else None
        if node is None or node._is_none() or node._is_missing():
            _need(group == "data", group, f"an option of the {group} group", None)
            continue
        node_type = OmegaConf.get_type(node)
        _need(dataclasses.is_dataclass(node_type), group,
              "an option whose defaults list names its schema (tracking_rl/core/schema.py), e.g. "
              "[/schema/algo/ddpg@_here_, _self_]",
              OmegaConf.to_container(node))
        if node_type in _DISCRIMINATOR:
            key, value = _DISCRIMINATOR[node_type]
            _choice(cfg, f"{group}.{key}", _CHOICES[f"{group}.{key}"])
            _need(node[key] == value, f"{group}.{key}", f"{value!r} (the {group} option is a {node_type.__name__})",
                  node[key])

    _check_device(cfg.device)
    _positive(cfg, "threads", "env.num_envs", "env.max_steps", "collector.total_frames", "collector.frames_per_batch",
              "optim.batch_size", "optim.updates_per_batch", "eval.episodes", "eval.train_episodes",
              "eval.every_frames", "checkpointing.every_frames", "log.every_batches")
    _greater_zero(cfg, "env.dt")
    _need(bool(cfg.objective), "objective", "an eval.json key for sweepers to optimise", cfg.objective)
    if cfg.policy is not None:
        _choice(cfg, "policy", S.SCRIPTED_POLICIES)
    _collector(cfg)
    _eval(cfg)
    _task(cfg)
    _algo(cfg)
    _buffer(cfg)
    _perception(cfg)
    _choice(cfg, "logger.backend", S.LOGGER_BACKENDS)
    if cfg.data is not None:
        _choice(cfg, "data.format", S.DATA_FORMATS)


def _collector(cfg) -> None:
    c = cfg.collector
    total, fpb, n = c.total_frames, c.frames_per_batch, cfg.env.num_envs
    _need(fpb % n == 0, "collector.frames_per_batch", f"a multiple of env.num_envs={n}", fpb)
    _need(total % fpb == 0, "collector.total_frames",
          f"a multiple of collector.frames_per_batch={fpb} (e.g. {-(-total // fpb) * fpb}: the collector would "
          "round it up)", total)
    _at_least_zero(cfg, "collector.init_random_frames", "collector.learning_starts")
    for key in ("learning_starts", "init_random_frames"):
        _need(c[key] <= total, f"collector.{key}", f"at most collector.total_frames={total} (else nothing is "
              "learned)" if key == "learning_starts" else f"at most collector.total_frames={total}", c[key])


def _eval(cfg) -> None:
    _choice(cfg, "eval.select", S.SELECT)
    _greater_zero(cfg, "eval.converge_threshold")
    _at_least_zero(cfg, "eval.converge_hold_s")
    _in_unit(cfg, "eval.visible_threshold")


def _task(cfg) -> None:
    t, name = cfg.task, cfg.task.name
    if name in ("ibvs", "occlusion"):
        _greater_zero(cfg, "task.desired_area_frac")
        _need(len(t.action_levels) == 3 and all(v >= 2 for v in t.action_levels), "task.action_levels",
              "three levels >= 2 (vx, vy, vz)", _get(cfg, "task.action_levels"))
        _need("targets" in cfg.scene, "scene", f"a scene with ground targets for task={name} (scene=moving | static | "
              "random_turns | crowd | occluders)", _scene_name(cfg))
        _sim(cfg)
    if name == "occlusion":
        feats = _get(cfg, "task.features")
        _need(all(f in S.OCCLUSION_FEATURES for f in feats) and len(set(feats)) == len(feats), "task.features",
              "a subset of " + ", ".join(S.OCCLUSION_FEATURES), feats)
        _choice(cfg, "task.t_occ_formula", S.T_OCC_FORMULAS)
        _choice(cfg, "task.kalman.model", S.KALMAN_MODELS)
        _greater_zero(cfg, "task.horizon_s", "task.target_extent_m", "task.depth_ref")
        _in_unit(cfg, "task.visible_threshold")
    if name == "gym":
        _positive(cfg, "task.max_episode_steps")
        _need(t.action_levels >= 2, "task.action_levels", "an integer >= 2", t.action_levels)
    if name == "mot":
        _need(cfg.algo.family == "dqn", "algo", "a DQN-family algo for task=mot (algo=dqn | ddqn | dddqn)",
              cfg.algo.name)
        from tracking_rl.mot.detections import NoisyDetectorConfig

        NoisyDetectorConfig.from_dict(t.detector, prefix="task.detector")
        _in_unit(cfg, "task.fusion.alpha", "task.fusion.threshold")
        if cfg.data is None:
            if "mot" not in cfg.scene:
                raise ConfigError(f"scene: task=mot needs a scene with a 'mot' section (scene=table4 | mot_crowd), "
                                  f"{_scene_name(cfg)} has none")
            from envs.mot_scene import MOTSceneConfig

            MOTSceneConfig.from_dict(cfg.scene.mot, prefix="scene.mot")


def _scene_name(cfg) -> str:
    return OmegaConf.select(cfg, "scene.name", default=None) or "the selected scene"


def _sim(cfg) -> None:
    """The simulator's own checks (envs.config.SimConfig.validate) on env + scene, before the env is built."""
    from envs.config import sim_config

    node = OmegaConf.to_container(cfg.env, resolve=True)
    node["targets"] = OmegaConf.to_container(cfg.scene.targets, resolve=True)
    if "occluders" in cfg.scene:
        node["occluders"] = OmegaConf.to_container(cfg.scene.occluders, resolve=True)
    try:
        sim_config(node)
    except ConfigError as err:  # the simulator names its keys env.*: targets and occluders come from scene=
        msg = str(err)
        for part in ("targets", "occluders"):
            msg = msg.replace(f"env.{part}.", f"scene.{part}.")
        raise ConfigError(msg) from err


def _algo(cfg) -> None:
    a = cfg.algo
    _in_unit(cfg, "algo.gamma", what="a discount in [0, 1]")
    _choice(cfg, "algo.loss_function", S.LOSS_FUNCTIONS)
    _greater_zero(cfg, "algo.grad_clip")
    hidden = _get(cfg, "algo.hidden")
    _need(len(hidden) >= 1 and all(h >= 1 for h in hidden), "algo.hidden", "a list of positive layer widths", hidden)
    _choice(cfg, "algo.target.kind", S.TARGET_KINDS)
    _need(0.0 < a.target.tau <= 1.0, "algo.target.tau", "a Polyak rate in (0, 1]", a.target.tau)
    _positive(cfg, "algo.target.interval")
    if a.family == "dqn":
        _greater_zero(cfg, "algo.lr")
        _in_unit(cfg, "algo.eps_init", "algo.eps_end", what="a probability in [0, 1]")
        _at_least_zero(cfg, "algo.eps_anneal_frames")
    else:
        _greater_zero(cfg, "algo.actor_lr", "algo.critic_lr")
        _at_least_zero(cfg, "algo.policy_noise", "algo.noise_clip", "algo.noise.scale", "algo.noise.sigma_init",
                       "algo.noise.sigma_end", "algo.noise.anneal_frames", "algo.noise.theta")
        _positive(cfg, "algo.policy_delay")
        _choice(cfg, "algo.noise.kind", S.NOISE_KINDS)


def _buffer(cfg) -> None:
    _positive(cfg, "buffer.size")
    if cfg.buffer.kind == "prioritized":
        _in_unit(cfg, "buffer.alpha", what="a priority exponent in [0, 1]")
        _in_unit(cfg, "buffer.beta", what="an importance-sampling exponent in [0, 1]")
        _need(cfg.buffer.eps > 0, "buffer.eps", "a priority offset > 0", cfg.buffer.eps)


def _perception(cfg) -> None:
    p = cfg.perception
    _positive(cfg, "perception.max_det")
    _choice(cfg, "perception.fuse.mode", S.FUSE_MODES)
    _in_unit(cfg, "perception.fuse.weight", "perception.fuse.mask_threshold")
    if p.backend == "oracle":
        _in_unit(cfg, "perception.miss_prob", "perception.min_visible", what="a probability in [0, 1]")
        _at_least_zero(cfg, "perception.box_jitter", "perception.false_positives")
        for key in ("fp_size", "tp_score", "fp_score", "cls_score"):
            _pair(cfg, f"perception.{key}", low=0.0)
    if p.backend in ("nano", "ultralytics"):
        _in_unit(cfg, "perception.conf", "perception.iou")
        _positive(cfg, "perception.mask_size")
