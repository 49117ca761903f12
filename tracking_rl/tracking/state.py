"""Track life-cycle states and the batched track table.

State machine (applied by :class:`~tracking_rl.tracking.tracker.Tracker`; *which* transition happens is the
policy's decision, see :mod:`~tracking_rl.tracking.policy`)::

    (unmatched detection) --START--> TENTATIVE        (TRACKED at once on frame 1 or when min_hits <= 1)
    TENTATIVE --UPDATE, hits >= min_hits--> TRACKED
    TRACKED   --COAST (or IGNORE_DETECTION)--> LOST
    LOST      --UPDATE--> TRACKED                     (same id: re-identified after coasting)
    any       --TERMINATE--> REMOVED                  (dropped from the table; its id is never reused)

Only TRACKED tracks updated on the current frame are reported as output.

:class:`TrackArrays` holds the tracks as parallel numpy arrays, the tracker's working form (it is numpy
throughout; :attr:`~tracking_rl.tracking.tracker.Tracker.tracks` hands out a copy).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np


class TrackState(enum.IntEnum):
    TENTATIVE = 0
    TRACKED = 1
    LOST = 2
    REMOVED = 3


@dataclass
class TrackArrays:
    """The live tracks as parallel numpy arrays, one row per track (``T`` rows).

    * ``id`` int64: track id (1, 2, ... in start order, never reused);
    * ``state`` int64: a :class:`TrackState` value;
    * ``mean`` float64 ``[T, 8]``, ``cov`` ``[T, 8, 8]``: Kalman state (:mod:`~tracking_rl.tracking.motion`);
    * ``age`` int64: frames since the track started (0 on its first frame);
    * ``hits`` int64: frames with an update (the start counts as one);
    * ``hit_streak`` int64: consecutive updated frames up to the last one (0 after a coasted frame);
    * ``time_since_update`` int64: frames since the last update (0 right after one; the prediction adds 1);
    * ``score`` float64: confidence of the last detection used;
    * ``start_frame`` int64: frame the track started on;
    * ``mask`` bool ``[T, M, M]`` or ``None``: the last detection mask (box frame), ``has_mask`` bool ``[T]``.
    """

    id: np.ndarray
    state: np.ndarray
    mean: np.ndarray
    cov: np.ndarray
    age: np.ndarray
    hits: np.ndarray
    hit_streak: np.ndarray
    time_since_update: np.ndarray
    score: np.ndarray
    start_frame: np.ndarray
    has_mask: np.ndarray
    mask: np.ndarray | None = None

    _PER_ROW = ("id", "state", "mean", "cov", "age", "hits", "hit_streak", "time_since_update", "score",
                "start_frame", "has_mask")
    _INTS = ("id", "state", "age", "hits", "hit_streak", "time_since_update", "start_frame")

    @classmethod
    def empty(cls) -> TrackArrays:
        ints = {name: np.zeros(0, np.int64) for name in cls._INTS}
        return cls(**ints, mean=np.zeros((0, 8)), cov=np.zeros((0, 8, 8)), score=np.zeros(0),
                   has_mask=np.zeros(0, bool), mask=None)

    def __len__(self) -> int:
        return self.id.shape[0]

    def select(self, index) -> TrackArrays:
        """Rows ``index`` (bool mask or int indices) as a new table."""
        index = np.asarray(index)
        if index.dtype == bool:
            index = np.flatnonzero(index)
        kw = {name: getattr(self, name)[index] for name in self._PER_ROW}
        return TrackArrays(**kw, mask=None if self.mask is None else self.mask[index])

    def cat(self, other: TrackArrays) -> TrackArrays:
        """This table's rows followed by ``other``'s (a missing ``mask`` side is filled with empty masks)."""
        kw = {name: np.concatenate([getattr(self, name), getattr(other, name)]) for name in self._PER_ROW}
        a, b = self.mask, other.mask
        if a is None and b is None:
            return TrackArrays(**kw, mask=None)
        size = (a if a is not None else b).shape[-2:]
        if a is not None and b is not None and a.shape[-2:] != b.shape[-2:]:
            raise ValueError(f"track masks are {tuple(a.shape[-2:])}, new masks {tuple(b.shape[-2:])}: "
                             "every frame must use the same mask size")
        a = a if a is not None else np.zeros((len(self), *size), bool)
        b = b if b is not None else np.zeros((len(other), *size), bool)
        return TrackArrays(**kw, mask=np.concatenate([a, b]))

    def copy(self) -> TrackArrays:
        """A copy in the canonical dtypes (reals float64, counters int64, ``has_mask`` and ``mask`` bool): later
        changes to either side do not reach the other."""
        kw = {name: np.array(getattr(self, name), np.int64) for name in self._INTS}
        return TrackArrays(**kw, mean=np.array(self.mean, np.float64), cov=np.array(self.cov, np.float64),
                           score=np.array(self.score, np.float64), has_mask=np.array(self.has_mask, bool),
                           mask=None if self.mask is None else np.array(self.mask, bool))
