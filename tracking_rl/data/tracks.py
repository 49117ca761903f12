"""``Tracks``: the rows of one annotation / detection / tracker-result file as parallel numpy arrays."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from tracking_rl.data.table import MISSING


def _as_int(values, name: str) -> np.ndarray:
    arr = np.asarray(values)
    if arr.dtype.kind == "f":
        if not np.all(np.isfinite(arr)) or not np.all(arr == np.round(arr)):
            raise ValueError(f"{name} must hold integers")
    elif arr.dtype.kind not in "iub" and arr.size:
        raise ValueError(f"{name} must hold integers, got dtype {arr.dtype}")
    return arr.astype(np.int64)


@dataclass(eq=False, repr=False, kw_only=True)
class Tracks:
    """Boxes of one sequence, one row per line of the file, in file order.

    Fields (``N`` rows; all arrays, converted on construction):

    * ``frame`` int64 ``[N]``: frame number, **1-based** as in the files;
    * ``id`` int64 ``[N]``: target / track id, :data:`MISSING` (-1) for detections;
    * ``xywh`` float64 ``[N, 4]``: box ``(left, top, width, height)`` in pixels;
    * ``score`` float64 ``[N]``: the format's confidence column (a 0/1 "consider" flag in ground truth);
    * ``category`` int64 ``[N]``: the format's class / category code;
    * ``visibility`` float64 ``[N]``: visible fraction in ``[0, 1]`` (MOTChallenge ground truth only).

    A column the format does not carry holds :data:`MISSING` (-1), and so does an optional field left out
    of the constructor. Subclasses add per-format columns (:class:`~tracking_rl.data.mot.MOTTracks`,
    :class:`~tracking_rl.data.visdrone.VisDroneTracks`, :class:`~tracking_rl.data.uavdt.UAVDTTracks`).
    """

    frame: np.ndarray
    id: np.ndarray
    xywh: np.ndarray
    score: np.ndarray | None = None
    category: np.ndarray | None = None
    visibility: np.ndarray | None = None

    # field -> (dtype, trailing shape); subclasses extend it with their extra columns
    SCHEMA: ClassVar[dict[str, tuple[type, tuple[int, ...]]]] = {
        "frame": (np.int64, ()), "id": (np.int64, ()), "xywh": (np.float64, (4,)),
        "score": (np.float64, ()), "category": (np.int64, ()), "visibility": (np.float64, ()),
    }

    def __post_init__(self):
        self.frame = _as_int(self.frame, "frame").reshape(-1)
        n = len(self.frame)
        for name, (dtype, tail) in self.SCHEMA.items():
            if name == "frame":
                continue
            value = getattr(self, name)
            if value is None:
                arr = np.full((n, *tail), MISSING, dtype=dtype)
            elif dtype is np.int64:
                arr = _as_int(value, name)
            else:
                arr = np.asarray(value, dtype=dtype)
            if arr.shape != (n, *tail):
                if arr.size == n * int(np.prod(tail, dtype=np.int64)):
                    arr = arr.reshape(n, *tail)
                else:
                    raise ValueError(f"{name} has shape {arr.shape}, expected {(n, *tail)}")
            setattr(self, name, arr)

    # ---------------------------------------------------------------------------------------------
    def __len__(self) -> int:
        return len(self.frame)

    def __repr__(self) -> str:
        if not len(self):
            return f"{type(self).__name__}(empty)"
        return (f"{type(self).__name__}({len(self)} rows, frames {self.frame.min()}..{self.frame.max()}, "
                f"{len(self.ids)} ids)")

    @classmethod
    def empty(cls):
        """No rows."""
        return cls(frame=np.zeros(0, np.int64), id=np.zeros(0, np.int64), xywh=np.zeros((0, 4)))

    def columns(self) -> dict[str, np.ndarray]:
        """``{field: array}`` for every field of the schema."""
        return {name: getattr(self, name) for name in self.SCHEMA}

    def select(self, index) -> Tracks:
        """The rows ``index`` picks (a boolean mask or integer indices), as the same class."""
        index = np.asarray(index)
        if index.size == 0:
            index = index.astype(np.int64)  # np.asarray([]) is float
        if index.dtype == bool and index.shape != (len(self),):
            raise ValueError(f"mask has shape {index.shape}, expected ({len(self)},)")
        return type(self)(**{name: arr[index] for name, arr in self.columns().items()})

    def at_frame(self, frame: int) -> Tracks:
        """The rows of one (1-based) frame."""
        return self.select(self.frame == frame)

    def with_categories(self, categories: Iterable[int]) -> Tracks:
        """The rows whose ``category`` is in ``categories``."""
        return self.select(np.isin(self.category, list(categories)))

    def sorted(self) -> Tracks:
        """Rows ordered by frame, then id (stable)."""
        return self.select(np.lexsort((self.id, self.frame)))

    def equals(self, other) -> bool:
        """Same class and the same values in every column (NaN-free data, exact comparison)."""
        return type(self) is type(other) and all(
            np.array_equal(a, b) for a, b in zip(self.columns().values(), other.columns().values()))

    @property
    def frames(self) -> np.ndarray:
        """Sorted distinct frame numbers."""
        return np.unique(self.frame)

    @property
    def ids(self) -> np.ndarray:
        """Sorted distinct ids."""
        return np.unique(self.id)

    @property
    def xyxy(self) -> np.ndarray:
        """Boxes as ``(left, top, right, bottom)``, float64 ``[N, 4]``."""
        return np.concatenate([self.xywh[:, :2], self.xywh[:, :2] + self.xywh[:, 2:]], axis=1)


def detections_from_tracks(detections: Tracks, num_frames: int | None = None) -> list[tuple[np.ndarray, np.ndarray]]:
    """A detection file's rows (``Tracks``, xywh, 1-based frames) as ``run_tracker`` input: one
    ``(boxes_xyxy [N, 4], scores [N])`` per frame ``1 .. num_frames`` (default: the last frame present)."""
    if len(detections) and detections.frame.min() < 1:
        raise ValueError(f"detections_from_tracks: frame numbers are 1-based, found {detections.frame.min()}")
    last = int(detections.frame.max()) if len(detections) else 0
    num_frames = last if num_frames is None else int(num_frames)
    if num_frames < last:
        raise ValueError(f"detections_from_tracks: num_frames={num_frames} but detections reach frame {last}")
    if len(detections) and (detections.score < 0).any():
        raise ValueError("detections_from_tracks: a score is missing (-1); detections need a confidence")
    xyxy = detections.xyxy
    order = np.argsort(detections.frame, kind="stable")
    bounds = np.searchsorted(detections.frame[order], np.arange(1, num_frames + 2))
    out = []
    for f in range(num_frames):
        rows = order[bounds[f]:bounds[f + 1]]
        out.append((xyxy[rows], detections.score[rows]))
    return out
