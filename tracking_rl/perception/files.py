"""Reading this package's ``torch.save`` files (data sets, weights) with errors that name the path."""
from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

import torch


def load_checked(path: str | Path, *, fmt: str, version: int, keys: Sequence[str], who: str, kind: str,
                 error: type[ValueError], hint: str = "") -> dict[str, Any]:
    """The dict stored at ``path`` by ``torch.save``, read with ``weights_only=True`` (nothing executed).

    Raises ``FileNotFoundError`` when there is no file, and ``error`` when the file is not a readable
    ``torch.save`` file, is not a dict of format ``fmt`` and version ``version``, or lacks one of ``keys``. Every
    message starts with ``who`` and names the path; ``kind`` says what was expected (``"dataset file"``),
    ``hint`` how to make one.
    """
    path = Path(path)
    where = repr(str(path))
    if not path.is_file():
        raise FileNotFoundError(f"{who}: no {kind} at {where} (expected a {fmt} {kind}{hint})")
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:  # unpickling / zip errors: a corrupt or foreign file
        raise error(f"{who}: {where} is not a readable torch.save file ({type(err).__name__}: {str(err)[:200]}); "
                    f"expected a {fmt} {kind}") from err
    if not isinstance(state, dict) or state.get("format") != fmt:
        raise error(f"{who}: {where} is not a {fmt} {kind}")
    if state.get("version") != version:
        raise error(f"{who}: {where} has version {state.get('version')!r}, expected {version}")
    missing = [k for k in keys if k not in state]
    if missing:
        raise error(f"{who}: {where} lacks the keys {missing}")
    return state
