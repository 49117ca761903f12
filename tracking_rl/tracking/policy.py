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

``features`` is a float64 numpy array ``[n, NUM_FEATURES]`` laid out as in
:mod:`~tracking_rl.tracking.features`; ``actions`` must be ``[n]`` integers in ``{0, 1}``, an int64 numpy
array (:func:`check_actions` takes anything ``np.asarray`` turns into integers, and checks it once, where the
actions enter the tracker). The whole tracker is numpy: torch appears only where the RL agent meets the
TensorDict environment (:mod:`tracking_rl.mot.env`).
A track whose pair is answered ``IGNORE_DETECTION`` is then asked about as an ``"unmatched_track"``; the
ignored detection is discarded (it belonged to that track by association, so starting a track on it
would duplicate the target).

A policy may also carry ``tracker_config`` (a :class:`~tracking_rl.tracking.tracker.TrackerConfig`): the
association the tracker should run for it (e.g. ByteTrack's two stages); ``two_stage`` is read from it.
A DQN agent is a policy whose ``decide`` runs a Q network on ``features`` (one head per kind, or the kind
one-hot appended) and takes the arg-max / epsilon-greedy action (:class:`tracking_rl.mot.policy.QPolicy`).
"""

from __future__ import annotations

import enum
from typing import Protocol, runtime_checkable

import numpy as np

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
    def decide(self, kind: str, features: np.ndarray) -> np.ndarray: ...


class ConstantPolicy:
    """The same action for every decision of a kind (defaults: UPDATE, COAST, START: keep everything)."""

    def __init__(self, matched: int = MatchedAction.UPDATE, unmatched_track: int = UnmatchedTrackAction.COAST,
                 unmatched_detection: int = UnmatchedDetectionAction.START):
        self.actions = {MATCHED: int(matched), UNMATCHED_TRACK: int(unmatched_track),
                        UNMATCHED_DETECTION: int(unmatched_detection)}

    def decide(self, kind: str, features: np.ndarray) -> np.ndarray:
        return np.full(features.shape[0], self.actions[kind], np.int64)


def check_actions(kind: str, actions, n: int) -> np.ndarray:
    """``actions`` as a new int64 numpy array ``[n]``; ValueError naming ``kind`` if the type, the shape or a
    value is wrong. Integer (or bool) arrays and lists are taken; a single value counts as ``[1]``."""
    if kind not in ACTIONS:
        raise ValueError(f"unknown decision kind {kind!r}, expected one of {DECISION_KINDS}")
    try:
        a = np.asarray(actions)
    except (TypeError, ValueError, RuntimeError) as err:
        raise ValueError(f"policy.decide({kind!r}) returned {type(actions).__name__}, not an array of integers "
                         f"({err})") from err
    if a.dtype.kind not in "biu":
        raise ValueError(f"policy.decide({kind!r}) returned {a.dtype} actions, expected integers")
    if a.ndim <= 1:
        a = a.reshape(-1)
    if a.shape != (n,):
        raise ValueError(f"policy.decide({kind!r}) returned shape {tuple(a.shape)}, expected ({n},)")
    if n and (a.min() < 0 or a.max() >= NUM_ACTIONS):
        names = ", ".join(f"{m.name}={m.value}" for m in ACTIONS[kind])
        raise ValueError(f"policy.decide({kind!r}) returned an action outside {{{names}}}")
    return a.astype(np.int64)
