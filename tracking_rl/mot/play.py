"""Play a tracker over a sequence, frame by frame, timing its stages and (optionally) rewarding its decisions.

:func:`play_sequence` answers ``Tracker.decisions`` with the tracker's own ``policy.decide`` through
``answer_decisions``, as ``Tracker.step`` does, so the output equals ``run_tracker``'s; around it, it times the decision calls
(``agent``) apart from the rest of the step (``association``: prediction, matching, features, track
bookkeeping) and, given a :class:`~tracking_rl.mot.rewards.RewardBook`, scores every decision as the training
environment does (the scoring is not timed). Given ``on_frame``, it hands that callable a :class:`FrameStep`
after each frame (outside the timed part; the tracker is only read), e.g. a
:class:`~tracking_rl.mot.videos.FrameRecorder` keeping what a video of the sequence draws.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from tracking_rl.data.tracks import Tracks
from tracking_rl.mot.rewards import RewardBook
from tracking_rl.data.sequence import Sequence
from tracking_rl.tracking.runner import tracks_from_results
from tracking_rl.tracking.tracker import FrameResult, answer_decisions


@dataclass
class PlayStats:
    """Totals over the frames played: seconds per stage, decisions, their summed reward and how many were right."""

    frames: int = 0
    seconds: dict = field(default_factory=lambda: {"association": 0.0, "agent": 0.0})
    decisions: int = 0
    reward: float = 0.0
    right: int = 0

    def add(self, other: PlayStats) -> None:
        self.frames += other.frames
        for k, v in other.seconds.items():
            self.seconds[k] = self.seconds.get(k, 0.0) + v
        self.decisions += other.decisions
        self.reward += other.reward
        self.right += other.right


@dataclass
class FrameStep:
    """One played frame, for ``play_sequence``'s ``on_frame``: the (1-based) ``frame``, its detections
    (``boxes`` xyxy ``[N, 4]``, ``scores`` ``[N]``), the tracker's :class:`FrameResult` (its decision record too),
    the ``tracker`` itself after the frame (read it, do not step it) and the decisions' ``rewards`` by kind (one
    per decision row, in the record's order; empty without a reward book)."""

    frame: int
    boxes: np.ndarray
    scores: np.ndarray
    result: FrameResult
    tracker: object
    rewards: dict[str, np.ndarray]


def play_sequence(tracker, sequence: Sequence, book: RewardBook | None = None,
                  on_frame: Callable[[FrameStep], None] | None = None) -> tuple[Tracks, PlayStats]:
    """Run ``tracker`` (reset first) over ``sequence``'s detections; the output rows as MOTChallenge
    :class:`Tracks` (frame, id, xywh, score) and the :class:`PlayStats`. ``on_frame``: see the module."""
    tracker.reset()
    rewards: dict[str, np.ndarray] = {}
    stats = PlayStats()
    clock = {"agent": 0.0, "scoring": 0.0}

    def decide(kind, features):
        t = time.perf_counter()
        actions = tracker.policy.decide(kind, features)
        clock["agent"] += time.perf_counter() - t
        return actions

    def score(pending, actions):
        t = time.perf_counter()
        r = book.rewards(pending.kind, pending.track_id, pending.det_index, actions, pending.track_box)
        if on_frame is not None:
            rewards[pending.kind] = np.asarray(r, np.float64).copy()
        stats.decisions += len(r)
        stats.reward += float(r.sum())
        stats.right += int((r == book.cfg.correct).sum())
        clock["scoring"] += time.perf_counter() - t

    results = []
    cameras = sequence.frame_cameras()  # the simulator's camera, for task.association.cmc=truth
    for frame, (boxes, scores) in enumerate(sequence.frame_detections(), start=1):
        if book is not None:
            book.begin_frame(frame, boxes)
        clock.update(agent=0.0, scoring=0.0)
        t0 = time.perf_counter()
        result = answer_decisions(tracker.decisions(boxes, scores, camera=cameras[frame - 1]), decide,
                                  score if book is not None else None)
        total = time.perf_counter() - t0 - clock["scoring"]
        if book is not None:
            book.end_frame(result.record)
        stats.seconds["agent"] += clock["agent"]
        stats.seconds["association"] += total - clock["agent"]
        stats.frames += 1
        results.append(result)
        if on_frame is not None:
            on_frame(FrameStep(frame, boxes, scores, result, tracker, dict(rewards)))
            rewards.clear()
    return tracks_from_results(results), stats
