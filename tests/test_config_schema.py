"""The config schema (tracking_rl/core/schema.py) and tracking_rl.experiment.validate.validate: unknown keys, wrong types and
out-of-range values end in one error that names the full key, at composition or at the first validation."""
import glob
import json
import os
import sys
from pathlib import Path

import pytest

from tests import apps  # python -m commands from a fork server of pre-imported libraries (tests/apps.py)
import torch
from hydra.errors import ConfigCompositionException

from envs.config import ConfigError
from tracking_rl.experiment.validate import validate

ROOT = Path(__file__).resolve().parents[1]
EXPERIMENTS = sorted(Path(p).stem for p in glob.glob(str(ROOT / "conf" / "experiment" / "*.yaml")))


def rejected(compose, *overrides) -> str:
    """The message of the ConfigError that validating the composed config raises."""
    with pytest.raises(ConfigError) as err:
        validate(compose(*overrides))
    return str(err.value)


def composition_error(compose, *overrides) -> str:
    """Hydra's composition error, with the OmegaConf cause that names the key."""
    with pytest.raises(ConfigCompositionException) as err:
        compose(*overrides)
    return f"{err.value} {err.value.__cause__}"


# ------------------------------------------------------------------ 1. unknown keys
@pytest.mark.parametrize("override,key", [
    ("+algo.nosuch=1", "algo.nosuch"),
    ("+collector.frames_per_btch=10", "collector.frames_per_btch"),
    ("+nosuch=1", "nosuch"),
    ("+scene.targets.colour=1", "scene.targets.colour"),
    ("+algo.noise.nosuch=1", "algo.noise.nosuch"),
])
def test_unknown_keys_added_with_plus_are_rejected(compose, override, key):
    msg = rejected(compose, override)
    assert msg.startswith(f"{key}: unknown key; expected one of ")
    assert "\n" not in msg


def test_unknown_keys_are_rejected_per_option(compose):
    # the DDPG family has no epsilon, the oracle no render stage, the gym task no IBVS reward weights
    assert rejected(compose, "algo=td3", "+algo.eps_end=0.1").startswith("algo.eps_end: unknown key")
    assert rejected(compose, "algo=dqn", "+algo.actor_lr=0.1").startswith("algo.actor_lr: unknown key")
    assert rejected(compose, "perception=oracle", "+perception.render.noise_std=1").startswith(
        "perception.render: unknown key")
    assert rejected(compose, "buffer=uniform", "+buffer.alpha=0.5").startswith("buffer.alpha: unknown key")
    msg = composition_error(compose, "task=gym", "task.desired_area_frac=0.1")
    assert "task.desired_area_frac" in msg
    # an option's own keys are fine
    validate(compose("perception=classical", "perception.render.noise_std=1"))
    validate(compose("buffer=prioritized", "buffer.alpha=0.5"))


def test_unknown_keys_without_plus_fail_at_composition(compose):
    msg = composition_error(compose, "algo.nosuch=1")
    assert "algo.nosuch" in msg and "not in 'DDPGAlgo'" in msg


# ------------------------------------------------------------------ 2. wrong types
@pytest.mark.parametrize("override,key,expected", [
    ("algo.gamma=abc", "algo.gamma", "Float"),
    ("collector.total_frames=lots", "collector.total_frames", "Integer"),
    ("resume=maybe", "resume", "not a valid bool"),
    ("algo.hidden=[128,wide]", "algo.hidden[1]", "Integer"),
    ("objective=null", "objective", "not Optional"),
])
def test_wrong_types_fail_at_composition_naming_the_key(compose, override, key, expected):
    msg = composition_error(compose, override)
    assert f"full_key: {key}" in msg and expected in msg


# ------------------------------------------------------------------ 3. buffer ranges
@pytest.mark.parametrize("override,message", [
    ("buffer.alpha=-1", "buffer.alpha: expected a priority exponent in [0, 1], got -1.0"),
    ("buffer.beta=1.5", "buffer.beta: expected an importance-sampling exponent in [0, 1], got 1.5"),
    ("buffer.eps=0", "buffer.eps: expected a priority offset > 0, got 0.0"),
    ("buffer.size=0", "buffer.size: expected a positive integer, got 0"),
])
def test_prioritized_buffer_ranges(compose, override, message):
    assert rejected(compose, "buffer=prioritized", override) == message


def test_buffer_kind_must_match_its_option(compose):
    assert rejected(compose, "buffer.kind=fifo") == "buffer.kind: expected one of uniform | prioritized, got 'fifo'"
    assert rejected(compose, "buffer.kind=prioritized").startswith("buffer.kind: expected 'uniform' (the buffer option")
    assert rejected(compose, "perception.backend=lidar").startswith("perception.backend: expected one of oracle |")


# ------------------------------------------------------------------ 4. device
def test_device_nonsense_is_rejected(compose):
    assert rejected(compose, "device=nonsense") == "device: expected cpu, cuda or cuda:N, got 'nonsense'"
    assert rejected(compose, "device=cuda:x") == "device: expected cpu, cuda or cuda:N, got 'cuda:x'"


@pytest.mark.skipif(torch.cuda.is_available(), reason="checks a machine without CUDA")
@pytest.mark.parametrize("device", ["cuda", "cuda:0"])
def test_cuda_without_cuda_is_rejected(compose, device):
    assert rejected(compose, f"device={device}") == (
        f"device: expected cpu (CUDA is not available on this machine), got '{device}'")


def test_compile_without_a_cxx_compiler_is_rejected(compose, monkeypatch):
    """``optim.compile=true`` needs the C++ compiler inductor builds with; pointed at none, start-up names the key."""
    import torch._inductor.config as inductor

    assert validate(compose("optim.compile=true")) is None  # g++ is here
    monkeypatch.setattr(inductor.cpp, "cxx", ("/nonexistent/c++",))
    message = rejected(compose, "optim.compile=true")
    assert message.startswith("optim.compile: expected a C++ compiler for torch.compile") and "optim.compile=false" in message


# ------------------------------------------------------------------ 5.-7. the loop's counts
def test_eval_train_episodes_must_be_positive(compose):
    assert rejected(compose, "eval.train_episodes=0") == "eval.train_episodes: expected a positive integer, got 0"


@pytest.mark.parametrize("key", ["learning_starts", "init_random_frames"])
def test_warm_up_longer_than_the_run_is_rejected(compose, key):
    other = {"learning_starts": "init_random_frames", "init_random_frames": "learning_starts"}[key]
    msg = rejected(compose, "collector.total_frames=1000", f"collector.{other}=0", f"collector.{key}=2000")
    assert msg.startswith(f"collector.{key}: expected at most collector.total_frames=1000")
    assert msg.endswith("got 2000")


def test_total_frames_must_be_a_multiple_of_frames_per_batch(compose):
    msg = rejected(compose, "collector.total_frames=410", "collector.frames_per_batch=40")
    assert msg == ("collector.total_frames: expected a multiple of collector.frames_per_batch=40 (e.g. 440: the "
                   "collector would round it up), got 410")


def test_random_warm_up_must_be_whole_batches(compose):
    """The collector acts at random for whole batches (torchrl rounds init_random_frames up, with a warning): an
    off-policy family's warm-up is a multiple of frames_per_batch; ppo, which has none, is not checked."""
    msg = rejected(compose, "collector.init_random_frames=1000", "collector.frames_per_batch=400")
    assert msg == ("collector.init_random_frames: expected a multiple of collector.frames_per_batch=400 (e.g. 1200: "
                   "the collector would round it up), got 1000")
    validate(compose("algo=ppo", "collector.init_random_frames=1000", "collector.frames_per_batch=400"))


def test_frames_per_batch_must_be_a_multiple_of_num_envs(compose):
    assert rejected(compose, "collector.frames_per_batch=20") == (
        "collector.frames_per_batch: expected a multiple of env.num_envs=8, got 20")


def test_every_experiment_validates(compose):
    for experiment in EXPERIMENTS:
        cfg = compose(f"experiment={experiment}")
        validate(cfg)  # among others: total_frames a multiple of frames_per_batch (no TorchRL rounding warning)
        assert cfg.collector.total_frames % cfg.collector.frames_per_batch == 0, experiment


def test_mot_dddqn_keeps_the_frames_it_trained(compose):
    # TorchRL trained ceil(150_000 / 256) * 256 = 150_016 frames before the multiple was required
    assert compose("experiment=mot_dddqn").collector.total_frames == 150_016


# ------------------------------------------------------------------ 8. the task's own scene
def test_task_mot_brings_its_scene_and_the_command_line_wins(compose):
    cfg = compose("task=mot")
    assert cfg.scene.name == "table4" and cfg.algo._target_ == "tracking_rl.agents.value.ValueAgent"
    validate(cfg)
    assert compose("task=mot", "scene=mot_crowd").scene.name == "mot_crowd"
    assert compose("scene=mot_crowd", "task=mot").scene.name == "mot_crowd"
    assert compose("task=mot", "algo=dqn").algo.name == "dqn"


def test_scene_must_fit_the_task(compose):
    assert rejected(compose, "scene=table4").startswith("scene: expected a scene with ground targets for task=ibvs")
    assert rejected(compose, "task=mot", "scene=moving").startswith("scene: task=mot needs a scene with a 'mot'")
    assert rejected(compose, "task=mot", "+scene.mot.nosuch=1").startswith("scene.mot.nosuch: unknown key")


def test_simulator_values_are_checked_at_start_up_under_their_own_key(compose):
    assert rejected(compose, "scene.targets.speed=[2,1]").startswith("scene.targets.speed: expected a range")
    assert rejected(compose, "env.uav.init_offset=1.5").startswith("env.uav.init_offset: expected")


# ------------------------------------------------------------------ 9. overwrite
def test_overwrite_is_a_boolean_defaulting_to_false(compose):
    assert compose().overwrite is False
    assert compose("overwrite=true").overwrite is True
    assert "full_key: overwrite" in composition_error(compose, "overwrite=perhaps")


# ------------------------------------------------------------------ ranges that were checked before, kept
@pytest.mark.parametrize("overrides,message", [
    (["algo=dddqn", "algo.target.tau=0"], "algo.target.tau: expected a Polyak rate in (0, 1], got 0.0"),
    (["eval.select=median"], "eval.select: expected one of best | last, got 'median'"),
    (["algo.target.kind=polyak"], "algo.target.kind: expected one of soft | hard, got 'polyak'"),
    (["algo.noise.kind=pink"], "algo.noise.kind: expected one of gaussian | ou, got 'pink'"),
    (["logger.backend=stdout"],
     "logger.backend: expected one of csv | none | tensorboard | wandb | mlflow, got 'stdout'"),
    (["perception.fuse.mode=max"], "perception.fuse.mode: expected one of box | weighted | product, got 'max'"),
    (["task=occlusion", "scene=occluders", "task.features=[estimate,t_occ2]"],
     "task.features: expected a subset of estimate, t_occ, t_exit, depth, got ['estimate', 't_occ2']"),
    (["algo=td3", "algo.critic_warmup=-1"], "algo.critic_warmup: expected a value >= 0, got -1"),
    (["sensing.latency=-1"], "sensing.latency: expected an integer >= 0 (frames), got -1"),
    (["sensing.attitude_noise_deg=-0.1"], "sensing.attitude_noise_deg: expected a value >= 0, got -0.1"),
    (["sensing.dropout.p_enter=1.5"], "sensing.dropout.p_enter: expected a probability in [0, 1], got 1.5"),
    (["sensing.dropout.p_enter=0.1", "sensing.dropout.p_exit=0"],
     "sensing.dropout.p_exit: expected a probability in (0, 1] when p_enter > 0 (else the channel never leaves the "
     "bad state), got 0.0"),
    (["task=mot", "sensing.latency=2"],
     "sensing.latency: expected the default: task=mot has no sensing stage (the UAV tasks ibvs and occlusion do), got 2"),
])
def test_ranges_and_choices(compose, overrides, message):
    assert rejected(compose, *overrides) == message


def test_the_defaults_and_the_other_apps_compose(compose):
    assert compose().data is None
    validate(compose())
    from tracking_rl.tasks.gymnasium import compose_config

    mot = compose_config(["tracker=rl"], config_name="mot_evaluate")
    assert mot.tracker == "rl" and mot.task.name == "mot" and mot.scene.name == "table4" and mot.overwrite is False
    validate(mot)
    # the options and values composed by `config` survive the mot_evaluate schema merged after it
    mot = compose_config(["data=mot17", "data.root=x", "experiment=mot_dddqn"], config_name="mot_evaluate")
    assert mot.data.root == "x" and mot.collector.total_frames == 150_016 and mot.tracker == "bytetrack"
    assert compose_config([], config_name="perception_train").train.epochs > 0
    assert compose_config([], config_name="perception_evaluate").predictor == "nano"


# ------------------------------------------------------------------ the real app
@pytest.mark.parametrize("override,key", [
    ("+collector.frames_per_btch=10", "collector.frames_per_btch: unknown key"),
    ("device=nonsense", "device: expected cpu, cuda or cuda:N"),
    ("algo.gamma=abc", "full_key: algo.gamma"),
])
def test_the_train_app_stops_at_start_up_naming_the_key(tmp_path, override, key):
    env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
    proc = apps.run([sys.executable, "-m", "tracking_rl.train", override, f"hydra.run.dir={tmp_path / 'run'}"],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode != 0
    out = proc.stdout + proc.stderr
    assert key in out, out
    assert "Traceback" not in out
    assert not (tmp_path / "run" / "checkpoints").exists()  # nothing was built


def _defaults(cls) -> dict:
    import dataclasses

    out = {}
    for f in dataclasses.fields(cls):
        if f.default is not dataclasses.MISSING:
            value = f.default
        elif f.default_factory is not dataclasses.MISSING:
            value = f.default_factory()
        else:
            continue
        if dataclasses.is_dataclass(value):
            continue  # nested sections are compared as their own pair
        out[f.name] = list(value) if isinstance(value, tuple) else value
    return out


def _runtime_pairs():
    from envs.config import OccluderConfig, TargetConfig, UAVConfig, WindConfig
    from envs.mot_scene import MOTOccluderConfig, MOTSceneConfig
    from tracking_rl.core import schema as S
    from tracking_rl.geometry.camera import Camera
    from tracking_rl.mot.detections import BurstConfig, ClutterConfig, NoisyDetectorConfig
    from tracking_rl.mot.rewards import RewardConfig

    # the simulator and the MOT stack use the schema's own dataclasses, or derive from them
    assert UAVConfig is S.UAVConfig and TargetConfig is S.TargetsConfig and WindConfig is S.WindConfig
    assert OccluderConfig is S.OccludersConfig and MOTOccluderConfig is S.MOTOccluders
    for runtime, schema in ((NoisyDetectorConfig, S.MOTDetector), (ClutterConfig, S.MOTClutter),
                            (BurstConfig, S.MOTBurst), (RewardConfig, S.MOTReward),
                            (MOTSceneConfig, S.MOTSceneParams)):
        assert issubclass(runtime, schema), runtime
    return [(S.CameraConfig, Camera)]


def test_the_schema_and_the_runtime_dataclasses_agree_on_every_default():
    """The runtime dataclasses (built from the config at run time, usable without Hydra) are the schema's or derive
    from it; the frozen ``Camera`` repeats ``CameraConfig``'s defaults, pinned here so that neither can drift."""
    for schema_cls, runtime_cls in _runtime_pairs():
        ours, theirs = _defaults(schema_cls), _defaults(runtime_cls)
        assert set(ours) <= set(theirs), f"{schema_cls.__name__}: keys the runtime {runtime_cls.__name__} lacks"
        differ = {k: (ours[k], theirs[k]) for k in ours if ours[k] != theirs[k]}
        assert differ == {}, f"{schema_cls.__name__} vs {runtime_cls.__name__}"


@pytest.mark.parametrize("overrides", [[], ["algo=dddqn"], ["task=mot"], ["task=gym", "algo=dqn"],
                                       ["experiment=occlusion_td3"]])
def test_a_config_saved_before_task_and_agent_classes_is_upgraded(overrides):
    """Checkpoints of 0.1.0 name the task by ``task.name`` and the family by ``algo.family``, without
    ``_target_``: ``upgrade_config`` gives today's config, so they can still be evaluated and resumed."""
    from omegaconf import OmegaConf

    from tracking_rl.experiment.checkpoint import upgrade_config
    from tracking_rl.tasks.gymnasium import compose_config

    today = OmegaConf.to_container(compose_config(overrides), resolve=True)
    old = json.loads(json.dumps(today))
    del old["task"]["_target_"]
    family = {"tracking_rl.agents.value.ValueAgent": "dqn",
              "tracking_rl.agents.actor_critic.ActorCriticAgent": "ddpg"}[old["algo"].pop("_target_")]
    old["algo"]["family"] = family
    assert upgrade_config(old) == today
    assert upgrade_config(json.loads(json.dumps(today))) == today  # today's config is left as it is


def test_every_upgraded_key_gets_the_schema_default():
    """A checkpoint saved before a key existed ran with today's default of that key: ADDED_KEYS must say so."""
    from omegaconf import OmegaConf  # lazy: test-local

    from tracking_rl.core import schema as S
    from tracking_rl.experiment.checkpoint import ADDED_KEYS

    groups = {"": S.Config, "task": S.IBVSTask, "optim": S.OptimConfig, "logger": S.LoggerConfig,
              "eval": S.EvalConfig, "scene.targets": S.TargetsConfig, "scene.mot": S.MOTSceneParams,
              "task.association": S.MOTAssociation,
              "algo": S.DDPGAlgo, "algo.noise": S.NoiseConfig,
              "env": S.EnvConfig, "controller": S.ControllerConfig}
    algos = {a._target_: a for a in (S.DQNAlgo, S.DDPGAlgo, S.PPOAlgo)}  # an algo key: each family it is for
    for section, key, value, *only in ADDED_KEYS:
        agents = (list(only) + [None, None])[1] if section == "algo" else None
        for node_type in [algos[a] for a in agents] if agents else [groups[section]]:
            node = OmegaConf.to_container(OmegaConf.structured(node_type), resolve=False, throw_on_missing=False)
            assert node[key] == value, (section, key, node_type.__name__)


def test_a_mot_config_with_task_supervision_is_upgraded_to_task_peers():
    """Checkpoints written before the outside trackers were four hold trackers' ByteTrack arguments in
    ``task.supervision``; ``upgrade_config`` moves them to ``task.peers.supervision``."""
    from omegaconf import OmegaConf

    from tracking_rl.experiment.checkpoint import upgrade_config
    from tracking_rl.tasks.gymnasium import compose_config

    today = OmegaConf.to_container(compose_config(["task=mot", "+task.peers.supervision.lost_track_buffer=12"]),
                                   resolve=True)
    old = json.loads(json.dumps(today))
    old["task"]["supervision"] = old["task"].pop("peers")["supervision"]
    assert upgrade_config(old) == today
