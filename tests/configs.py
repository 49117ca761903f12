"""Helpers for tests that compare composed configs key by key."""
from __future__ import annotations


def leaves(cfg, prefix=""):
    """A nested dict flattened to ``{"a.b.c": value}``."""
    out = {}
    for key, value in cfg.items():
        name = f"{prefix}{key}"
        out.update(leaves(value, f"{name}.") if isinstance(value, dict) else {name: value})
    return out

