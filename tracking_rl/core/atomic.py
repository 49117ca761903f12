"""Every file the project writes goes through here: a temporary file in the same directory, then a rename.

A reader (or a process killed mid-write) therefore sees each file either as it was or as it is now, never
half-written: ``os.replace`` within one directory is atomic on POSIX file systems. The temporary name is
``.<name>.<pid>.<random>.tmp`` beside the target, removed again when the writer raises.

* ``writing(path)``: a context manager yielding the temporary ``Path``, for writers that want a file name
  (``torch.save``, matplotlib, OpenCV's ``VideoWriter``, ``csv``); the rename happens when the block ends
  without an exception.
* ``write_text`` / ``write_bytes`` / ``write_json`` / ``save_torch`` / ``save_figure``: the common cases.
* ``read_json(path, who)``: the reading side, with an error that names the file (and the line of a
  truncated or malformed document).
"""
from __future__ import annotations

import contextlib
import json
import os
import secrets
from pathlib import Path
from typing import Any, Iterator


def _fsync_dir(directory: Path) -> None:
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:  # pragma: no cover - platforms without directory descriptors
        return
    try:
        os.fsync(fd)
    except OSError:  # pragma: no cover
        pass
    finally:
        os.close(fd)


@contextlib.contextmanager
def writing(path: str | Path, durable: bool = True) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success it is flushed to disk and renamed to ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp")
    try:
        yield tmp
        if not tmp.exists():
            raise FileNotFoundError(f"{path}: the writer produced no file (expected one at {tmp})")
        if durable:
            fd = os.open(tmp, os.O_RDONLY)
            try:
                os.fsync(fd)
            finally:
                os.close(fd)
        os.replace(tmp, path)
        if durable:
            _fsync_dir(path.parent)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        raise


def write_bytes(path: str | Path, data: bytes) -> Path:
    with writing(path) as tmp:
        tmp.write_bytes(data)
    return Path(path)


def write_text(path: str | Path, text: str) -> Path:
    with writing(path) as tmp:
        with open(tmp, "w", encoding="utf-8", newline="\n") as f:
            f.write(text)
    return Path(path)


def write_json(path: str | Path, obj: Any) -> Path:
    """``obj`` as indented JSON with sorted keys (the format of every ``eval.json``)."""
    return write_text(path, json.dumps(obj, indent=2, sort_keys=True))


def save_torch(path: str | Path, obj: Any) -> Path:
    import torch  # lazy: start-up time (the train app locks its run directory before torch loads)

    with writing(path) as tmp:
        torch.save(obj, tmp)
    return Path(path)


def save_figure(fig, path: str | Path, **kwargs) -> Path:
    """``fig.savefig`` through a temporary file; the format comes from ``path``'s suffix."""
    path = Path(path)
    kwargs.setdefault("format", path.suffix.lstrip(".") or "png")
    with writing(path) as tmp:
        fig.savefig(tmp, **kwargs)
    return path


def read_json(path: str | Path, who: str = "json") -> Any:
    """The JSON document at ``path``; a missing, truncated or malformed file raises ``ValueError`` naming it."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise FileNotFoundError(f"{who}: no file at {path}") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as err:
        raise ValueError(f"{who}: {path} line {err.lineno} column {err.colno}: not valid JSON ({err.msg}); "
                         "expected the complete file its writer produces") from None
