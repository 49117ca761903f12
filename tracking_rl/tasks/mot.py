"""``MOTTask`` (``task=mot``): a DQN-family agent makes the track life-cycle decisions ByteTrack hard-codes.

One environment step is one decision (``tracking_rl.mot.env.MOTDecisionEnv``) over sequences of the simulator
(``scene=table4 | mot_crowd``) or of a data set on disk (``data=<format> data.root=PATH``,
``tracking_rl.mot.sources``). The evaluation runs the greedy agent as the tracker (``tracker=rl``) over held-out
sequences and scores it with TrackEval's metrics (HOTA, MOTA, IDF1, ...); with ``eval.video=N`` the first N
of them as annotated videos (:meth:`MOTTask.videos`).
"""
from __future__ import annotations

from pathlib import Path

from torchrl.envs import Compose, InitTracker, RewardSum, TransformedEnv

from envs.mot_scene import MOTSceneConfig
from tracking_rl.agents.value import ValueAgent
from tracking_rl.core import config as C
from tracking_rl.core import schema as S
from tracking_rl.core.config import ConfigError
from tracking_rl.mot.detections import BurstConfig, NoisyDetectorConfig
from tracking_rl.mot.env import MOTDecisionEnv
from tracking_rl.mot.evaluation import (
    association_config,
    evaluate_mot_policy,
    reward_config,
)
from tracking_rl.mot.sources import check_camera, train_stream
from tracking_rl.mot.videos import check_video_count, write_mot_videos
from tracking_rl.tasks.base import Task
from tracking_rl.tasks.ibvs import scene_name


class MOTTask(Task):
    report_metrics = ("HOTA", "MOTA", "IDF1", "IDSW", "decision_accuracy")
    writes_videos = True

    def check(self) -> None:
        cfg, t = self.cfg, self.cfg.task
        if not issubclass(self.agent_family, ValueAgent):
            raise ConfigError(f"algo: expected a DQN-family algo for task=mot (algo=dqn | ddqn | dddqn), got "
                              f"{cfg.algo.name!r}")
        NoisyDetectorConfig.from_dict(t.detector, prefix="task.detector")
        C.in_unit(cfg, "task.fusion.alpha", "task.fusion.threshold")
        C.choice(cfg, "task.association.cmc", S.CMC_MODES)
        check_camera(cfg)
        if cfg.data is None:
            if "mot" not in cfg.scene:
                raise ConfigError(f"scene: task=mot needs a scene with a 'mot' section (scene=table4 | mot_crowd | "
                                  f"uav_mot), {scene_name(cfg)} has none")
            MOTSceneConfig.from_dict(cfg.scene.mot, prefix="scene.mot")
            BurstConfig.from_dict(cfg.scene.mot.burst, prefix="scene.mot.burst")

    def _make_env(self, num_envs: int, seed: int) -> TransformedEnv:
        cfg = self.cfg
        base = MOTDecisionEnv(train_stream(cfg, seed), num_envs, tracker_config=association_config(cfg.task),
                              reward=reward_config(cfg.task), device=cfg.device)
        return TransformedEnv(base, Compose(RewardSum(), InitTracker()))

    def evaluate(self, actor, episodes: int | None = None, seed: int | None = None) -> tuple[dict, dict]:
        episodes, seed = self._eval_counts(episodes, seed)
        return evaluate_mot_policy(self.cfg, actor, episodes, seed)

    def videos(self, traces: dict, out: Path, episodes: int) -> list[Path]:
        """The first ``episodes`` evaluation sequences played again by the agent, as annotated videos
        (``tracking_rl.mot.videos``): ``out/episode_<k>.webm``."""
        sequences = traces["sequences"]
        n = check_video_count(episodes, len(sequences))
        return write_mot_videos(self.cfg, "rl", sequences[:n], out, actor=traces["actor"])
