"""The exception the MOT data readers raise for a file that does not follow its format."""

from __future__ import annotations

from pathlib import Path


class DataFormatError(ValueError):
    """A data file breaks its format.

    The message reads ``"<path>:<line>: <what is wrong>"`` (``"<path>: ..."`` when no single line is at
    fault) and, for the comma-separated tables, ends with the column layout the reader expected, e.g.
    ``"gt/gt.txt:7: expected 9 comma-separated columns (frame, id, bb_left, ...), got 5"``.

    Attributes: ``path`` (str, as given to the reader), ``line`` (1-based line number, or ``None``),
    ``reason`` (the message without the location).
    """

    def __init__(self, path: str | Path, line: int | None, reason: str):
        self.path = str(path)
        self.line = line
        self.reason = reason
        where = self.path if line is None else f"{self.path}:{line}"
        super().__init__(f"{where}: {reason}")

    def __reduce__(self):  # keep the exception picklable (multiprocessing data loaders)
        return type(self), (self.path, self.line, self.reason)
