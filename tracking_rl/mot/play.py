"""Play a tracker over a sequence, frame by frame, timing its stages and (optionally) rewarding its decisions.

:func:`play_sequence` answers ``Tracker.decisions`` with the tracker's own ``policy.decide`` through
``answer_decisions``, as ``Tracker.step`` does, so the output equals ``run_tracker``'s; around it, it times the decision calls
(``agent``) apart from the rest of the step (``association``: prediction, matching, features, track
bookkeeping) and, given a :class:`~tracking_rl.mot.rewards.RewardBook`, scores every decision as the training
environment does (the scoring is not timed).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

from tracking_rl.data.tracks import Tracks
from tracking_rl.mot.rewards import RewardBook
from tracking_rl.data.sequence import Sequence
from tracking_rl.tracking.runner import tracks_from_results
from tracking_rl.tracking.tracker import answer_decisions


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


def play_sequence(tracker, sequence: Sequence, book: RewardBook | None = None) -> tuple[Tracks, PlayStats]:
    """Run ``tracker`` (reset first) over ``sequence``'s detections; the output rows as MOTChallenge
    :class:`Tracks` (frame, id, xywh, score) and the :class:`PlayStats`."""
    tracker.reset()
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
        stats.decisions += len(r)
        stats.reward += float(r.sum())
        stats.right += int((r == book.cfg.correct).sum())
        clock["scoring"] += time.perf_counter() - t

    results = []
    for frame, (boxes, scores) in enumerate(sequence.frame_detections(), start=1):
        if book is not None:
            book.begin_frame(frame, boxes)
        clock.update(agent=0.0, scoring=0.0)
        t0 = time.perf_counter()
        result = answer_decisions(tracker.decisions(boxes, scores), decide, score if book is not None else None)
        total = time.perf_counter() - t0 - clock["scoring"]
        if book is not None:
            book.end_frame(result.record)
        stats.seconds["agent"] += clock["agent"]
        stats.seconds["association"] += total - clock["agent"]
        stats.frames += 1
        results.append(result)
    return tracks_from_results(results), stats
