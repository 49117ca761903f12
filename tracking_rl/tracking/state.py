"""Track life-cycle states and the batched track table.

State machine (applied by :class:`~tracking_rl.tracking.tracker.Tracker`; *which* transition happens is the
policy's decision, see :mod:`~tracking_rl.tracking.policy`)::

    (unmatched detection) --START--> TENTATIVE        (TRACKED at once on frame 1 or when min_hits <= 1)
    TENTATIVE --UPDATE, hits >= min_hits--> TRACKED
    TRACKED   --COAST (or IGNORE_DETECTION)--> LOST
    LOST      --UPDATE--> TRACKED                     (same id: re-identified after coasting)
    any       --TERMINATE--> REMOVED                  (dropped from the table; its id is never reused)

Only TRACKED tracks updated on the current frame are reported as output.

:class:`TrackTable` is the public form (torch tensors); the tracker works on :class:`TrackArrays`, the same
fields as numpy arrays (float64), and converts at its boundary.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, fields, replace

import numpy as np
import torch


class TrackState(enum.IntEnum):
    TENTATIVE = 0
    TRACKED = 1
    LOST = 2
    REMOVED = 3


@dataclass
class TrackTable:
    """The live tracks as parallel tensors, one row per track (``T`` rows).

    * ``id`` int64: track id (1, 2, ... in start order, never reused);
    * ``state`` int64: a :class:`TrackState` value;
    * ``mean`` ``[T, 8]``, ``cov`` ``[T, 8, 8]``: Kalman state (:mod:`~tracking_rl.tracking.motion`);
    * ``age`` int64: frames since the track started (0 on its first frame);
    * ``hits`` int64: frames with an update (the start counts as one);
    * ``hit_streak`` int64: consecutive updated frames up to the last one (0 after a coasted frame);
    * ``time_since_update`` int64: frames since the last update (0 right after one; the prediction adds 1);
    * ``score`` float: confidence of the last detection used;
    * ``start_frame`` int64: frame the track started on;
    * ``mask`` bool ``[T, M, M]`` or ``None``: the last detection mask (box frame), ``has_mask`` bool ``[T]``.
    """

    id: torch.Tensor
    state: torch.Tensor
    mean: torch.Tensor
    cov: torch.Tensor
    age: torch.Tensor
    hits: torch.Tensor
    hit_streak: torch.Tensor
    time_since_update: torch.Tensor
    score: torch.Tensor
    start_frame: torch.Tensor
    has_mask: torch.Tensor
    mask: torch.Tensor | None = None

    _PER_ROW = ("id", "state", "mean", "cov", "age", "hits", "hit_streak", "time_since_update", "score",
                "start_frame", "has_mask")

    @classmethod
    def empty(cls, dtype=torch.float64, device="cpu") -> TrackTable:
        long = dict(dtype=torch.int64, device=device)
        real = dict(dtype=dtype, device=device)
        return cls(id=torch.zeros(0, **long), state=torch.zeros(0, **long), mean=torch.zeros(0, 8, **real),
                   cov=torch.zeros(0, 8, 8, **real), age=torch.zeros(0, **long), hits=torch.zeros(0, **long),
                   hit_streak=torch.zeros(0, **long), time_since_update=torch.zeros(0, **long),
                   score=torch.zeros(0, **real), start_frame=torch.zeros(0, **long),
                   has_mask=torch.zeros(0, dtype=torch.bool, device=device), mask=None)

    def __len__(self) -> int:
        return self.id.shape[0]

    def select(self, index) -> TrackTable:
        """Rows ``index`` (bool mask or int indices) as a new table."""
        kw = {f.name: getattr(self, f.name) for f in fields(self)}
        for name in self._PER_ROW:
            kw[name] = kw[name][index]
        if self.mask is not None:
            kw["mask"] = self.mask[index]
        return TrackTable(**kw)

    def cat(self, other: TrackTable) -> TrackTable:
        """This table's rows followed by ``other``'s."""
        kw = {name: torch.cat([getattr(self, name), getattr(other, name)]) for name in self._PER_ROW}
        a, b = self.mask, other.mask
        if a is None and b is None:
            kw["mask"] = None
        else:
            size = (a if a is not None else b).shape[-2:]
            if a is not None and b is not None and a.shape[-2:] != b.shape[-2:]:
                raise ValueError(f"track masks are {tuple(a.shape[-2:])}, new masks {tuple(b.shape[-2:])}: "
                                 "every frame must use the same mask size")
            a = a if a is not None else torch.zeros(len(self), *size, dtype=torch.bool, device=self.id.device)
            b = b if b is not None else torch.zeros(len(other), *size, dtype=torch.bool, device=self.id.device)
            kw["mask"] = torch.cat([a, b])
        return TrackTable(**kw)

    def replace(self, **changes) -> TrackTable:
        return replace(self, **changes)


@dataclass
class TrackArrays:
    """:class:`TrackTable`'s fields as numpy arrays (reals float64, counters int64, ``has_mask`` bool,
    ``mask`` bool ``[T, M, M]`` or ``None``): the tracker's working copy of its tracks."""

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

    _PER_ROW = TrackTable._PER_ROW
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

    def to_table(self, dtype=torch.float64, device="cpu") -> TrackTable:
        """A :class:`TrackTable` holding copies (later changes to these arrays do not reach it)."""
        def t(x, dt):
            return torch.from_numpy(np.array(x)).to(dtype=dt, device=device)

        kw = {name: t(getattr(self, name), torch.int64) for name in self._INTS}
        return TrackTable(**kw, mean=t(self.mean, dtype), cov=t(self.cov, dtype), score=t(self.score, dtype),
                          has_mask=t(self.has_mask, torch.bool),
                          mask=None if self.mask is None else t(self.mask, torch.bool))

    @classmethod
    def from_table(cls, table: TrackTable) -> TrackArrays:
        def a(x, dt):
            return np.array(x.detach().cpu().numpy(), dtype=dt)

        kw = {name: a(getattr(table, name), np.int64) for name in cls._INTS}
        return cls(**kw, mean=a(table.mean, np.float64), cov=a(table.cov, np.float64),
                   score=a(table.score, np.float64), has_mask=a(table.has_mask, bool),
                   mask=None if table.mask is None else a(table.mask, bool))
