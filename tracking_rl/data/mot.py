"""MOTChallenge (MOT16 / MOT17 / MOT20) files: ``gt/gt.txt``, ``det/det.txt``, tracker results, ``seqinfo.ini``.

Layouts (comma-separated, one box per line; general rules in :mod:`tracking_rl.data.table`):

* ground truth ``gt.txt``, 9 columns:
  ``frame, id, bb_left, bb_top, bb_width, bb_height, conf, class, visibility``. ``conf`` is the 0/1
  "consider this box" flag, ``class`` the MOT16/17 class code (1 pedestrian, 2 person on vehicle, 3 car,
  4 bicycle, 5 motorbike, 6 non-motorized vehicle, 7 static person, 8 distractor, 9 occluder, 10 occluder
  on the ground, 11 occluder full, 12 reflection; MOT20 adds 13 crowd), ``visibility`` in ``[0, 1]``.
  (MOT15's 10-column ground truth with world coordinates reads with :func:`read_mot_results`.)
* public detections ``det.txt``, 10 columns ``frame, -1, bb_left, bb_top, bb_width, bb_height, conf, x, y, z``
  (id and world coordinates -1); the short variant with 7 columns (no ``x, y, z``) is accepted too, the
  absent columns reading as -1. The confidence is required (a 6-column line is an error naming column 7)
  and must lie in ``[0, 1]`` by default: the trackers' thresholds, decision features and fusion score are
  probabilities. Raw detector scores (MOT17's DPM detections, e.g. ``2.3092`` or negative values) are
  read only when asked for explicitly, ``read_mot_det(path, conf_range=None)`` (any finite value) or
  another ``conf_range=(low, high)``; a data set loaded for the tracker needs them rescaled to ``[0, 1]``.
* tracker results, 10 columns ``frame, id, bb_left, bb_top, bb_width, bb_height, conf, -1, -1, -1`` (the
  last three are the world coordinates ``x, y, z``, -1 for 2D tracking).

Frames are 1-based (a frame < 1 is a :class:`~tracking_rl.data.errors.DataFormatError`, and so is a frame past
``num_frames`` when a reader is given the sequence length, as :func:`read_mot_sequence` does with
``seqLength``); boxes are in pixels
with ``(bb_left, bb_top)`` the top-left corner. Each reader returns :class:`MOTTracks` in file order.

``seqinfo.ini`` (section ``[Sequence]``; keys ``name, imDir, frameRate, seqLength, imWidth, imHeight, imExt``,
matched case-insensitively, other keys ignored) reads into :class:`SeqInfo`. Images are named
``<imDir>/<frame:06d><imExt>``, e.g. ``img1/000001.jpg``.
"""

from __future__ import annotations

import configparser
import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import numpy as np

from tracking_rl.core import atomic
from tracking_rl.data.errors import DataFormatError
from tracking_rl.data.table import (
    Layout,
    check_file,
    format_real,
    parse_number,
    read_table,
    write_table,
)
from tracking_rl.data.tracks import Tracks

_BOX = ("bb_left", "bb_top", "bb_width", "bb_height")

GT_LAYOUT = Layout("MOTChallenge ground-truth", ("frame", "id", *_BOX, "conf", "class", "visibility"),
                   counts=(9,), integers=frozenset({0, 1, 7}))
DET_LAYOUT = Layout("MOTChallenge detection", ("frame", "id", *_BOX, "conf", "x", "y", "z"),
                    counts=(10, 7), integers=frozenset({0, 1}))
DET_CONF_RANGE = (0.0, 1.0)
"""The confidences ``read_mot_det`` accepts unless told otherwise (``conf_range``)."""
_RAW_SCORES = (" (a detection's confidence is a probability here; raw detector scores, e.g. MOT17's DPM "
               "detections, must be rescaled to [0, 1] first)")
RESULTS_LAYOUT = Layout("MOTChallenge tracker-result", ("frame", "id", *_BOX, "conf", "x", "y", "z"),
                        counts=(10,), integers=frozenset({0, 1}))


@dataclass(eq=False, repr=False, kw_only=True)
class MOTTracks(Tracks):
    """:class:`~tracking_rl.data.tracks.Tracks` plus ``xyz`` float64 ``[N, 3]``, the world coordinates
    of det/result files (-1 when not given, and always -1 for ground truth)."""

    xyz: np.ndarray | None = None

    SCHEMA: ClassVar = {**Tracks.SCHEMA, "xyz": (np.float64, (3,))}


def _tracks(table: np.ndarray, *, category=None, visibility=None, xyz=None) -> MOTTracks:
    return MOTTracks(frame=table[:, 0], id=table[:, 1], xywh=table[:, 2:6], score=table[:, 6],
                     category=category, visibility=visibility, xyz=xyz)


def read_mot_gt(path: str | Path, num_frames: int | None = None, num_frames_source: str = "") -> MOTTracks:
    """Ground truth ``gt.txt`` (9 columns): ``score`` = conf flag, ``category`` = class, ``visibility``.
    ``num_frames``: the sequence length (a row past it is an error; ``num_frames_source`` names its origin)."""
    t = read_table(path, GT_LAYOUT, max_frame=num_frames, max_frame_source=num_frames_source)
    return _tracks(t, category=t[:, 7], visibility=t[:, 8])


def read_mot_det(path: str | Path, conf_range: tuple[float, float] | None = DET_CONF_RANGE,
                 num_frames: int | None = None, num_frames_source: str = "") -> MOTTracks:
    """Detections ``det.txt`` (10 or 7 columns): ``score`` = conf, ``xyz``; no category/visibility (-1).

    ``conf_range``: the accepted confidences, inclusive (default ``[0, 1]``); ``None`` accepts any finite
    value (raw detector scores). ``num_frames``: as for :func:`read_mot_gt`.
    """
    layout = DET_LAYOUT
    if conf_range is not None:
        lo, hi = (float(v) for v in conf_range)
        note = _RAW_SCORES if (lo, hi) == DET_CONF_RANGE else ""
        layout = dataclasses.replace(DET_LAYOUT, ranges=((6, lo, hi, note),))
    t = read_table(path, layout, max_frame=num_frames, max_frame_source=num_frames_source)
    return _tracks(t, xyz=t[:, 7:10])


def read_mot_results(path: str | Path) -> MOTTracks:
    """Tracker results (10 columns): ``id`` = track id, ``score`` = conf, ``xyz`` (usually -1)."""
    t = read_table(path, RESULTS_LAYOUT)
    return _tracks(t, xyz=t[:, 7:10])


def _xyz(tracks: Tracks) -> np.ndarray:
    xyz = getattr(tracks, "xyz", None)
    return np.full((len(tracks), 3), -1.0) if xyz is None else xyz


def _box_columns(tracks: Tracks, names=_BOX):
    return [(name, tracks.xywh[:, k], "box") for k, name in enumerate(names)]


def write_mot_gt(path: str | Path, tracks: Tracks) -> None:
    """Write ``gt.txt`` (9 columns) from ``frame, id, xywh, score, category, visibility``."""
    write_table(path, [("frame", tracks.frame, "int"), ("id", tracks.id, "int"), *_box_columns(tracks),
                       ("conf", tracks.score, "real"), ("class", tracks.category, "int"),
                       ("visibility", tracks.visibility, "real")], what=GT_LAYOUT.what)


def write_mot_det(path: str | Path, tracks: Tracks) -> None:
    """Write ``det.txt`` (10 columns) from ``frame, id (normally -1), xywh, score, xyz``."""
    _write_10(path, tracks, DET_LAYOUT.what)


def write_mot_results(path: str | Path, tracks: Tracks) -> None:
    """Write tracker results (10 columns) from ``frame, id, xywh, score, xyz`` (xyz -1 unless given)."""
    _write_10(path, tracks, RESULTS_LAYOUT.what)


def _write_10(path, tracks: Tracks, what: str) -> None:
    xyz = _xyz(tracks)
    write_table(path, [("frame", tracks.frame, "int"), ("id", tracks.id, "int"), *_box_columns(tracks),
                       ("conf", tracks.score, "real"),
                       *((name, xyz[:, k], "real") for k, name in enumerate("xyz"))], what=what)


# --------------------------------------------------------------------------------------------------
# seqinfo.ini
# --------------------------------------------------------------------------------------------------
SEQINFO_KEYS = ("name", "imDir", "frameRate", "seqLength", "imWidth", "imHeight", "imExt")
"""Keys of ``seqinfo.ini``'s ``[Sequence]`` section, in the order MOTChallenge writes them."""


@dataclass(frozen=True)
class SeqInfo:
    """``seqinfo.ini`` of one sequence. ``frame_rate`` in frames per second; sizes in pixels."""

    name: str
    frame_rate: float
    seq_length: int
    im_width: int
    im_height: int
    im_dir: str = "img1"
    im_ext: str = ".jpg"

    @property
    def frame_numbers(self) -> range:
        """``1 .. seq_length`` (1-based)."""
        return range(1, self.seq_length + 1)

    def image_name(self, frame: int) -> str:
        """``"000001.jpg"`` for frame 1; ``frame`` must be in ``1 .. seq_length``."""
        if not 1 <= frame <= self.seq_length:
            raise ValueError(f"frame {frame} outside 1..{self.seq_length} of {self.name}")
        return f"{frame:06d}{self.im_ext}"

    def image_path(self, sequence_dir: str | Path, frame: int) -> Path:
        """``<sequence_dir>/<imDir>/<frame:06d><imExt>``."""
        return Path(sequence_dir) / self.im_dir / self.image_name(frame)


def _key_line(text: str, key: str) -> int | None:
    """1-based number of the line that sets ``key`` (case-insensitively), if any."""
    for lineno, line in enumerate(text.splitlines(), start=1):
        name, sep, _ = line.partition("=")
        if sep and name.strip().lower() == key.lower():
            return lineno
    return None


def read_seqinfo(path: str | Path) -> SeqInfo:
    """Read ``seqinfo.ini``. Missing section/keys or non-numeric sizes raise ``DataFormatError``."""
    path = check_file(path, "MOTChallenge seqinfo.ini")
    text = path.read_text(encoding="utf-8-sig")
    expected = f"expected a [Sequence] section with keys {', '.join(SEQINFO_KEYS)}"
    parser = configparser.ConfigParser(interpolation=None)
    try:
        parser.read_string(text, source=str(path))
    except configparser.Error as exc:
        line = getattr(exc, "lineno", None)
        if line is None and getattr(exc, "errors", None):
            line = exc.errors[0][0]
        raise DataFormatError(path, line, f"not an ini file ({exc.message.splitlines()[0]}); {expected}") from None
    if not parser.has_section("Sequence"):
        raise DataFormatError(path, None, f"no [Sequence] section; {expected}")
    sec = parser["Sequence"]
    missing = [k for k in SEQINFO_KEYS if k.lower() not in sec]
    if missing:
        raise DataFormatError(path, None, f"[Sequence] lacks {', '.join(missing)}; {expected}")

    def number(key: str, integer: bool) -> float | int:
        raw = sec[key.lower()].strip()
        value = parse_number(raw)
        ok = value is not None and value > 0 and (not integer or value == int(value))
        if not ok:
            kind = "a positive integer" if integer else "a positive number"
            raise DataFormatError(path, _key_line(text, key), f"{key} must be {kind}, got {raw!r}; {expected}")
        return int(value) if integer else value

    return SeqInfo(name=sec["name"].strip(), frame_rate=number("frameRate", False),
                   seq_length=number("seqLength", True), im_width=number("imWidth", True),
                   im_height=number("imHeight", True), im_dir=sec["imdir"].strip(), im_ext=sec["imext"].strip())


def write_seqinfo(path: str | Path, info: SeqInfo) -> None:
    """Write ``seqinfo.ini`` in MOTChallenge's own layout (``key=value``, no spaces, keys in camelCase)."""
    values = (info.name, info.im_dir, format_real(info.frame_rate), info.seq_length, info.im_width,
              info.im_height, info.im_ext)
    lines = ["[Sequence]"] + [f"{k}={v}" for k, v in zip(SEQINFO_KEYS, values)]
    atomic.write_text(path, "\n".join(lines) + "\n")


# --------------------------------------------------------------------------------------------------
# a sequence folder
# --------------------------------------------------------------------------------------------------
@dataclass(eq=False)
class MOTSequence:
    """One MOTChallenge sequence folder: ``seqinfo.ini`` and, where present, ``gt/gt.txt`` and ``det/det.txt``."""

    info: SeqInfo
    gt: MOTTracks | None
    det: MOTTracks | None


def read_mot_sequence(sequence_dir: str | Path,
                      conf_range: tuple[float, float] | None = DET_CONF_RANGE) -> MOTSequence:
    """Read ``<sequence_dir>/seqinfo.ini`` (required), ``gt/gt.txt`` and ``det/det.txt`` (``None`` if absent).

    A ``gt`` or ``det`` row past ``seqLength`` is a :class:`DataFormatError`; ``conf_range`` as for
    :func:`read_mot_det`.
    """
    root = Path(sequence_dir)
    gt, det, ini = root / "gt" / "gt.txt", root / "det" / "det.txt", root / "seqinfo.ini"
    info = read_seqinfo(ini)
    frames = {"num_frames": info.seq_length, "num_frames_source": f"seqLength of {ini}"}
    return MOTSequence(info=info,
                       gt=read_mot_gt(gt, **frames) if gt.exists() else None,
                       det=read_mot_det(det, conf_range, **frames) if det.exists() else None)
