"""``OcclusionTask`` (``task=occlusion``): the IBVS task among occluder discs (``scene=occluders``).

After the IBVS state and reward the chain adds a Kalman estimate of the target on the ground
(``TargetEstimateTransform``), the occlusion features (``OcclusionStateTransform``: time to occlusion ``t_occ``,
time to leave the field of view ``t_exit``, depth; ``task.features`` picks them) and a penalty on every step
the target is hidden (``OcclusionRewardTransform``). Evaluated as the IBVS task (visibility included).
"""
from __future__ import annotations

from omegaconf import OmegaConf

from envs.uav_env import UAVTrackingEnv
from tracking_rl.core import config as C
from tracking_rl.core import schema as S
from tracking_rl.core.config import ConfigError
from tracking_rl.tasks.ibvs import IBVSTask, state_switches
from tracking_rl.transforms.occlusion_reward import OcclusionRewardTransform
from tracking_rl.transforms.ibvs_state import state_dim
from tracking_rl.transforms.occlusion_state import OcclusionStateTransform
from tracking_rl.transforms.target_estimate import TargetEstimateTransform


class OcclusionTask(IBVSTask):
    report_metrics = IBVSTask.report_metrics + ("visible_fraction",)

    def check(self) -> None:
        super().check()
        cfg = self.cfg
        feats = C.get(cfg, "task.features")
        C.need(all(f in S.OCCLUSION_FEATURES for f in feats) and len(set(feats)) == len(feats), "task.features",
               "a subset of " + ", ".join(S.OCCLUSION_FEATURES), feats)
        C.choice(cfg, "task.t_occ_formula", S.T_OCC_FORMULAS)
        C.choice(cfg, "task.kalman.model", S.KALMAN_MODELS)
        C.greater_zero(cfg, "task.horizon_s", "task.target_extent_m", "task.depth_ref")
        C.in_unit(cfg, "task.visible_threshold")

    def extra_stages(self, base: UAVTrackingEnv) -> list:
        task = self.cfg.task
        kf = OmegaConf.to_container(task.kalman, resolve=True)
        try:
            return [
                TargetEstimateTransform(base.camera, base.cfg.dt, **kf),
                OcclusionStateTransform(base.camera, features=list(task.features), horizon_s=task.horizon_s,
                                        target_extent_m=task.target_extent_m, depth_ref=task.depth_ref,
                                        formula=task.t_occ_formula, accel_case=kf["model"] == "ca",
                                        base_dim=state_dim(command=bool(task.state_command), **state_switches(task))),
                OcclusionRewardTransform(penalty=task.hidden_penalty, visible_threshold=task.visible_threshold),
            ]
        except TypeError as err:
            raise ConfigError(f"task.kalman: {err}") from err
