"""Track life-cycle states and the batched track table.

State machine (applied by :class:`~tracking_rl.tracking.tracker.Tracker`; *which* transition happens is the
policy's decision, see :mod:`~tracking_rl.tracking.policy`)::

    (unmatched detection) --START--> TENTATIVE        (TRACKED at once on frame 1 or when min_hits <= 1)
    TENTATIVE --UPDATE, hits >= min_hits--> TRACKED
    TRACKED   --COAST (or IGNORE_DETECTION)--> LOST
    LOST      --UPDATE--> TRACKED                     (same id: re-identified after coasting)
    any       --TERMINATE--> REMOVED                  (dropped from the table; its id is never reused)

Only TRACKED tracks updated on the current frame are reported as output.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, fields, replace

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
