"""Config helpers: validation with errors that name the key, and the run directory.

The keys, their types and defaults are the schema's (``tracking_rl/core/schema.py``): Hydra rejects at composition a key
the schema does not have and a value of the wrong type. :func:`validate` (run by the apps before anything is built)
rejects what composition lets through: keys added with ``+`` that the schema does not have, and the values a type
cannot restrict (ranges, choices, keys that depend on each other), each with one line ``KEY: expected ..., got ...``.

It runs in two stages: :func:`check_config`, the keys, types, ranges and choices, imports neither torch nor the
agents and tasks, so that ``train`` runs it before it loads them (a typo costs a second, not the 5-10 s of loading
TorchRL); then the checks that need the task or the agent family built, or torch (the device, ``optim.compile``).
"""
from __future__ import annotations

import dataclasses
import re

from hydra.core.global_hydra import GlobalHydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, ListConfig, OmegaConf

from tracking_rl.core import config as C
from tracking_rl.core import schema as S
from tracking_rl.core.config import ConfigError

#: the option schemas whose discriminating key must hold this value (task.name, buffer.kind, ...)
_DISCRIMINATOR = {
    S.IBVSTask: ("name", "ibvs"), S.OcclusionTask: ("name", "occlusion"), S.GymTask: ("name", "gym"),
    S.MOTTask: ("name", "mot"),
    S.UniformBuffer: ("kind", "uniform"), S.PrioritizedBuffer: ("kind", "prioritized"),
    S.OraclePerception: ("backend", "oracle"), S.ClassicalPerception: ("backend", "classical"),
    S.NanoPerception: ("backend", "nano"), S.UltralyticsPerception: ("backend", "ultralytics"),
}
_CHOICES = {"buffer.kind": S.BUFFER_KINDS, "perception.backend": S.PERCEPTION_BACKENDS}
_GROUPS = ("task", "scene", "perception", "buffer", "algo", "logger", "data")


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


_DEVICE = re.compile(r"cpu|cuda(?::(\d+))?")   # the accepted spellings of `device`


def _check_device_name(device) -> re.Match:
    """The first stage's check of ``device`` (no torch): its spelling."""
    m = _DEVICE.fullmatch(str(device))
    C.need(m is not None, "device", "cpu, cuda or cuda:N", device)
    return m


def _check_device(device: str) -> None:
    """The second stage's: the CUDA device named exists on this machine."""
    m = _check_device_name(device)
    if device != "cpu":
        import torch  # lazy: the second stage

        if not torch.cuda.is_available():
            raise ConfigError(f"device: expected cpu (CUDA is not available on this machine), got {device!r}")
        n = torch.cuda.device_count()
        C.need(m.group(1) is None or int(m.group(1)) < n, "device", f"cuda:N with N < {n} (the CUDA devices here)",
              device)


# ---------------------------------------------------------------------------------------------------- validate
def validate(cfg: DictConfig, typed: bool = True) -> None:
    """Check a composed ``conf/config.yaml`` (or ``mot_evaluate.yaml``) before anything is built; raise
    ``ConfigError("KEY: expected ..., got VALUE")`` at the first problem. ``typed=False``: a config without the
    schema's types (a checkpoint's, merged with an evaluation's command line): its values only."""
    check_config(cfg, typed)
    _check_built(cfg)


def check_config(cfg: DictConfig, typed: bool = True) -> None:
    """The first stage: keys, types (``typed``), ranges and choices; imports no torch."""
    if typed:
        _check_types(cfg)
    _check_values(cfg)
    check_tuned_choice()


def check_tuned_choice() -> None:
    """In an app, a ``tuned=<label>`` of the user's names a file of ``conf/tuned/``: the defaults list loads that
    group as optional (``optional tuned: ${task}_${algo}_${buffer}_${preset}``), and Hydra passes over a missing option of an
    optional group in silence, which would train with no tuned settings at all. The label the defaults list itself
    implies may have no file (an algorithm never tuned on that preset)."""
    if not HydraConfig.initialized():
        return
    choices = HydraConfig.get().runtime.choices
    label = choices.get("tuned")
    if label is None or label == f"{choices.get('task')}_{choices.get('algo')}_{choices.get('buffer')}_{choices.get('preset')}":
        return
    options = GlobalHydra.instance().config_loader().get_group_options("tuned")
    C.need(label in options, "tuned", f"a file of conf/tuned/ ({', '.join(options)}), or ~tuned for none", label)


def _check_types(cfg: DictConfig) -> None:
    """Every key is the schema's, and each group holds an option of its schema."""
    check_keys(cfg)
    for group in _GROUPS:
        node = cfg._get_node(group) if group in cfg else None
        if node is None or node._is_none() or node._is_missing():
            C.need(group == "data", group, f"an option of the {group} group", None)
            continue
        node_type = OmegaConf.get_type(node)
        if group == "task" and not dataclasses.is_dataclass(node_type):  # a user's task: its class checks its keys
            C.need("_target_" in node and "name" in node, group,
                   "an option whose defaults list names its schema (tracking_rl/core/schema.py), or a task of your "
                   "own that names its class with _target_ and has a name", OmegaConf.to_container(node))
            continue
        C.need(dataclasses.is_dataclass(node_type), group,
               "an option whose defaults list names its schema (tracking_rl/core/schema.py), e.g. "
               "[/schema/algo/ddpg@_here_, _self_]",
               OmegaConf.to_container(node))
        if node_type in _DISCRIMINATOR:
            key, value = _DISCRIMINATOR[node_type]
            if f"{group}.{key}" in _CHOICES:
                C.choice(cfg, f"{group}.{key}", _CHOICES[f"{group}.{key}"])
            C.need(node[key] == value, f"{group}.{key}", f"{value!r} (the {group} option is a {node_type.__name__})",
                   node[key])


def _check_values(cfg: DictConfig) -> None:
    """The ranges, choices and keys that depend on each other, as far as they need no task, agent or torch."""
    _check_device_name(cfg.device)
    C.positive(cfg, "threads", "env.num_envs", "env.max_steps", "collector.total_frames", "collector.frames_per_batch",
              "optim.batch_size", "optim.updates_per_batch", "eval.episodes", "eval.train_episodes",
              "eval.every_frames", "checkpointing.every_frames", "log.every_batches")
    C.greater_zero(cfg, "env.dt")
    check_seeds(cfg)
    C.need(bool(cfg.objective), "objective", "an eval.json key for sweepers to optimise", cfg.objective)
    if cfg.policy is not None:
        C.choice(cfg, "policy", S.SCRIPTED_POLICIES + S.CLASSICAL_POLICIES)
    if cfg.get("ablation") is not None:  # ablate=NAME switches off a disturbance only a difficulty preset has
        C.need(cfg.preset != "ideal", "ablate", "a preset with disturbances to switch off (preset=realistic or "
               f"hard); preset=ideal has none, so ablate={cfg.ablation} would change nothing", cfg.preset)
    _controller_gains(cfg)
    _collector_sizes(cfg)
    C.choice(cfg, "eval.select", S.SELECT)
    C.greater_zero(cfg, "eval.converge_threshold")
    C.at_least_zero(cfg, "eval.converge_hold_s")
    C.in_unit(cfg, "eval.visible_threshold")
    _sensing_values(cfg)
    _buffer(cfg)
    _perception(cfg)
    C.choice(cfg, "logger.backend", S.LOGGER_BACKENDS)
    if cfg.data is not None:
        C.choice(cfg, "data.format", S.DATA_FORMATS)


def _check_built(cfg: DictConfig) -> None:
    """The second stage: what needs the task or the agent family (built here), or torch."""
    from tracking_rl.agents import agent_class  # lazy: torch and TorchRL
    from tracking_rl.tasks import make_task  # lazy: the tasks import torch (check_config runs without)

    _check_device(cfg.device)
    built = []

    def task():
        """The task, built once, when a check first needs it (after the checks that name simpler keys)."""
        if not built:
            built.append(make_task(cfg))
        return built[0]

    _controller_task(cfg)
    _collector_starts(cfg, agent_class(cfg.algo).on_policy)
    _video(cfg, task)
    _optim(cfg)
    _sensing_task(cfg, task)
    _privileged_task(cfg, task)
    _randomize_task(cfg, task)
    task().check()  # the task's own keys (tracking_rl/tasks/<task>.py)
    agent_class(cfg.algo).check(cfg)  # the family's (tracking_rl/agents/value.py | actor_critic.py | ppo.py)


#: the seeds' range: what numpy's and torch's generators take (torch.manual_seed: below 2**64; a signed 64-bit
#: integer leaves room for the per-episode offsets added to the evaluation seeds)
SEED_MAX = 2**63 - 1


def check_seeds(node: DictConfig, prefix: str = "") -> None:
    """Every key whose name holds ``seed`` (``seed``, ``eval.seed``, ``eval.val_seed``, and any a task, scene or data
    option has) is an integer in [0, 2**63 - 1]: numpy's generators refuse a negative seed (``expected non-negative
    integer``, naming no key) only when the run first draws with it, the held-out evaluation's at the very end."""
    for key in node.keys():
        child = node._get_node(key)
        if isinstance(child, DictConfig):
            if not child._is_none() and not child._is_missing():
                check_seeds(child, f"{prefix}{key}.")
        elif "seed" in str(key) and not isinstance(child, ListConfig) and not child._is_none():
            value = node[key]
            C.need(isinstance(value, int) and not isinstance(value, bool) and 0 <= value <= SEED_MAX,
                   f"{prefix}{key}", "an integer in [0, 2**63 - 1] (a seed)", value)


def _whole_batches(key: str, frames: int, fpb: int) -> None:
    """The collector counts frames in whole batches: ``frames`` a multiple of ``fpb`` (else it rounds up)."""
    C.need(frames % fpb == 0, key, f"a multiple of collector.frames_per_batch={fpb} (e.g. {-(-frames // fpb) * fpb}: "
           "the collector would round it up)", frames)


def _collector_sizes(cfg) -> None:
    c = cfg.collector
    total, fpb, n = c.total_frames, c.frames_per_batch, cfg.env.num_envs
    C.need(fpb % n == 0, "collector.frames_per_batch", f"a multiple of env.num_envs={n}", fpb)
    _whole_batches("collector.total_frames", total, fpb)
    C.at_least_zero(cfg, "collector.init_random_frames", "collector.learning_starts")


def _collector_starts(cfg, on_policy: bool) -> None:
    if on_policy:  # ppo learns from every rollout, each collected by its own policy
        return
    c, total = cfg.collector, cfg.collector.total_frames
    _whole_batches("collector.init_random_frames", c.init_random_frames, c.frames_per_batch)
    for key in ("learning_starts", "init_random_frames"):
        C.need(c[key] <= total, f"collector.{key}", f"at most collector.total_frames={total} (else nothing is "
              "learned)" if key == "learning_starts" else f"at most collector.total_frames={total}", c[key])


def _sensing_values(cfg) -> None:
    C.need(isinstance(cfg.sensing.latency, int) and cfg.sensing.latency >= 0, "sensing.latency",
           "an integer >= 0 (frames)", cfg.sensing.latency)
    C.in_unit(cfg, "sensing.dropout.p_enter", "sensing.dropout.p_exit", "sensing.dropout.miss_bad",
              what="a probability in [0, 1]")
    C.at_least_zero(cfg, "sensing.attitude_noise_deg", "sensing.attitude_bias_deg")
    d = cfg.sensing.dropout
    C.need(d.p_enter == 0 or d.p_exit > 0, "sensing.dropout.p_exit",
           "a probability in (0, 1] when p_enter > 0 (else the channel never leaves the bad state)", d.p_exit)


def _sensing_task(cfg, task) -> None:
    if not task().uses_sensing:
        given = OmegaConf.to_container(cfg.sensing, resolve=True)
        default = OmegaConf.to_container(OmegaConf.structured(S.SensingConfig))
        for key in (k for k in default if given[k] != default[k]):
            C.need(False, f"sensing.{key}", f"the default: task={cfg.task.name} has no sensing stage (the UAV tasks "
                   "ibvs and occlusion do)", given[key])


def _privileged_task(cfg, task) -> None:
    """``algo.privileged_critic=true`` needs a task that writes the privileged state (``Task.writes_privileged``)."""
    if cfg.algo.privileged_critic and not task().writes_privileged:
        C.need(False, "algo.privileged_critic", f"false (task={cfg.task.name} writes no privileged state; the UAV "
               "tasks ibvs and occlusion do)", True)


def _randomize_task(cfg, task) -> None:
    """``env.randomize``'s ranges stay null for a task whose training env does not draw them (``Task.randomizes``)."""
    given = OmegaConf.to_container(cfg.env.randomize, resolve=True)
    ranges = {**{k: v for k, v in given.items() if k != "dropout"},
              **{f"dropout.{k}": v for k, v in (given.get("dropout") or {}).items()}}
    for key, value in ranges.items():
        if value is not None and not task().randomizes:
            C.need(False, f"env.randomize.{key}", f"null: task={cfg.task.name} draws no per-episode parameters (the "
                   "UAV tasks ibvs and occlusion do)", value)


def _optim(cfg) -> None:
    """``optim.compile=true`` needs the C++ compiler through which torch.compile builds its CPU kernels."""
    if not cfg.optim.compile:
        return
    from torch._inductor import cpp_builder  # lazy: torch.compile's machinery, only with optim.compile

    try:
        cpp_builder.get_cpp_compiler()
    except Exception as err:  # inductor raises its own InvalidCxxCompiler (a RuntimeError) or an OSError
        raise ConfigError(f"optim.compile: expected a C++ compiler for torch.compile (g++, or the one $CXX names), "
                          f"found none ({str(err).splitlines()[0][:200]}); install one or set optim.compile=false") from err


def _video(cfg, task) -> None:
    """``eval.video`` (the first N held-out episodes) and the ``video.*`` keys."""
    n = cfg.eval.video
    if OmegaConf.select(cfg, "data", default=None) is None:
        C.need(isinstance(n, int) and not isinstance(n, bool) and 0 <= n <= cfg.eval.episodes, "eval.video",
               f"an integer in [0, eval.episodes={cfg.eval.episodes}] (the first N held-out episodes)", n)
    else:  # a data set's evaluation split is played whole: its size bounds eval.video once it is read
        C.need(isinstance(n, int) and not isinstance(n, bool) and n >= 0, "eval.video",
               "an integer >= 0 (the first N sequences of the evaluation split)", n)
    every = cfg.logger.video_every_frames
    C.need(isinstance(every, int) and not isinstance(every, bool) and every >= 0, "logger.video_every_frames",
           "an integer >= 0 (frames between recorded validation episodes; 0: none)", every)
    if "video" not in cfg:
        return
    fps = cfg.video.fps
    C.need(fps is None or (isinstance(fps, (int, float)) and fps > 0), "video.fps", "null (real time) or > 0", fps)
    if n or every:
        C.need(task().writes_videos, "eval.video" if n else "logger.video_every_frames",
               f"0: task={cfg.task.name} writes no videos (ibvs, occlusion and mot do)", n or every)
        from tracking_rl.viz.video import check_codec  # lazy: PyAV loads only when videos are asked for

        check_codec(str(cfg.video.codec))
    if every and cfg.logger.backend in ("tensorboard", "wandb"):
        try:
            import moviepy  # noqa: F401  # lazy: only to check that the logger can encode its clips
        except ImportError:
            C.need(False, "logger.video_every_frames", f"0, or moviepy installed: logger={cfg.logger.backend}'s "
                   "log_video encodes with it (pip install 'moviepy>=1.0.3,<2')", every)


def _controller_gains(cfg) -> None:
    """The classical controllers' gains (checked whatever ``policy`` is: a sweep may set them before it)."""
    for axis in ("x", "y", "z"):
        C.at_least_zero(cfg, *(f"controller.pid.{axis}.{k}" for k in ("kp", "ki", "kd")))
    C.at_least_zero(cfg, "controller.pid.i_limit")
    C.greater_zero(cfg, "controller.ibvs.gain")
    C.greater_zero(cfg, "controller.dodge_kf.gain")
    C.at_least_zero(cfg, "controller.dodge_kf.margin", "controller.dodge_kf.lookahead", "controller.dodge_kf.max_offset")


def _controller_task(cfg) -> None:
    from tracking_rl.tasks import task_class  # lazy: the tasks import torch (check_config runs without)
    from tracking_rl.tasks.ibvs import IBVSTask  # lazy: as above

    if cfg.policy in S.CLASSICAL_POLICIES:
        C.need(issubclass(task_class(cfg), IBVSTask), "task",
               f"a task with the IBVS state (task=ibvs | occlusion) for policy={cfg.policy}", cfg.task.name)
    if cfg.policy == "dodge_kf":  # it reads the Kalman estimate, ("estimate", ...), which only the occlusion task writes
        from tracking_rl.tasks.occlusion import OcclusionTask  # lazy: as above

        C.need(issubclass(task_class(cfg), OcclusionTask), "task",
               "a task with the Kalman estimate of the target (task=occlusion) for policy=dodge_kf", cfg.task.name)


def _buffer(cfg) -> None:
    C.positive(cfg, "buffer.size")
    if cfg.buffer.kind == "prioritized":
        C.in_unit(cfg, "buffer.alpha", what="a priority exponent in [0, 1]")
        C.in_unit(cfg, "buffer.beta", what="an importance-sampling exponent in [0, 1]")
        C.need(cfg.buffer.eps > 0, "buffer.eps", "a priority offset > 0", cfg.buffer.eps)


def _perception(cfg) -> None:
    p = cfg.perception
    C.positive(cfg, "perception.max_det")
    C.choice(cfg, "perception.fuse.mode", S.FUSE_MODES)
    C.in_unit(cfg, "perception.fuse.weight", "perception.fuse.mask_threshold")
    if p.backend == "oracle":
        C.in_unit(cfg, "perception.miss_prob", "perception.min_visible", what="a probability in [0, 1]")
        C.at_least_zero(cfg, "perception.box_jitter", "perception.false_positives")
        for key in ("fp_size", "tp_score", "fp_score", "cls_score"):
            C.pair(cfg, f"perception.{key}", low=0.0)
    if p.backend in ("nano", "ultralytics"):
        C.in_unit(cfg, "perception.conf", "perception.iou")
        C.positive(cfg, "perception.mask_size")
