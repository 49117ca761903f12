"""VisDrone2019-MOT annotation and result files (``annotations/<sequence>.txt``).

Layout (comma-separated; general rules in :mod:`tracking_rl.data.table`), 10 columns, the same for ground
truth and for submitted results:

    frame_index, target_id, bbox_left, bbox_top, bbox_width, bbox_height, score, object_category,
    truncation, occlusion

* ``frame_index`` 1-based; ``target_id`` the track id;
* ``score``: in ground truth 1 (box evaluated) or 0 (box ignored); in results the confidence;
* ``object_category``: :data:`CATEGORY_NAMES` (0 ignored region ... 11 others), checked to be in 0..11;
* ``truncation`` (ground truth: 0 none, 1 partial, i.e. 1%-50% outside the frame) and ``occlusion``
  (0 none, 1 partial 1%-50%, 2 heavy 50%-100%); -1 in results. Not range-checked.

Evaluation rules (these follow the VisDrone2019-MOT toolkit description and its MATLAB code,
VisDrone2018-MOT-toolkit ``evalMOT.m`` / ``eval/dropObjects.m``):

* only the five categories in :data:`EVAL_CATEGORIES` are scored (pedestrian, car, van, truck, bus);
* the boxes of category 0 (ignored region) **and 11 (others)** of a frame form that frame's ignored regions
  (:data:`IGNORE_REGION_CATEGORIES`; pass ``categories={IGNORED_REGION}`` for the category-0 regions alone);
* a prediction with at least half of its area inside the ignored regions of its frame is dropped before
  matching (:func:`in_ignored_region`; the rule and its geometry are in :mod:`tracking_rl.data.regions`),
  and so is one labelled 0 or 11 (the toolkit's stated intent: "drop objects in ignored region or labeled as
  others"; its code's label test, ``det(:,8) ~= 0 | det(:,8) ~= 11``, is always true, so the toolkit itself
  keeps such predictions); the toolkit cleans the ground truth the same way (``dropObjects(gt, gt)``), i.e.
  ``drop_ignored(gt, gt)``.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import numpy as np

from tracking_rl.data.regions import DROP_THRESHOLD, in_regions
from tracking_rl.data.table import Layout, read_table, write_table
from tracking_rl.data.tracks import Tracks

CATEGORY_NAMES: dict[int, str] = {
    0: "ignored regions", 1: "pedestrian", 2: "people", 3: "bicycle", 4: "car", 5: "van", 6: "truck",
    7: "tricycle", 8: "awning-tricycle", 9: "bus", 10: "motor", 11: "others",
}
"""VisDrone ``object_category`` codes."""

IGNORED_REGION, PEDESTRIAN, CAR, VAN, TRUCK, BUS, OTHERS = 0, 1, 4, 5, 6, 9, 11

EVAL_CATEGORIES: frozenset[int] = frozenset({PEDESTRIAN, CAR, VAN, TRUCK, BUS})
"""The categories the official VisDrone MOT evaluation scores: pedestrian, car, van, truck, bus."""

IGNORE_REGION_CATEGORIES: frozenset[int] = frozenset({IGNORED_REGION, OTHERS})
"""Ground-truth categories whose boxes act as ignored regions in the toolkit (0 ignored region, 11 others)."""

LAYOUT = Layout("VisDrone-MOT annotation", (
    "frame_index", "target_id", "bbox_left", "bbox_top", "bbox_width", "bbox_height", "score",
    "object_category", "truncation", "occlusion"), counts=(10,), integers=frozenset({0, 1, 7, 8, 9}),
    choices=((7, frozenset(CATEGORY_NAMES)),))


@dataclass(eq=False, repr=False, kw_only=True)
class VisDroneTracks(Tracks):
    """:class:`~tracking_rl.data.tracks.Tracks` plus ``truncation`` and ``occlusion`` (int64 ``[N]``).

    ``category`` holds ``object_category``; ``visibility`` is not in the format (-1).
    """

    truncation: np.ndarray | None = None
    occlusion: np.ndarray | None = None

    SCHEMA: ClassVar = {**Tracks.SCHEMA, "truncation": (np.int64, ()), "occlusion": (np.int64, ())}

    def ignored_regions(self, frame: int, categories: Iterable[int] = IGNORE_REGION_CATEGORIES) -> np.ndarray:
        """``xywh`` ``[K, 4]`` of the ignored regions of one (1-based) frame."""
        return ignored_regions(self, frame, categories)

    def objects(self) -> VisDroneTracks:
        """The rows that are not ignored regions (category not in :data:`IGNORE_REGION_CATEGORIES`)."""
        return self.select(~np.isin(self.category, list(IGNORE_REGION_CATEGORIES)))

    def evaluated(self) -> VisDroneTracks:
        """The rows of the scored categories (:data:`EVAL_CATEGORIES`)."""
        return self.with_categories(EVAL_CATEGORIES)


def read_visdrone(path: str | Path) -> VisDroneTracks:
    """Read a VisDrone-MOT annotation or result file (10 columns)."""
    t = read_table(path, LAYOUT)
    return VisDroneTracks(frame=t[:, 0], id=t[:, 1], xywh=t[:, 2:6], score=t[:, 6], category=t[:, 7],
                          truncation=t[:, 8], occlusion=t[:, 9])


def write_visdrone(path: str | Path, tracks: Tracks) -> None:
    """Write the 10-column VisDrone-MOT layout; ``truncation`` / ``occlusion`` -1 when ``tracks`` lacks them."""
    n = len(tracks)
    trunc = getattr(tracks, "truncation", np.full(n, -1))
    occ = getattr(tracks, "occlusion", np.full(n, -1))
    names = LAYOUT.columns
    write_table(path, [(names[0], tracks.frame, "int"), (names[1], tracks.id, "int"),
                       *((names[2 + k], tracks.xywh[:, k], "box") for k in range(4)),
                       (names[6], tracks.score, "real"), (names[7], tracks.category, "int"),
                       (names[8], trunc, "int"), (names[9], occ, "int")], what=LAYOUT.what)


def ignored_regions(gt: Tracks, frame: int, categories: Iterable[int] = IGNORE_REGION_CATEGORIES) -> np.ndarray:
    """``xywh`` ``[K, 4]`` of the boxes of ``gt`` in ``frame`` whose category is in ``categories``."""
    rows = (gt.frame == frame) & np.isin(gt.category, list(categories))
    return gt.xywh[rows]


def _regions(gt: Tracks, categories) -> Tracks:
    return gt.select(np.isin(gt.category, list(categories)))


def in_ignored_region(predictions: Tracks, gt: Tracks, threshold: float = DROP_THRESHOLD,
                      categories: Iterable[int] = IGNORE_REGION_CATEGORIES) -> np.ndarray:
    """Boolean ``[N]``: prediction ``i`` lies ``>= threshold`` (area fraction) inside its frame's ignored regions."""
    return in_regions(predictions, _regions(gt, categories), threshold)


def drop_ignored(predictions: Tracks, gt: Tracks, threshold: float = DROP_THRESHOLD,
                 categories: Iterable[int] = IGNORE_REGION_CATEGORIES) -> Tracks:
    """``predictions`` without the rows :func:`in_ignored_region` flags and without rows labelled with an
    ignore category (0, 11): the VisDrone toolkit's cleaning of results (and, with ``gt`` twice, of the ground
    truth)."""
    categories = list(categories)
    drop = in_ignored_region(predictions, gt, threshold, categories) | np.isin(predictions.category, categories)
    return predictions.select(~drop)
