"""Strict reading and compact writing of the comma-separated numeric tables the MOT formats share.

What a reader accepts (every format in this package, MOTChallenge, VisDrone and UAVDT alike):

* one record per line, fields separated by **commas**; spaces or tabs around a field are ignored, and a
  single trailing comma at the end of a line is tolerated (some VisDrone annotation files have one);
  whitespace-*separated* lines are rejected (a hint in the error says so);
* blank (or whitespace-only) lines anywhere, a trailing newline, ``\\r\\n`` line ends and a UTF-8 byte order
  mark; line numbers in errors count every physical line, blank ones included;
* numbers written as decimal literals (``12``, ``-1``, ``0.5``, ``.5``, ``1e3``); ``nan``, ``inf``,
  hexadecimal and ``1_000`` are rejected, as are values that overflow to infinity;
* integer columns (frame, id, categories, flags) hold integral values; ``3`` and ``3.0`` both mean 3,
  ``3.5`` is an error;
* the frame column holds values >= 1 (frames are 1-based in all three formats), and ``<= max_frame`` when
  the reader knows the sequence length (MOTChallenge ``seqLength``); the width and height columns values
  >= 0 (zero-size boxes are allowed); a column with a closed range (a detection's confidence in
  ``[0, 1]``) values inside it;
* a line shorter than the shortest accepted form is an error naming the first missing column.

A format with optional trailing columns (MOTChallenge ``det.txt``) lists the column counts it accepts; the
absent columns read as the placeholder :data:`MISSING` (-1), the value the formats themselves write for
"not given".

Writers emit comma-separated lines ending in ``\\n`` with no spaces: integer columns as integers, box
coordinates rounded to 2 decimals with trailing zeros dropped (``912``, ``1359.1``, ``413.27``), other real
columns (scores, visibility, world coordinates) in the shortest form that reads back to the same float
(``0.86486``, ``1``, ``-1``). Reading a written file therefore gives back the same arrays, boxes up to the
0.01 px rounding.
"""

from __future__ import annotations

import errno
import itertools
import math
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tracking_rl.core import atomic
from tracking_rl.data.errors import DataFormatError

MISSING = -1
"""Placeholder for a value a file does not give (ids of detections, absent columns, unused fields)."""

_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")


@dataclass(frozen=True)
class Layout:
    """The columns of one comma-separated format.

    ``columns``: names of the widest accepted form, in file order. ``counts``: the accepted numbers of
    columns (widest first); a shorter line fills the absent trailing columns with :data:`MISSING`.
    ``integers``: 0-based indices of the columns that must hold integers. ``frame``: index of the 1-based
    frame column. ``sizes``: indices of the width/height columns (must be >= 0). ``choices``:
    ``(index, allowed values)`` pairs for code columns (e.g. category) with a closed set of values.
    ``ranges``: ``(index, low, high, note)`` for columns whose values must lie in ``[low, high]``; ``note`` is
    appended to the error (what to do about it).
    """

    what: str
    columns: tuple[str, ...]
    counts: tuple[int, ...]
    integers: frozenset[int]
    frame: int = 0
    sizes: tuple[int, ...] = (4, 5)
    choices: tuple[tuple[int, frozenset[int]], ...] = ()
    ranges: tuple[tuple[int, float, float, str], ...] = ()

    @property
    def expected(self) -> str:
        """``"9 comma-separated columns (frame, id, ...)"``; optional tails in brackets for variable layouts."""
        counts = sorted(self.counts)
        if len(counts) == 1:
            n = f"{counts[0]}"
        else:
            n = ", ".join(str(c) for c in counts[:0:-1]) + f" or {counts[0]}"
        names = ", ".join(self.columns[: counts[0]])
        for lo, hi in itertools.pairwise(counts):
            names += "[, " + ", ".join(self.columns[lo:hi])
        names += "]" * (len(counts) - 1)
        return f"{n} comma-separated columns ({names})"


def check_file(path: str | Path, what: str) -> Path:
    """``Path(path)``, or ``FileNotFoundError`` naming ``path`` when there is no such file."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(errno.ENOENT, f"{what} file not found", str(path))
    return path


def split_fields(line: str) -> list[str]:
    """The comma-separated fields of one (non-blank) line, stripped; one trailing comma is dropped."""
    fields = [f.strip() for f in line.split(",")]
    if len(fields) > 1 and fields[-1] == "":
        fields.pop()
    return fields


def read_lines(path: Path) -> Iterable[tuple[int, str]]:
    """``(1-based line number, stripped text)`` for every non-blank line of ``path``."""
    with path.open(encoding="utf-8-sig", newline=None) as fh:
        for lineno, raw in enumerate(fh, start=1):
            text = raw.strip()
            if text:
                yield lineno, text


def parse_number(token: str) -> float | None:
    """The finite float a decimal literal spells, or ``None``."""
    if not _NUMBER.fullmatch(token):
        return None
    value = float(token)
    return value if math.isfinite(value) else None


def _number(value: float) -> str:
    return str(int(value)) if value == int(value) else repr(value)


def read_table(path: str | Path, layout: Layout, *, max_frame: int | None = None,
               max_frame_source: str = "") -> np.ndarray:
    """All records of ``path`` as a float64 array ``[N, len(layout.columns)]`` (file order).

    Raises :class:`DataFormatError` on the first malformed line and ``FileNotFoundError`` for a missing
    file. Integer columns come back as integral floats; convert them with ``astype(np.int64)``.
    ``max_frame``: the last frame of the sequence (a larger frame is an error; ``max_frame_source`` says where
    the limit comes from, e.g. ``"seqLength of .../seqinfo.ini"``).
    """
    path = check_file(path, layout.what)
    width = len(layout.columns)
    choices = dict(layout.choices)
    ranges = {j: (lo, hi, note) for j, lo, hi, note in layout.ranges}
    rows: list[list[float]] = []
    for lineno, text in read_lines(path):
        fields = split_fields(text)
        if len(fields) not in layout.counts:
            hint = ""
            if len(fields) == 1 and len(text.split()) > 1:
                hint = " (fields must be separated by commas; whitespace-separated lines are not accepted)"
            elif len(fields) < min(layout.counts):
                j = len(fields)
                hint = f" (column {j + 1}, {layout.columns[j]}, is missing)"
            raise DataFormatError(path, lineno, f"expected {layout.expected}, got {len(fields)}{hint}")
        row = []
        for j, token in enumerate(fields):
            value = parse_number(token)
            col = f"column {j + 1} ({layout.columns[j]})"
            if value is None:
                raise DataFormatError(path, lineno, f"{col} is not a finite number: {token!r}; "
                                                    f"expected {layout.expected}")
            if j in layout.integers and value != int(value):
                raise DataFormatError(path, lineno, f"{col} must be an integer, got {token!r}; "
                                                    f"expected {layout.expected}")
            if j == layout.frame and value < 1:
                raise DataFormatError(path, lineno, f"{col} must be >= 1 (frames are 1-based), got {token!r}; "
                                                    f"expected {layout.expected}")
            if j == layout.frame and max_frame is not None and value > max_frame:
                src = f" ({max_frame_source})" if max_frame_source else ""
                raise DataFormatError(path, lineno, f"{col} must be <= {max_frame}, the sequence's last frame{src}, "
                                                    f"got {token!r}; expected {layout.expected}")
            if j in layout.sizes and value < 0:
                raise DataFormatError(path, lineno, f"{col} must be >= 0, got {token!r}; "
                                                    f"expected {layout.expected}")
            if j in choices and value not in choices[j]:
                allowed = ", ".join(str(v) for v in sorted(choices[j]))
                raise DataFormatError(path, lineno, f"{col} must be one of {allowed}, got {token!r}; "
                                                    f"expected {layout.expected}")
            if j in ranges and not ranges[j][0] <= value <= ranges[j][1]:
                lo, hi, note = ranges[j]
                raise DataFormatError(path, lineno, f"{col} must be in [{_number(lo)}, {_number(hi)}], got {token!r}"
                                                    f"{note}; expected {layout.expected}")
            row.append(value)
        row.extend([float(MISSING)] * (width - len(row)))
        rows.append(row)
    return np.array(rows, dtype=np.float64).reshape(-1, width)


# --------------------------------------------------------------------------------------------------
# writing
# --------------------------------------------------------------------------------------------------
def format_int(value) -> str:
    return str(int(value))


def format_box(value) -> str:
    """A box coordinate rounded to 2 decimals, trailing zeros dropped: ``912``, ``1359.1``, ``413.27``."""
    text = f"{float(value):.2f}".rstrip("0").rstrip(".")
    return "0" if text == "-0" else text


def format_real(value) -> str:
    """The shortest positional text that reads back as the same float: ``0.86486``, ``1``, ``-1``."""
    text = np.format_float_positional(float(value), unique=True, trim="-")
    return "0" if text == "-0" else text


FORMATTERS = {"int": format_int, "box": format_box, "real": format_real}


def write_table(path: str | Path, columns: Sequence[tuple[str, np.ndarray, str]], *, what: str) -> None:
    """Write ``columns`` (``(name, values [N], kind)`` with kind ``"int"``, ``"box"`` or ``"real"``) to ``path``.

    Refuses (``ValueError``) to write what its readers would reject: non-finite values, frames < 1,
    negative widths/heights (columns named ``*width`` / ``*height``), non-integral integer columns.
    """
    arrays = [np.asarray(values, dtype=np.float64).reshape(-1) for _, values, _ in columns]
    n = len(arrays[0]) if arrays else 0
    for (name, _, kind), values in zip(columns, arrays):
        if len(values) != n:
            raise ValueError(f"cannot write {what} {path}: column {name} has {len(values)} rows, expected {n}")
        bad = ~np.isfinite(values)
        if kind == "int":
            bad |= values != np.round(values)
        if name in ("frame", "frame_index"):
            bad |= values < 1
        if name.endswith(("width", "height")):
            bad |= values < 0
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise ValueError(f"cannot write {what} {path}: row {i} has {name} = {values[i]!r}")
    fmts = [FORMATTERS[kind] for _, _, kind in columns]
    lines = [",".join(fmt(v) for fmt, v in zip(fmts, row)) + "\n" for row in zip(*arrays)]
    atomic.write_text(path, "".join(lines))
