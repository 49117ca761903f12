"""Saving and loading nano detector weights: one ``torch.save`` file of plain tensors and primitives.

A weights file holds ``{"format": FORMAT, "version": VERSION, "arch": {num_classes, width, num_protos},
"input_width": int, "state_dict": {...}, "meta": {...}}`` (``meta``: how it was trained, its held-out figures).
It is read with ``torch.load(weights_only=True)``: nothing in it is executed. The shipped file,
``SHIPPED_WEIGHTS``, is inside the package (``tracking_rl/perception/weights/nano.pt``), so ``perception=nano``
needs no download and no training step.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any


from tracking_rl.core import atomic

from tracking_rl.perception.files import load_checked
from tracking_rl.perception.nano import NanoDetSeg

FORMAT = "tracking_rl.perception.nano"
VERSION = 1
SHIPPED_WEIGHTS = Path(__file__).with_name("weights") / "nano.pt"
_KEYS = ("format", "version", "arch", "input_width", "state_dict", "meta")


class WeightsError(ValueError):
    """A weights file that cannot be read as nano detector weights (the message names the path)."""


def save_weights(path: str | Path, model: NanoDetSeg, input_width: int, meta: dict[str, Any] | None = None) -> Path:
    """Write ``model`` (its training-mode state: BatchNorm kept separate) to ``path``; returns the path."""
    state = {k: v.detach().cpu().clone() for k, v in model.state_dict().items()}
    return atomic.save_torch(path, {"format": FORMAT, "version": VERSION,
                "arch": {"num_classes": model.num_classes, "width": model.width, "num_protos": model.num_protos},
                "input_width": int(input_width), "state_dict": state, "meta": dict(meta or {})})


def load_weights(path: str | Path | None = None) -> tuple[NanoDetSeg, int, dict[str, Any]]:
    """``(model in eval mode, input_width, meta)`` from ``path`` (default: the shipped weights).

    Raises ``FileNotFoundError`` when there is no file at ``path``, and ``WeightsError`` when the file is not a
    readable ``torch.save`` file, is not of format ``FORMAT`` version ``VERSION``, lacks a key, or its tensors do
    not fit the architecture it declares; each message names the path and what was expected.
    """
    path = Path(SHIPPED_WEIGHTS if path is None else path)
    state = load_checked(path, fmt=FORMAT, version=VERSION, keys=_KEYS, who="nano weights", kind="weights file",
                         error=WeightsError, hint=", written by python -m tracking_rl.perception_train")
    try:
        model = NanoDetSeg(**state["arch"])
        model.load_state_dict(state["state_dict"])
    except (TypeError, RuntimeError) as err:
        raise WeightsError(f"nano weights: {str(path)!r} does not fit the architecture {state['arch']!r} ({err})") from err
    return model.eval(), int(state["input_width"]), dict(state["meta"])
