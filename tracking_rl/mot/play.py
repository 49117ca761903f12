"""Play a tracker over a sequence, frame by frame, timing its stages and (optionally) rewarding its decisions.

:func:`play_sequence` drives ``Tracker.decisions`` with the tracker's own ``policy.decide``, exactly as
``Tracker.step`` does, so the output equals ``run_tracker``'s; around it, it times the decision calls
(``agent``) apart from the rest of the step (``association``: prediction, matching, features, track
bookkeeping) and, given a :class:`~tracking_rl.mot.rewards.RewardBook`, scores every decision as the training
environment does (the scoring is not timed).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import torch

from tracking_rl.data.tracks import Tracks
from tracking_rl.mot.rewards import RewardBook
from tracking_rl.mot.sequence import Sequence
from tracking_rl.tracking.boxes import xyxy_to_xywh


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
    rows = []
    correct = book.cfg.correct if book is not None else None
    for frame, (boxes, scores) in enumerate(sequence.frame_detections(), start=1):
        agent = scoring = 0.0
        if book is not None:
            book.begin_frame(frame, boxes)
        t0 = time.perf_counter()
        gen = tracker.decisions(boxes, scores)
        actions = None
        while True:
            try:
                pending = next(gen) if actions is None else gen.send(actions)
            except StopIteration as stop:
                result = stop.value
                break
            a0 = time.perf_counter()
            actions = tracker.policy.decide(pending.kind, pending.features)
            a1 = time.perf_counter()
            agent += a1 - a0
            if book is not None:
                r = book.rewards(pending.kind, pending.track_id, pending.det_index, np.asarray(torch.as_tensor(actions)),
                                 pending.track_box)
                stats.decisions += len(r)
                stats.reward += float(r.sum())
                stats.right += int((r == correct).sum())
                scoring += time.perf_counter() - a1
        total = time.perf_counter() - t0 - scoring
        if book is not None:
            book.end_frame(result.record)
        stats.seconds["agent"] += agent
        stats.seconds["association"] += total - agent
        stats.frames += 1
        if len(result):
            xywh = xyxy_to_xywh(torch.as_tensor(result.boxes)).to(torch.float64).cpu().numpy()
            rows.append((np.full(len(result), frame, np.int64), np.asarray(torch.as_tensor(result.ids).cpu()),
                         xywh.reshape(-1, 4), np.asarray(torch.as_tensor(result.scores, dtype=torch.float64).cpu())))
    if not rows:
        return Tracks.empty(), stats
    f, i, b, s = (np.concatenate(c) for c in zip(*rows))
    return Tracks(frame=f, id=i, xywh=b, score=s), stats
