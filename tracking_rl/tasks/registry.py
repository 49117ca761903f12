"""``make_env``: the environment and transform chain for ``task=ibvs``, ``occlusion``, ``gym`` or ``mot``."""
from __future__ import annotations

from omegaconf import DictConfig, OmegaConf
from torchrl.envs import Compose, EnvBase, InitTracker, RewardSum, TransformedEnv

from envs.config import ConfigError

TASKS = ("ibvs", "occlusion", "gym", "mot")


def _sim_node(cfg: DictConfig, num_envs: int) -> dict:
    node = OmegaConf.to_container(cfg.env, resolve=True)
    node["num_envs"] = num_envs
    node["targets"] = OmegaConf.to_container(cfg.scene.targets, resolve=True)
    if "occluders" in cfg.scene:
        node["occluders"] = OmegaConf.to_container(cfg.scene.occluders, resolve=True)
    node["device"] = cfg.device
    return node


def action_transform(cfg: DictConfig, levels):
    """How the agent's action reaches a continuous-action env: a velocity grid index (DQN family) or a command
    normalised to ``[-1, 1]`` (DDPG family)."""
    from tracking_rl.transforms.discrete_action import DiscreteVelocityTransform
    from tracking_rl.transforms.scale_action import NormalizedActionTransform

    return DiscreteVelocityTransform(levels) if cfg.algo.family == "dqn" else NormalizedActionTransform()


def make_ibvs_env(cfg: DictConfig, num_envs: int, seed: int) -> TransformedEnv:
    from envs.uav_env import UAVTrackingEnv
    from tracking_rl.tasks.perception import perception_transforms
    from tracking_rl.transforms.ibvs_reward import IBVSRewardTransform
    from tracking_rl.transforms.ibvs_state import IBVSStateTransform

    base = UAVTrackingEnv(_sim_node(cfg, num_envs), seed=seed)
    cam, task = base.camera, cfg.task
    stages = perception_transforms(cfg.perception, base)
    stages.append(IBVSStateTransform(cam.width, cam.height, base.cfg.dt, desired_area_frac=task.desired_area_frac))
    stages.append(IBVSRewardTransform(cam.width, cam.height, base.cfg.uav.v_max_xy, lost_reward=task.lost_reward,
                                      **task.reward))
    if task.name == "occlusion":
        stages += occlusion_stages(task, base)
    stages.append(action_transform(cfg, task.action_levels))
    stages += [RewardSum(), InitTracker()]  # InitTracker: the OU exploration noise resets on is_init
    return TransformedEnv(base, Compose(*stages))


def occlusion_stages(task: DictConfig, base) -> list:
    """After the IBVS state and reward: the Kalman estimate, the occlusion features and the hidden penalty."""
    from tracking_rl.transforms.occlusion_reward import OcclusionRewardTransform
    from tracking_rl.transforms.occlusion_state import OcclusionStateTransform
    from tracking_rl.transforms.target_estimate import TargetEstimateTransform

    kf = OmegaConf.to_container(task.kalman, resolve=True)
    try:
        return [
            TargetEstimateTransform(base.camera, base.cfg.dt, **kf),
            OcclusionStateTransform(base.camera, features=list(task.features), horizon_s=task.horizon_s,
                                    target_extent_m=task.target_extent_m, depth_ref=task.depth_ref,
                                    formula=task.t_occ_formula, accel_case=kf.get("model") == "ca"),
            OcclusionRewardTransform(penalty=task.hidden_penalty, visible_threshold=task.visible_threshold),
        ]
    except TypeError as err:
        raise ConfigError(f"task.kalman: {err}") from err


def make_gym_env(cfg: DictConfig, num_envs: int, seed: int) -> TransformedEnv:
    from torchrl.data import Bounded, Categorical
    from torchrl.envs import DoubleToFloat, GymEnv, SerialEnv

    from tracking_rl.transforms.discrete_action import CategoricalActionCheck

    def one():
        return GymEnv(cfg.task.env_id, categorical_action_encoding=True, device=cfg.device)

    try:
        # several copies step in this process, one after the other (gymnasium's async vector env would start a
        # process per copy, which costs more than these small tasks' steps)
        base = one() if num_envs == 1 else SerialEnv(num_envs, one)
        base.full_action_spec  # builds the copies: an unknown id fails here
    except Exception as err:  # gymnasium raises several error types for an unknown id
        raise ConfigError(f"task.env_id: gymnasium could not make {cfg.task.env_id!r}: {err}") from err
    stages = [DoubleToFloat()]
    action = base.full_action_spec_unbatched["action"]
    if isinstance(action, Bounded):
        levels = cfg.task.action_levels
        stages.append(action_transform(cfg, [int(levels)] * action.shape[-1] if isinstance(levels, int) else list(levels)))
    elif isinstance(action, Categorical):
        stages.append(CategoricalActionCheck())  # gymnasium would wrap -1, truncate 0.7 or assert on 5
    stages += [RewardSum(), InitTracker()]
    env = TransformedEnv(base, Compose(*stages))
    env.set_seed(seed)
    return env


def make_mot_env(cfg: DictConfig, num_envs: int, seed: int) -> TransformedEnv:
    """One decision per step (``tracking_rl.mot.env``); sequences from ``tracking_rl.mot.sources``."""
    from tracking_rl.mot.env import MOTDecisionEnv
    from tracking_rl.mot.evaluation import association_config, reward_config
    from tracking_rl.mot.sources import train_stream

    base = MOTDecisionEnv(train_stream(cfg, seed), num_envs, tracker_config=association_config(cfg.task),
                          reward=reward_config(cfg.task), device=cfg.device)
    return TransformedEnv(base, Compose(RewardSum(), InitTracker()))


def make_env(cfg: DictConfig, num_envs: int | None = None, seed: int | None = None) -> EnvBase:
    """Build the environment ``cfg.task`` names with ``num_envs`` copies (default ``env.num_envs``)."""
    n = int(cfg.env.num_envs if num_envs is None else num_envs)
    if n < 1:
        raise ConfigError(f"env.num_envs: expected an integer >= 1, got {n}")
    seed = int(cfg.seed if seed is None else seed)
    name = cfg.task.name
    if name in ("ibvs", "occlusion"):
        return make_ibvs_env(cfg, n, seed)
    if name == "gym":
        return make_gym_env(cfg, n, seed)
    if name == "mot":
        return make_mot_env(cfg, n, seed)
    raise ConfigError(f"task.name: expected one of {TASKS}, got {name!r}")
