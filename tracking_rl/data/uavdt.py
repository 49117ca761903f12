"""UAVDT benchmark (M-xxxx sequences, ``UAV-benchmark-MOTD_v1.0``): ground truth, ignored regions, attributes.

Files of sequence ``<seq>`` (e.g. ``M0101``):

* ``GT/<seq>_gt_whole.txt``, 9 comma-separated columns (general rules in :mod:`tracking_rl.data.table`):
  ``frame_index, target_id, bbox_left, bbox_top, bbox_width, bbox_height, out_of_view, occlusion,
  object_category``. ``frame_index`` is 1-based. Codes, as the UAVDT readme gives them:
  ``out_of_view`` 1 no-out, 2 medium-out, 3 small-out (:data:`OUT_OF_VIEW_NAMES`); ``occlusion`` 1 no-occ,
  2 large-occ, 3 medium-occ, 4 small-occ (:data:`OCCLUSION_NAMES`; note the order); ``object_category``
  1 car, 2 truck, 3 bus (:data:`CATEGORY_NAMES`, checked). The format has no score or visibility
  column: :class:`UAVDTTracks` holds -1 there.
* ``GT/<seq>_gt_ignore.txt``, ignored regions, the same 9 columns; only frame and box matter, the other
  columns (typically -1) are read as integers and carried through unchanged.
* ``M_attr/<split>/<seq>_attr.txt``, one line of 10 comma-separated 0/1 flags for the sequence attributes,
  in the order :data:`ATTRIBUTE_NAMES` (weather: daylight, night, fog; flying altitude: low, medium, high;
  camera view: front, side, bird; duration: long-term). This order is our assumption from the benchmark's
  attribute list (it matches public loaders); it is not stated in the files themselves.

MOT protocol: UAVDT's multi-object-tracking evaluation scores **cars only**: every vehicle counts as a car
(the truck and bus categories are collapsed into car, :func:`cars_only`).

Ignored regions: :func:`in_ignored_region` applies the same ">= 50 % of the prediction's area inside the
frame's ignored regions" rule as VisDrone (:mod:`tracking_rl.data.regions`). That UAVDT's own toolkit uses
exactly this rule is an assumption, not checked against its code.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import numpy as np

from tracking_rl.core import atomic
from tracking_rl.data.errors import DataFormatError
from tracking_rl.data.regions import DROP_THRESHOLD, in_regions
from tracking_rl.data.table import (
    Layout,
    check_file,
    read_lines,
    read_table,
    split_fields,
    write_table,
)
from tracking_rl.data.tracks import Tracks

CAR, TRUCK, BUS = 1, 2, 3
CATEGORY_NAMES: dict[int, str] = {CAR: "car", TRUCK: "truck", BUS: "bus"}
OUT_OF_VIEW_NAMES: dict[int, str] = {1: "no-out", 2: "medium-out", 3: "small-out"}
OCCLUSION_NAMES: dict[int, str] = {1: "no-occ", 2: "large-occ", 3: "medium-occ", 4: "small-occ"}

ATTRIBUTE_NAMES: tuple[str, ...] = (
    "daylight", "night", "fog",                 # weather condition
    "low-alt", "medium-alt", "high-alt",        # flying altitude
    "front-view", "side-view", "bird-view",     # camera view
    "long-term",                                # duration
)
"""Order of the 0/1 flags in ``<seq>_attr.txt`` (assumed, see the module docstring)."""

GT_SUFFIX, IGNORE_SUFFIX, ATTR_SUFFIX = "_gt_whole.txt", "_gt_ignore.txt", "_attr.txt"

_COLUMNS = ("frame_index", "target_id", "bbox_left", "bbox_top", "bbox_width", "bbox_height", "out_of_view",
            "occlusion", "object_category")
GT_LAYOUT = Layout("UAVDT gt_whole", _COLUMNS, counts=(9,), integers=frozenset({0, 1, 6, 7, 8}),
                   choices=((8, frozenset(CATEGORY_NAMES)),))
IGNORE_LAYOUT = Layout("UAVDT gt_ignore", _COLUMNS, counts=(9,), integers=frozenset({0, 1, 6, 7, 8}))


@dataclass(eq=False, repr=False, kw_only=True)
class UAVDTTracks(Tracks):
    """:class:`~tracking_rl.data.tracks.Tracks` plus ``out_of_view`` and ``occlusion`` (int64 ``[N]``).

    ``category`` holds ``object_category``; ``score`` and ``visibility`` are not in the format (-1).
    """

    out_of_view: np.ndarray | None = None
    occlusion: np.ndarray | None = None

    SCHEMA: ClassVar = {**Tracks.SCHEMA, "out_of_view": (np.int64, ()), "occlusion": (np.int64, ())}


def _read(path, layout: Layout) -> UAVDTTracks:
    t = read_table(path, layout)
    return UAVDTTracks(frame=t[:, 0], id=t[:, 1], xywh=t[:, 2:6], out_of_view=t[:, 6], occlusion=t[:, 7],
                       category=t[:, 8])


def read_uavdt_gt(path: str | Path) -> UAVDTTracks:
    """Read ``<seq>_gt_whole.txt`` (categories 1 car, 2 truck, 3 bus)."""
    return _read(path, GT_LAYOUT)


def read_uavdt_ignore(path: str | Path) -> UAVDTTracks:
    """Read ``<seq>_gt_ignore.txt``: the ignored regions, one row per region and frame."""
    return _read(path, IGNORE_LAYOUT)


def _write(path, tracks: Tracks, what: str) -> None:
    n = len(tracks)
    oov = getattr(tracks, "out_of_view", np.full(n, -1))
    occ = getattr(tracks, "occlusion", np.full(n, -1))
    kinds = ("int", "int", "box", "box", "box", "box", "int", "int", "int")
    values = (tracks.frame, tracks.id, *tracks.xywh.T, oov, occ, tracks.category)
    write_table(path, list(zip(_COLUMNS, values, kinds)), what=what)


def write_uavdt_gt(path: str | Path, tracks: Tracks) -> None:
    """Write ``<seq>_gt_whole.txt`` (9 columns)."""
    _write(path, tracks, GT_LAYOUT.what)


def write_uavdt_ignore(path: str | Path, regions: Tracks) -> None:
    """Write ``<seq>_gt_ignore.txt`` (9 columns)."""
    _write(path, regions, IGNORE_LAYOUT.what)


def read_uavdt_attributes(path: str | Path) -> dict[str, bool]:
    """Read ``<seq>_attr.txt``: ``{name: flag}`` in :data:`ATTRIBUTE_NAMES` order.

    Exactly one non-blank line of 10 comma-separated values, each 0 or 1.
    """
    path = check_file(path, "UAVDT attribute")
    expected = f"expected one line of {len(ATTRIBUTE_NAMES)} comma-separated 0/1 flags ({', '.join(ATTRIBUTE_NAMES)})"
    lines = list(read_lines(path))
    if len(lines) != 1:
        raise DataFormatError(path, lines[1][0] if lines else None,
                              f"{'no' if not lines else 'more than one'} line of flags; {expected}")
    lineno, text = lines[0]
    fields = split_fields(text)
    if len(fields) != len(ATTRIBUTE_NAMES):
        raise DataFormatError(path, lineno, f"{expected}, got {len(fields)}")
    for j, token in enumerate(fields):
        if token not in ("0", "1"):
            raise DataFormatError(path, lineno, f"column {j + 1} ({ATTRIBUTE_NAMES[j]}) must be 0 or 1, "
                                                f"got {token!r}; {expected}")
    return {name: token == "1" for name, token in zip(ATTRIBUTE_NAMES, fields)}


def write_uavdt_attributes(path: str | Path, attributes: Mapping[str, bool]) -> None:
    """Write ``<seq>_attr.txt`` from a mapping holding exactly the keys :data:`ATTRIBUTE_NAMES`."""
    if set(attributes) != set(ATTRIBUTE_NAMES):
        raise ValueError(f"attributes must have exactly the keys {ATTRIBUTE_NAMES}, got {sorted(attributes)}")
    line = ",".join("1" if attributes[name] else "0" for name in ATTRIBUTE_NAMES)
    atomic.write_text(path, line + "\n")


def cars_only(tracks: Tracks) -> Tracks:
    """The MOT protocol's view: a copy with every category set to :data:`CAR` (truck and bus collapsed)."""
    columns = tracks.columns()
    columns["category"] = np.full(len(tracks), CAR, dtype=np.int64)
    return type(tracks)(**columns)


def in_ignored_region(predictions: Tracks, ignore: Tracks, threshold: float = DROP_THRESHOLD) -> np.ndarray:
    """Boolean ``[N]``: prediction ``i`` lies ``>= threshold`` (area fraction) inside its frame's ignored regions."""
    return in_regions(predictions, ignore, threshold)


@dataclass(eq=False)
class UAVDTSequence:
    """One UAVDT sequence: ground truth, ignored regions (empty if the file is absent), attributes (or ``None``)."""

    name: str
    gt: UAVDTTracks
    ignore: UAVDTTracks
    attributes: dict[str, bool] | None


def read_uavdt_sequence(gt_dir: str | Path, name: str, attr_path: str | Path | None = None) -> UAVDTSequence:
    """Read ``<gt_dir>/<name>_gt_whole.txt`` (required), ``<name>_gt_ignore.txt`` (optional) and ``attr_path``."""
    gt_dir = Path(gt_dir)
    ignore = gt_dir / f"{name}{IGNORE_SUFFIX}"
    return UAVDTSequence(name=name, gt=read_uavdt_gt(gt_dir / f"{name}{GT_SUFFIX}"),
                         ignore=read_uavdt_ignore(ignore) if ignore.exists() else UAVDTTracks.empty(),
                         attributes=None if attr_path is None else read_uavdt_attributes(attr_path))
