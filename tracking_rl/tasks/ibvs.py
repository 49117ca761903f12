"""``IBVSTask`` (``task=ibvs``): image-based visual servoing, keep one ground target centred in the image.

The chain (``make_env``): the simulator (``envs.uav_env.UAVTrackingEnv``) -> perception (``perception=``:
detections, masks, fusion) -> the IBVS state ``[e_x, e_y, e_a, de_x, de_y, de_a]`` (and the ``task.state_*``
entries) -> the reward (seed eq. 9) -> with ``algo.privileged_critic`` the critic's ground truth
(``transforms.privileged``) -> the last ``task.history`` steps (``transforms.history``) -> the agent family's
action adapter -> episode return and init tracking. The evaluation measures the true
image error of the tracked target: convergence time, final error, lost rate, visibility.
"""
from __future__ import annotations

from pathlib import Path

import torch
from omegaconf import OmegaConf
from tensordict import TensorDictBase
from torchrl.envs import Compose, InitTracker, RewardSum, TransformedEnv

from envs.config import sim_config
from envs.uav_env import UAVTrackingEnv
from tracking_rl.agents.classical import classical_policy
from tracking_rl.core import config as C
from tracking_rl.core.config import ConfigError
from tracking_rl.tasks.base import Task, episode_metrics
from tracking_rl.tasks.metrics import (
    convergence_time,
    median,
    occlusion_intervals,
    visible_fraction,
)
from tracking_rl.tasks.perception import perception_transforms
from tracking_rl.tasks.plots import plot_errors, write_error_table
from tracking_rl.transforms.ibvs_reward import IBVSRewardTransform
from tracking_rl.transforms.history import HistoryTransform
from tracking_rl.transforms.ibvs_state import IBVSStateTransform
from tracking_rl.transforms.privileged import PrivilegedStateTransform
from tracking_rl.transforms.residual_action import ResidualActionTransform
from tracking_rl.transforms.sensing import sensing_transforms
from tracking_rl.viz.episodes import video_renderer, write_servo_videos
from tracking_rl.viz.servo import ServoView


#: task.residual: the classical laws an agent may correct (the PID's integrator would need its own state)
RESIDUAL_LAWS = (None, "ibvs")


class IBVSTask(Task):
    uses_sensing = True  # sensing.* (latency, burst dropouts) between perception and the state
    writes_privileged = True  # ("privileged", "state") for algo.privileged_critic (tracking_rl/transforms/privileged.py)
    randomizes = True  # env.randomize: the training env draws attitude lag, wind, latency and dropout rates per episode
    writes_videos = True
    # the controller table's columns, in this order
    report_metrics = ("convergence_time_median_s", "converged_rate", "lost_rate", "final_error_median", "mean_error",
                      "control_effort", "mean_return")

    # ------------------------------------------------------------------ config
    def check(self) -> None:
        cfg, t = self.cfg, self.cfg.task
        C.greater_zero(cfg, "task.desired_area_frac")
        h = C.get(cfg, "task.history")
        C.need(isinstance(h, int) and not isinstance(h, bool) and h >= 0, "task.history",
               "an integer >= 0 (steps; 0: no history)", h)
        C.need(len(t.action_levels) == 3 and all(v >= 2 for v in t.action_levels), "task.action_levels",
               "three levels >= 2 (vx, vy, vz)", C.get(cfg, "task.action_levels"))
        C.need(t.get("residual") in RESIDUAL_LAWS, "task.residual", "null or one of " + ", ".join(RESIDUAL_LAWS[1:]),
               t.get("residual"))
        if t.get("residual") is not None:
            C.need(0 < float(t.residual_scale) <= 1, "task.residual_scale", "a factor in (0, 1]", t.residual_scale)
            C.need(cfg.get("policy") is None, "task.residual", f"null with policy={cfg.get('policy')} (a residual "
                   "corrects a law with an agent's action; evaluate the law alone with task.residual=null)",
                   t.residual)
        C.need("targets" in cfg.scene, "scene", f"a scene with ground targets for task={self.name} (scene=moving | "
               "static | random_turns | crowd | occluders)", scene_name(cfg))
        try:  # the simulator's own checks (envs.config.SimConfig.validate) before the env is built
            sim_config(self.sim_node(int(cfg.env.num_envs), randomize=True))
        except ConfigError as err:  # the simulator names its keys env.*: targets and occluders come from scene=
            msg = str(err)
            for part in ("targets", "occluders"):
                msg = msg.replace(f"env.{part}.", f"scene.{part}.")
            raise ConfigError(msg) from err

    def sim_node(self, num_envs: int, randomize: bool = False) -> dict:
        """The simulator's config: ``env`` with the scene's targets (and occluders) and the device; without
        ``randomize`` (every env but the training one) ``env.randomize`` is left out: the preset's fixed values."""
        cfg = self.cfg
        node = OmegaConf.to_container(cfg.env, resolve=True)
        if not randomize:
            node.pop("randomize", None)
        node["num_envs"] = num_envs
        node["targets"] = OmegaConf.to_container(cfg.scene.targets, resolve=True)
        if "occluders" in cfg.scene:
            node["occluders"] = OmegaConf.to_container(cfg.scene.occluders, resolve=True)
        node["device"] = cfg.device
        return node

    # ------------------------------------------------------------------ environment
    def _make_training_env(self, num_envs: int, seed: int) -> TransformedEnv:
        return self._make_env(num_envs, seed, randomize=True)

    def _make_env(self, num_envs: int, seed: int, randomize: bool = False) -> TransformedEnv:
        """The chain (module docstring); ``randomize``: with ``env.randomize``'s per-episode draws (training only)."""
        cfg, task = self.cfg, self.cfg.task
        base = UAVTrackingEnv(self.sim_node(num_envs, randomize), seed=seed)
        cam = base.camera
        stages = perception_transforms(cfg.perception, base)
        # burst dropouts, then latency (tracking_rl/transforms/sensing.py), with the training env's ranges
        stages += sensing_transforms(cfg.sensing, base.cfg.randomize if base.cfg.randomized else None)
        stages.append(IBVSStateTransform(cam.width, cam.height, base.cfg.dt, desired_area_frac=task.desired_area_frac,
                                          command_scale=self.command_scale(base), **state_switches(task)))
        stages.append(IBVSRewardTransform(cam.width, cam.height, base.cfg.uav.v_max_xy, lost_reward=task.lost_reward,
                                          **task.reward))
        stages += self.extra_stages(base)
        if self.privileged:  # the critic's ground truth; reads the simulator's keys only, draws nothing
            stages.append(PrivilegedStateTransform(cam.width, cam.height, base.cfg.dt, task.desired_area_frac))
        if int(task.history) > 0:  # last: the frames follow everything the chain put in the observation
            stages.append(HistoryTransform(int(task.history), base.action_bounds))
        if task.residual is not None:  # before the adapter in the list: its inverse runs after it (on m/s)
            stages.append(self.residual_action(base))
        stages.append(self.action_adapter(task.action_levels))
        stages += [RewardSum(), InitTracker()]  # InitTracker: the OU exploration noise resets on is_init
        return TransformedEnv(base, Compose(*stages))

    def residual_action(self, base: UAVTrackingEnv) -> ResidualActionTransform:
        """``task.residual``: the agent's action corrects the classical law's command (residual RL)."""
        law = classical_policy(self.cfg.task.residual, self.cfg, base)
        return ResidualActionTransform(law, base.action_bounds, float(self.cfg.task.residual_scale))

    def command_scale(self, base: UAVTrackingEnv) -> tuple[float, float, float] | None:
        """The action bounds that normalise the applied command in the observation (``task.state_command``)."""
        return base.action_bounds if self.cfg.task.state_command else None

    def extra_stages(self, base: UAVTrackingEnv) -> list:
        """Stages after the IBVS state and reward, before the action adapter (none here)."""
        return []

    def horizon(self, env) -> int:
        return int(env.base_env.cfg.max_steps)

    def env_state(self, env) -> dict:
        return env.base_env.sim_state()

    def load_env_state(self, env, state: dict | None) -> None:
        if state is not None:
            env.base_env.load_sim_state(state)

    # ------------------------------------------------------------------ evaluation
    def evaluate(self, actor, episodes: int | None = None, seed: int | None = None) -> tuple[dict, dict]:
        episodes, seed = self._eval_counts(episodes, seed)
        td, env = self.rollout(actor, episodes, seed)
        metrics, traces, alive = episode_metrics(td)
        base = env.base_env
        cam, dt, horizon = base.camera, base.cfg.dt, base.cfg.max_steps
        lengths = alive.sum(-1)
        lost = (td.get(("next", "ibvs", "lost")).squeeze(-1) & alive).any(-1)
        err = image_errors(td, cam.width, cam.height)
        norm = err.norm(dim=-1)
        conv = convergence_time(norm, alive, dt, threshold=float(self.cfg.eval.converge_threshold),
                                hold_s=float(self.cfg.eval.converge_hold_s), horizon_steps=horizon)
        last = (lengths - 1).clamp(min=0)
        final_err = image_errors(td.get("next"), cam.width, cam.height).norm(dim=-1).gather(1, last[:, None]).squeeze(1)
        metrics.update(
            lost_rate=float(lost.float().mean()),
            convergence_time_median_s=median(conv),
            converged_rate=float((conv < horizon * dt).float().mean()),
            final_error_median=median(final_err),
            mean_error=float((norm * alive).sum() / alive.sum()),
            # the velocity command each step applied (m/s, ("uav", "command")), its norm averaged over alive steps
            control_effort=float((td.get(("next", "uav", "command")).norm(dim=-1) * alive).sum() / alive.sum()),
        )
        threshold = float(self.cfg.eval.visible_threshold)
        metrics.update(visibility_metrics(td, alive, dt, threshold))
        traces.update(time=torch.arange(norm.shape[1]) * dt, error=err, alive=alive, convergence=conv,
                      rollout=td, env=env, seed=seed)  # the last three for videos()
        return metrics, traces

    def videos(self, traces: dict, out: Path, episodes: int) -> list[Path]:
        """The first ``episodes`` held-out episodes as annotated videos (``tracking_rl.viz.episodes``)."""
        v = self.cfg.video
        env = traces["env"]
        view = ServoView.from_env(env, self.cfg.task.desired_area_frac,
                                  horizon_s=self.cfg.task.horizon_s if "horizon_s" in self.cfg.task else None,
                                  inset=bool(v.inset))
        return write_servo_videos(traces["rollout"], view, out, episodes, fps=v.fps, codec=str(v.codec),
                                  renderer=None if "pixels" in traces["rollout"].keys() else
                                  video_renderer(env, traces["seed"]))

    def plots(self, traces: dict, out: Path, title: str) -> list[Path]:
        write_error_table(traces, out / "errors.csv")  # per-step error statistics, for the sweep report's curves
        return [plot_errors(traces, out / "errors.png", title=f"{title}: normalised image error (held-out episodes)")]


def state_switches(task) -> dict:
    """``IBVSStateTransform``'s switches from ``task.state_attitude | state_found | state_altitude``."""
    return {"attitude": bool(task.state_attitude), "found": bool(task.state_found),
            "altitude": bool(task.state_altitude)}


def scene_name(cfg) -> str:
    return OmegaConf.select(cfg, "scene.name", default=None) or "the selected scene"


def image_errors(td: TensorDictBase, width: int, height: int, key=("truth", "centre")) -> torch.Tensor:
    """Normalised image error ``[E, S, 2]`` of the tracked target's true box centre."""
    c = td.get(key)[..., 0, :]
    return torch.stack([(c[..., 0] - width / 2) / (width / 2), (c[..., 1] - height / 2) / (height / 2)], -1)


def visibility_metrics(td: TensorDictBase, alive: torch.Tensor, dt: float, threshold: float) -> dict:
    """``visible_fraction``, ``occlusion_events`` (mean per episode) and ``mean_occlusion_s`` of the tracked target.

    Visible: ``("truth", "visible")`` (in view and not behind an occluder) at least ``threshold``. Occluded: not
    visible while at least ``threshold`` of it is in view and part of it is behind a disc, i.e. hidden by an
    occluder rather than by the image border. ``mean_occlusion_s`` is the mean length of an occlusion (0 if none).
    """
    truth = td.get(("next", "truth"))
    visible = truth.get("visible")[..., 0] >= threshold
    occluded = ~visible & (truth.get("in_view")[..., 0] >= threshold) & (truth.get("occluded")[..., 0] > 0)
    events, frames = occlusion_intervals(occluded, alive)
    n = int(events.sum())
    return {
        "visible_fraction": float(visible_fraction(visible, alive).mean()),
        "occlusion_events": float(events.float().mean()),
        "mean_occlusion_s": float(frames.sum()) * dt / n if n else 0.0,
    }
