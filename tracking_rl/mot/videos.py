"""Videos of MOT trackers over sequences (``eval.video=N``): record each frame's tracker state, annotate, encode.

A video re-plays its sequence: :func:`record_sequence` builds the tracker again (``make_tracker``, the same
config and agent) and plays it with :func:`~tracking_rl.mot.play.play_sequence` and a :class:`FrameRecorder`,
which only reads the tracker after each frame (its tracks, the frame's decision record and rewards, and for a
policy with ``explain`` the numbers it decided on, :meth:`~tracking_rl.mot.policy.QPolicy.explain`). Tracking
is deterministic, so the replay is the evaluation's run, and the evaluation itself never records: its metrics
are the same with and without videos. A tracker outside the tracker core (``tracker=supervision``) has no
decisions to show: its video draws its output rows (:func:`views_from_tracks`).

Frames: the data set's images where the sequence has them (``Sequence.frame_dir``), else a dark canvas of the
sequence's size (simulated scenes are image-plane only), annotated by :func:`tracking_rl.viz.mot.annotate_mot`.
Files: ``<out>/episode_<k>.<suffix>`` (``k`` from 000, as the UAV tasks' episodes); frame rate ``video.fps``, else
the sequence's own (``seqinfo.ini``), else 30 frames/s.
"""
from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from tracking_rl.core.config import ConfigError
from tracking_rl.data.sequence import Sequence
from tracking_rl.data.tracks import Tracks
from tracking_rl.mot.evaluation import make_tracker, reward_config
from tracking_rl.mot.frame_detector import frame_files, read_frame
from tracking_rl.mot.play import FrameStep, play_sequence
from tracking_rl.mot.rewards import RewardBook
from tracking_rl.tracking.policy import ACTIONS, DECISION_KINDS
from tracking_rl.tracking.state import TrackState
from tracking_rl.viz.mot import DecisionRow, MOTFrameView, TrackRow, annotate_mot, canvas
from tracking_rl.viz.video import VideoWriter, check_codec

DEFAULT_FPS = 30.0  # MOTChallenge's usual rate, where a sequence does not say (simulated scenes)


def check_video_count(n, sequences: int, key: str = "eval.video") -> int:
    """``n`` if it is an integer in ``[0, sequences]``, else a ``ConfigError`` naming ``key``."""
    if not (isinstance(n, (int, np.integer)) and not isinstance(n, bool) and 0 <= n <= sequences):
        raise ConfigError(f"{key}: expected an integer in [0, {sequences}] (the first N of the {sequences} "
                          f"evaluation sequences as videos), got {n!r}")
    return int(n)


def ground_truth(seq: Sequence, frame: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The ground truth of ``frame``: boxes xyxy ``[G, 4]``, ids ``[G]`` and which rows the metrics ignore
    (consider flag 0, or a category outside ``seq.classes``)."""
    gt = seq.gt.at_frame(frame)
    ignored = gt.score == 0
    if seq.classes is not None:
        ignored |= ~np.isin(gt.category, list(seq.classes))
    return gt.xyxy, gt.id, ignored


class FrameRecorder:
    """``play_sequence``'s ``on_frame``: one :class:`~tracking_rl.viz.mot.MOTFrameView` per frame in
    :attr:`views`, read off the tracker after the frame."""

    def __init__(self, sequence: Sequence, tracker_name: str = "", fps: float = DEFAULT_FPS, scored: bool = True):
        self.sequence, self.tracker_name, self.fps = sequence, tracker_name, float(fps)
        self.scored = bool(scored)  # the decisions are rewarded (a RewardBook): show the running reward
        self.views: list[MOTFrameView] = []
        self.ret = 0.0

    def __call__(self, step: FrameStep) -> None:
        tracker = step.tracker
        table = tracker.tracks
        boxes = tracker.motion.boxes_xyxy(table.mean)
        output = set(step.result.ids.tolist())
        tracks = [TrackRow(int(table.id[k]), TrackState(int(table.state[k])).name.lower(), tuple(boxes[k].tolist()),
                           int(table.age[k]), int(table.hits[k]), float(table.score[k]), int(table.id[k]) in output)
                  for k in range(len(table))]
        explain = getattr(tracker.policy, "explain", None)
        decisions = []
        for kind in DECISION_KINDS:
            d = step.result.record[kind]
            if not len(d):
                continue
            info = explain(kind, d.features) if callable(explain) else {}
            rewards = step.rewards.get(kind)
            for i in range(len(d)):
                decisions.append(DecisionRow(
                    kind, ACTIONS[kind](int(d.actions[i])).name, int(d.track_id[i]), int(d.det_index[i]),
                    q_ratio=float(info["q_ratio"][i]) if "q_ratio" in info else None,
                    fusion=float(info["fusion"][i]) if "fusion" in info else None,
                    reward=float(rewards[i]) if rewards is not None else None))
        for r in step.rewards.values():
            self.ret += float(np.sum(r))
        gt_boxes, gt_ids, ignored = ground_truth(self.sequence, step.frame)
        self.views.append(MOTFrameView(
            frame=step.frame, width=self.sequence.width, height=self.sequence.height, fps=self.fps,
            num_frames=self.sequence.num_frames, tracker=self.tracker_name, tracks=tracks, decisions=decisions,
            detections=step.boxes, gt_boxes=gt_boxes, gt_ids=gt_ids, gt_ignored=ignored,
            ret=self.ret if self.scored else None))


def record_sequence(tracker, seq: Sequence, book: RewardBook | None = None, tracker_name: str = "",
                    fps: float = DEFAULT_FPS) -> tuple[Tracks, list[MOTFrameView]]:
    """Play ``tracker`` over ``seq`` (``play_sequence``, rewarded by ``book`` if given) recording every frame:
    its output rows (those of a plain ``play_sequence``) and the frame views."""
    recorder = FrameRecorder(seq, tracker_name, fps, scored=book is not None)
    tracks, _ = play_sequence(tracker, seq, book, recorder)
    return tracks, recorder.views


def views_from_tracks(seq: Sequence, tracks: Tracks, tracker_name: str = "",
                      fps: float = DEFAULT_FPS) -> list[MOTFrameView]:
    """Frame views of a tracker known only by its output rows (every row a tracked, output track)."""
    views = []
    for frame, (boxes, _) in enumerate(seq.frame_detections(), start=1):
        rows = tracks.at_frame(frame)
        xyxy = rows.xyxy
        tr = [TrackRow(int(rows.id[k]), "tracked", tuple(xyxy[k].tolist()), score=float(rows.score[k]))
              for k in np.argsort(rows.id, kind="stable")]
        gt_boxes, gt_ids, ignored = ground_truth(seq, frame)
        views.append(MOTFrameView(frame=frame, width=seq.width, height=seq.height, fps=fps,
                                  num_frames=seq.num_frames, tracker=tracker_name, tracks=tr, detections=boxes,
                                  gt_boxes=gt_boxes, gt_ids=gt_ids, gt_ignored=ignored))
    return views


class FrameImages:
    """The background of frame ``k`` of a sequence: its image (resized to the sequence's size if it differs)
    where ``frame_dir`` holds one, else :func:`~tracking_rl.viz.mot.canvas`."""

    def __init__(self, seq: Sequence):
        self.width, self.height = int(seq.width), int(seq.height)
        try:
            self.files = frame_files(seq.frame_dir) if seq.frame_dir is not None else []
        except FileNotFoundError:  # a folder without images: the canvas
            self.files = []

    def __call__(self, frame: int) -> np.ndarray:
        if not 1 <= frame <= len(self.files):
            return canvas(self.width, self.height)
        img = np.ascontiguousarray(read_frame(self.files[frame - 1]))
        if img.shape[:2] != (self.height, self.width):
            img = cv2.resize(img, (self.width, self.height), interpolation=cv2.INTER_AREA)
        return img


def even(img: np.ndarray) -> np.ndarray:
    """``img`` padded by one dark row / column where its height / width is odd (YUV 4:2:0 needs even sizes)."""
    h, w = img.shape[:2]
    if h % 2 == 0 and w % 2 == 0:
        return img
    out = np.zeros((h + h % 2, w + w % 2, 3), np.uint8)
    out[:h, :w] = img
    return out


def write_sequence_video(path: Path, seq: Sequence, views: list[MOTFrameView], fps: float,
                         codec: str = "vp8") -> Path:
    """One annotated frame per view, encoded at ``fps`` into ``path`` (atomically)."""
    background = FrameImages(seq)
    w, h = seq.width + seq.width % 2, seq.height + seq.height % 2
    with VideoWriter(path, w, h, fps, codec) as writer:
        for view in views:
            writer.write(even(annotate_mot(background(view.frame), view)))
    return Path(path)


def write_mot_videos(cfg, tracker_name: str, sequences: list[Sequence], out: Path, *, actor=None,
                     preds: dict[str, Tracks] | None = None, video=None) -> list[Path]:
    """``out/episode_<k>.<suffix>`` for each of ``sequences`` played by ``tracker_name`` (``cfg``: its task
    settings; ``actor``: the agent of ``tracker=rl``); a tracker ``make_tracker`` cannot build is drawn from its
    output rows ``preds`` (``{sequence name: Tracks}``). ``video``: the ``video.*`` node (default ``cfg.video``)."""
    video = cfg.video if video is None else video
    codec = str(video.codec)
    spec = check_codec(codec)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for k, seq in enumerate(sequences):
        fps = float(video.fps) if video.fps else float(seq.frame_rate or DEFAULT_FPS)
        tracker = make_tracker(cfg, tracker_name, seq.width, seq.height, actor)
        if tracker is not None:
            book = RewardBook(seq.gt, seq.num_frames, reward_config(cfg.task))
            _, views = record_sequence(tracker, seq, book, tracker_name, fps)
        elif preds is not None and seq.name in preds:
            views = views_from_tracks(seq, preds[seq.name], tracker_name, fps)
        else:
            raise ValueError(f"video: tracker={tracker_name} needs its output rows (preds) for {seq.name}")
        paths.append(write_sequence_video(out / f"episode_{k:03d}{spec.suffix}", seq, views, fps, codec))
    return paths
