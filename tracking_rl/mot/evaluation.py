"""Build the MOT trackers from the config, run them over sequences and score them (TrackEval + decision rewards).

Trackers (``tracker=``):

* ``rl``: :class:`~tracking_rl.tracking.tracker.Tracker` with :class:`~tracking_rl.mot.policy.QPolicy` over
  the trained Q network (``task.association`` pairs, ``task.fusion`` accept rule);
* ``bytetrack``: the same tracker core with :class:`~tracking_rl.tracking.bytetrack.ByteTrackPolicy`
  (``task.baseline`` thresholds; ``task.association.cmc``, the camera-motion compensation, as ``rl``'s);
* ``sort``, ``supervision`` (ByteTrack), ``ocsort``, ``botsort``: Roboflow ``trackers``' SORT, ByteTrack, OC-SORT
  and BoT-SORT, outside references on the same detections (``task.peers.<name>``: their keyword arguments;
  ``task.association.cmc=truth`` tracks in the scene's world frame, ``boxes`` is an error:
  :mod:`tracking_rl.mot.reference`).
"""

from __future__ import annotations

import time

from omegaconf import DictConfig

from envs.config import ConfigError
from tracking_rl.core.config import section
from tracking_rl.mot.play import PlayStats, play_sequence
from tracking_rl.mot.policy import Fusion, QPolicy, q_network
from tracking_rl.mot.reference import PEERS, run_peer
from tracking_rl.mot.rewards import RewardBook, RewardConfig
from tracking_rl.mot.sources import eval_sequences
from tracking_rl.tracking.bytetrack import ByteTrackTracker
from tracking_rl.tracking.cmc import check_mode
from tracking_rl.tracking.tracker import Tracker, TrackerConfig

TRACKERS = ("rl", "bytetrack", *PEERS)


def association_config(task) -> TrackerConfig:
    node = section(task, "association")
    try:
        if "cmc" in node:
            check_mode(node["cmc"])
    except ValueError as err:
        raise ConfigError(str(err)) from err  # task.association.cmc: expected one of none | boxes | truth, got ...
    try:
        return TrackerConfig(**node)
    except (TypeError, ValueError) as err:
        raise ConfigError(f"task.association: {err}") from err


def reward_config(task) -> RewardConfig:
    try:
        return RewardConfig(**section(task, "reward"))
    except TypeError as err:
        raise ConfigError(f"task.reward: {err}") from err


def fusion_config(task) -> Fusion | None:
    node = section(task, "fusion")
    if not node.pop("enabled"):
        return None
    try:
        return Fusion(**{k: tuple(v) if k == "kinds" else v for k, v in node.items()})
    except TypeError as err:
        raise ConfigError(f"task.fusion: {err}") from err


def make_tracker(cfg: DictConfig, name: str, width: int, height: int, actor=None):
    """The tracker ``name`` for ``width x height`` images (``actor``: the trained Q actor, for ``rl``)."""
    task = cfg.task
    if name == "rl":
        if actor is None:
            raise ValueError("tracker=rl needs a trained agent: pass checkpoint=PATH")
        assoc = association_config(task)
        return Tracker(width, height, QPolicy(q_network(actor), fusion_config(task), tracker_config=assoc), config=assoc)
    if name == "bytetrack":
        cmc = association_config(task).cmc  # task.association.cmc, checked there
        try:
            return ByteTrackTracker(width, height, cmc=cmc, **section(task, "baseline"))
        except TypeError as err:
            raise ConfigError(f"task.baseline: {err}") from err
    if name in PEERS:
        return None  # run by run_peer below
    raise ConfigError(f"tracker: expected one of {TRACKERS}, got {name!r}")


def peer_cameras(cmc: str, seq):
    """The cameras an outside tracker tracks through (``task.association.cmc``, checked): ``None`` for ``none``,
    the sequence's stored cameras for ``truth``; ``boxes`` (our trackers' estimate from their own predictions) is
    an error, as is ``truth`` on a sequence without a camera."""
    if cmc == "none":
        return None
    if cmc == "boxes":
        raise ConfigError(f"task.association.cmc=boxes: the outside trackers ({' | '.join(PEERS)}) take none | "
                          "truth; boxes estimates the motion from our tracker's own predictions")
    if seq.camera is None:
        raise ConfigError(f"task.association.cmc=truth: sequence {seq.name} has no camera (a data set's sequences "
                          "have none); use task.association.cmc=none")
    return seq.frame_cameras()


def run_tracker_on(cfg: DictConfig, name: str, sequences, actor=None, with_rewards: bool = True):
    """Run tracker ``name`` over ``sequences``: ``({sequence name: Tracks}, PlayStats)``."""
    preds, total = {}, PlayStats()
    rewards = reward_config(cfg.task) if with_rewards else None
    peer_cmc = association_config(cfg.task).cmc if name in PEERS else None
    for seq in sequences:
        if name in PEERS:
            t0 = time.perf_counter()
            preds[seq.name] = run_peer(name, seq.frame_detections(), width=seq.width, height=seq.height,
                                       cameras=peer_cameras(peer_cmc, seq), **section(cfg.task, f"peers.{name}"))
            stats = PlayStats(frames=seq.num_frames)
            stats.seconds["association"] = time.perf_counter() - t0
        else:
            tracker = make_tracker(cfg, name, seq.width, seq.height, actor)
            book = RewardBook(seq.gt, seq.num_frames, rewards) if rewards is not None else None
            preds[seq.name], stats = play_sequence(tracker, seq, book)
        total.add(stats)
    return preds, total


def speed_metrics(stats: PlayStats) -> dict:
    """Frames per second of each timed stage and of the whole tracker step."""
    out = {}
    for stage, s in stats.seconds.items():
        if s > 0:
            out[f"fps_{stage}"] = stats.frames / s
    step = sum(stats.seconds.values())
    if step > 0:
        out["fps_tracker"] = stats.frames / step
    return out


def score(sequences, preds, stats: PlayStats) -> dict:
    """Flat ``eval.json`` numbers: TrackEval's combined and per-sequence metrics, decision rewards, speed."""
    from tracking_rl.mot.metrics import evaluate_tracks, flat_metrics  # lazy: optional extra (trackeval)

    out = flat_metrics(evaluate_tracks(sequences, preds))
    out["sequences"] = len(sequences)
    out["frames"] = stats.frames
    if stats.decisions:
        out["decisions"] = stats.decisions
        out["decision_accuracy"] = stats.right / stats.decisions
        out["mean_return"] = stats.reward / len(sequences)
    out.update(speed_metrics(stats))
    detect = sum(s.detect_seconds for s in sequences)
    if detect > 0:
        out["fps_detection"] = stats.frames / detect
    return out


def evaluate_mot_policy(cfg: DictConfig, actor, episodes: int, seed: int) -> tuple[dict, dict]:
    """``train.py``'s evaluation for ``task=mot``: the greedy agent (``tracker=rl``) on ``episodes`` held-out
    sequences from index ``seed`` on (or the data set's evaluation split). The traces: the ``sequences`` and the
    ``actor`` (what ``MOTTask.videos`` re-plays, ``tracking_rl.mot.videos``)."""
    sequences = eval_sequences(cfg, episodes, seed)
    preds, stats = run_tracker_on(cfg, "rl", sequences, actor)
    metrics = score(sequences, preds, stats)
    metrics["episodes"] = len(sequences)
    return metrics, {"sequences": sequences, "actor": actor}
