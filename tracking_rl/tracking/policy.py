"""The decision hook: what a tracker asks its policy, and the actions it may answer.

Each frame the tracker forms three batches of candidate decisions and calls
``policy.decide(kind, features) -> actions`` once per non-empty batch, in this order:

=========================  ==========================================  ==============================
``kind``                   one row per                                 actions (:class:`enum.IntEnum`)
=========================  ==========================================  ==============================
``"matched"``              (track, detection) pair from association    ``UPDATE=0``, ``IGNORE_DETECTION=1``
``"unmatched_track"``      track left without a detection              ``COAST=0``, ``TERMINATE=1``
``"unmatched_detection"``  detection left without a track              ``START=0``, ``REJECT=1``
=========================  ==========================================  ==============================

``features`` is a float tensor ``[n, NUM_FEATURES]`` laid out as in :mod:`~tracking_rl.tracking.features`;
``actions`` must be ``[n]`` integers (a LongTensor, or anything ``torch.as_tensor`` takes) in ``{0, 1}``.
A track whose pair is answered ``IGNORE_DETECTION`` is then asked about as an ``"unmatched_track"``; the
ignored detection is discarded (it belonged to that track by association, so starting a track on it
would duplicate the target).

A policy may also carry ``tracker_config`` (a :class:`~tracking_rl.tracking.tracker.TrackerConfig`): the
association the tracker should run for it (e.g. ByteTrack's two stages); ``two_stage`` is read from it.
A DQN agent is a policy whose ``decide`` runs a Q network on ``features`` (one head per kind, or the kind
one-hot appended) and takes the arg-max / epsilon-greedy action.
"""

from __future__ import annotations

import enum
from typing import Protocol, runtime_checkable

import numpy as np
import torch

MATCHED = "matched"
UNMATCHED_TRACK = "unmatched_track"
UNMATCHED_DETECTION = "unmatched_detection"
DECISION_KINDS = (MATCHED, UNMATCHED_TRACK, UNMATCHED_DETECTION)


class MatchedAction(enum.IntEnum):
    UPDATE = 0
    IGNORE_DETECTION = 1


class UnmatchedTrackAction(enum.IntEnum):
    COAST = 0
    TERMINATE = 1


class UnmatchedDetectionAction(enum.IntEnum):
    START = 0
    REJECT = 1


ACTIONS = {MATCHED: MatchedAction, UNMATCHED_TRACK: UnmatchedTrackAction,
           UNMATCHED_DETECTION: UnmatchedDetectionAction}
NUM_ACTIONS = 2


@runtime_checkable
class Policy(Protocol):
    def decide(self, kind: str, features: torch.Tensor) -> torch.Tensor: ...


class ConstantPolicy:
    """The same action for every decision of a kind (defaults: UPDATE, COAST, START: keep everything)."""

    def __init__(self, matched: int = MatchedAction.UPDATE, unmatched_track: int = UnmatchedTrackAction.COAST,
                 unmatched_detection: int = UnmatchedDetectionAction.START):
        self.actions = {MATCHED: int(matched), UNMATCHED_TRACK: int(unmatched_track),
                        UNMATCHED_DETECTION: int(unmatched_detection)}

    def decide(self, kind: str, features: torch.Tensor) -> torch.Tensor:
        return torch.full((features.shape[0],), self.actions[kind], dtype=torch.int64, device=features.device)


def check_actions(kind: str, actions, n: int, device) -> torch.Tensor:
    """``actions`` as int64 ``[n]`` on ``device``; ValueError naming ``kind`` if the shape or a value is wrong."""
    if kind not in ACTIONS:
        raise ValueError(f"unknown decision kind {kind!r}, expected one of {DECISION_KINDS}")
    if isinstance(actions, np.ndarray) and actions.dtype.kind in "iu" and actions.shape == (n,):
        # the common numpy answer, checked in numpy (a few microseconds instead of a dozen torch calls)
        if n and (actions.min() < 0 or actions.max() >= NUM_ACTIONS):
            names = ", ".join(f"{m.name}={m.value}" for m in ACTIONS[kind])
            raise ValueError(f"policy.decide({kind!r}) returned an action outside {{{names}}}")
        return torch.from_numpy(actions.astype(np.int64, copy=False)).to(device)
    a = torch.as_tensor(actions, device=device)
    if a.dtype.is_floating_point or a.dtype.is_complex:
        raise ValueError(f"policy.decide({kind!r}) returned {a.dtype} actions, expected integers")
    a = a.to(torch.int64).reshape(-1) if a.ndim <= 1 else a
    if a.shape != (n,):
        raise ValueError(f"policy.decide({kind!r}) returned shape {tuple(a.shape)}, expected ({n},)")
    if n and ((a < 0) | (a >= NUM_ACTIONS)).any():
        names = ", ".join(f"{m.name}={m.value}" for m in ACTIONS[kind])
        raise ValueError(f"policy.decide({kind!r}) returned an action outside {{{names}}}")
    return a
