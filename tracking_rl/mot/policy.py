"""The learned life-cycle policy: a Q network over one decision's features, with the seed's fusion score.

* :func:`encode_numpy` maps a batch of decision rows (:mod:`~tracking_rl.tracking.features`) of one kind to
  the agent's observation: the 16 features with counts on a log scale, then a one-hot of the decision kind
  (``OBS_DIM`` = 19). The training environment and :class:`QPolicy` both call it, so the network sees the
  same numbers in training and in tracking; :func:`encode` is the same as a tensor, for a torch network.
* :func:`tracking_confidence` is eq. (10), :func:`fusion_score` eq. (11) and :func:`accept` Algorithm 2 of
  seed ``nisd_yolov8_nis_dddqn_uav_mot``.
* :class:`QPolicy` is a tracker policy (``decide(kind, features)``): greedy in Q, or, for the kinds named in
  :class:`Fusion`, "accept" (UPDATE / START / COAST) exactly when ``F_i > threshold``.

Like the tracker, everything here is numpy (features in, actions out); torch is only the trained network
(run as a numpy copy of its weights, :func:`numpy_q`) and :func:`encode`'s tensor.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from tensordict.nn import TensorDictModule

from tracking_rl.agents.networks import DuelingQNet
from tracking_rl.tracking import features as F
from tracking_rl.tracking.policy import (
    DECISION_KINDS,
    MATCHED,
    UNMATCHED_DETECTION,
    UNMATCHED_TRACK,
    MatchedAction,
    UnmatchedDetectionAction,
    UnmatchedTrackAction,
)

#: feature columns that are counts (frames, detections): fed as log(1 + x)
LOG_COLUMNS = (F.TRACK_AGE, F.TIME_SINCE_UPDATE, F.HIT_STREAK, F.HITS, F.UNCERTAINTY, F.CROWDING)
OBS_DIM = F.NUM_FEATURES + len(DECISION_KINDS)
#: the action that keeps the object, per decision kind (what Algorithm 2 calls "accept")
ACCEPT = {MATCHED: int(MatchedAction.UPDATE), UNMATCHED_TRACK: int(UnmatchedTrackAction.COAST),
          UNMATCHED_DETECTION: int(UnmatchedDetectionAction.START)}
DISCARD = {MATCHED: int(MatchedAction.IGNORE_DETECTION), UNMATCHED_TRACK: int(UnmatchedTrackAction.TERMINATE),
           UNMATCHED_DETECTION: int(UnmatchedDetectionAction.REJECT)}


def encode(kind: str, features: np.ndarray) -> torch.Tensor:
    """:func:`encode_numpy` as a float32 tensor, the input of a torch Q network."""
    return torch.from_numpy(encode_numpy(kind, features))


def tracking_confidence(q: np.ndarray, action) -> np.ndarray:
    """Seed eq. (10), ``Q_i = Q(s, a) / max_a' Q(s, a')``, for each row of ``q [n, A]``.

    The ratio is the seed's only where ``max_a' Q > 0``. With negative values it inverts the order (a worse
    action would get a ratio above 1), so where ``max_a' Q <= 0`` we use the reciprocal ``max_a' Q / Q(s, a)``,
    which again lies in ``[0, 1]`` and is 1 exactly for the best action. In both cases ``Q_i = 1`` iff ``a`` is
    a greedy action and ``Q_i < 1`` otherwise (negative when ``Q(s, a) < 0 < max``).
    """
    q = np.asarray(q, np.float64)
    a = np.broadcast_to(np.asarray(action, np.int64), (q.shape[0],))
    qa = q[np.arange(q.shape[0]), a]
    best = q.max(1) if q.shape[0] else np.zeros(0)
    positive = qa / np.where(best > 0, best, 1.0)
    tie = qa == best
    reciprocal = np.where(tie, 1.0, best / np.where(tie, 1.0, qa))
    return np.where(best > 0, positive, reciprocal)


def fusion_score(confidence: np.ndarray, q_confidence: np.ndarray, alpha: float) -> np.ndarray:
    """Seed eq. (11): ``F_i = alpha C_i + (1 - alpha) Q_i``."""
    return alpha * np.asarray(confidence) + (1.0 - alpha) * np.asarray(q_confidence)


def accept(score: np.ndarray, threshold: float) -> np.ndarray:
    """Seed Algorithm 2: accept object ``i`` iff ``F_i > threshold``."""
    return np.asarray(score) > threshold


@dataclass(frozen=True)
class Fusion:
    """Algorithm 2's settings: ``alpha`` (weight of the detection confidence C), ``threshold`` and the
    decision ``kinds`` it rules (the others stay greedy). C is the row's ``DET_SCORE`` feature (0 for an
    unmatched track, which carries no detection)."""

    alpha: float
    threshold: float
    kinds: tuple[str, ...]

    def __post_init__(self):
        for name in ("alpha",):
            if not 0.0 <= float(getattr(self, name)) <= 1.0:
                raise ValueError(f"task.fusion.{name}: expected a number in [0, 1], got {getattr(self, name)!r}")
        bad = [k for k in self.kinds if k not in DECISION_KINDS]
        if bad:
            raise ValueError(f"task.fusion.kinds: unknown kind(s) {bad}, expected a subset of {DECISION_KINDS}")
        object.__setattr__(self, "kinds", tuple(self.kinds))


def q_network(actor) -> torch.nn.Module:
    """The plain ``nn.Module`` (observation -> action values) inside a TorchRL ``QValueActor``."""
    for module in actor.modules():
        if isinstance(module, TensorDictModule) and list(module.out_keys) == ["action_value"]:
            return module.module
    raise ValueError(f"q_network: {type(actor).__name__} holds no module writing 'action_value'")


def _mlp_numpy(seq: torch.nn.Module):
    """The layers of a ``Linear`` / ``ReLU`` sequence as numpy ``(W^T, b)`` pairs and ``"relu"`` marks, or None."""
    layers = []
    for m in seq.children() if isinstance(seq, torch.nn.Sequential) else [None]:
        if isinstance(m, torch.nn.Linear):
            layers.append((m.weight.detach().cpu().numpy().T.copy(), m.bias.detach().cpu().numpy().copy()))
        elif isinstance(m, torch.nn.ReLU):
            layers.append("relu")
        else:
            return None
    return layers


def _run(layers, x: np.ndarray) -> np.ndarray:
    for layer in layers:
        x = np.maximum(x, 0.0) if isinstance(layer, str) else x @ layer[0] + layer[1]
    return x


def numpy_q(net: torch.nn.Module):
    """A numpy copy of ``net`` (an MLP of Linear / ReLU layers, or :class:`~tracking_rl.agents.networks.DuelingQNet`)
    as a function ``obs [n, OBS_DIM] float32 -> Q [n, A]``; ``None`` for any other architecture. The weights are
    copied now. At these sizes (a few rows, 128 units) numpy's call overhead is a fraction of torch's."""
    if isinstance(net, DuelingQNet):
        parts = [_mlp_numpy(m) for m in (net.trunk, net.value, net.advantage)]
        if any(p is None for p in parts):
            return None
        trunk, value, adv = parts

        def dueling(x):  # eq. (5)/(6), as agents.networks.dueling_q
            h = _run(trunk, x)
            a = _run(adv, h)
            return _run(value, h) + a - a.mean(-1, keepdims=True)

        return dueling
    layers = _mlp_numpy(net)
    return None if layers is None else (lambda x: _run(layers, x))


def encode_numpy(kind: str, features: np.ndarray) -> np.ndarray:
    """``[n, OBS_DIM]`` float32: the feature rows ``[n, NUM_FEATURES]`` with :data:`LOG_COLUMNS` as
    ``log(1 + max(x, 0))``, the association stage divided by 3, then the one-hot of ``kind`` (order
    :data:`DECISION_KINDS`)."""
    if kind not in DECISION_KINDS:
        raise ValueError(f"encode: unknown decision kind {kind!r}, expected one of {DECISION_KINDS}")
    x = np.asarray(features, np.float32)
    if x.ndim != 2 or x.shape[1] != F.NUM_FEATURES:
        raise ValueError(f"encode: features have shape {tuple(x.shape)}, expected [n, {F.NUM_FEATURES}]")
    out = np.zeros((x.shape[0], OBS_DIM), np.float32)
    out[:, :F.NUM_FEATURES] = x
    cols = list(LOG_COLUMNS)
    out[:, cols] = np.log1p(np.maximum(x[:, cols], 0))
    out[:, F.STAGE] = x[:, F.STAGE] / 3.0
    out[:, F.NUM_FEATURES + DECISION_KINDS.index(kind)] = 1.0
    return out


class QPolicy:
    """Tracker policy from a Q network ``net: [n, OBS_DIM] -> [n, 2]`` (actions of :mod:`tracking_rl.tracking.policy`).

    ``fusion=None``: greedy, ``argmax_a Q``. Otherwise, for ``fusion.kinds``, accept iff
    ``alpha C + (1 - alpha) Q_i > threshold`` with ``Q_i`` = :func:`tracking_confidence` of the accept action.
    ``tracker_config``: the association the tracker runs for this policy (see ``TrackerConfig``).
    The network runs as a numpy copy of its weights taken here (:func:`numpy_q`; torch for other architectures),
    so build the policy again after further training.
    """

    def __init__(self, net: torch.nn.Module, fusion: Fusion | None = None, tracker_config=None):
        self.net, self.fusion, self.tracker_config = net, fusion, tracker_config
        self._numpy = numpy_q(net)

    def q_values(self, kind: str, features: np.ndarray) -> np.ndarray:
        """``[n, 2]`` action values of the decision rows ``[n, NUM_FEATURES]``."""
        if self._numpy is not None:
            return self._numpy(encode_numpy(kind, features))
        with torch.inference_mode():
            return self.net(encode(kind, features)).cpu().numpy()

    def decide(self, kind: str, features: np.ndarray) -> np.ndarray:
        """int64 ``[n]`` actions: greedy, or Algorithm 2 for the fusion's kinds."""
        q = self.q_values(kind, features)
        if self.fusion is None or kind not in self.fusion.kinds:
            return q.argmax(1)
        c = features[:, F.DET_SCORE]
        keep = accept(fusion_score(c, tracking_confidence(q, ACCEPT[kind]), self.fusion.alpha), self.fusion.threshold)
        return np.where(keep, ACCEPT[kind], DISCARD[kind]).astype(np.int64)

    def explain(self, kind: str, features: np.ndarray) -> dict[str, np.ndarray]:
        """What :meth:`decide` weighs for the rows ``[n, NUM_FEATURES]`` (recomputed, the same numbers; for the
        videos): ``q`` ``[n, 2]``, ``q_ratio`` ``[n]`` (:func:`tracking_confidence` of the accept action) and,
        for the fusion's kinds, ``fusion`` ``[n]`` (``F_i``, eq. 11)."""
        q = self.q_values(kind, features)
        out = {"q": q, "q_ratio": tracking_confidence(q, ACCEPT[kind])}
        if self.fusion is not None and kind in self.fusion.kinds:
            out["fusion"] = fusion_score(features[:, F.DET_SCORE], out["q_ratio"], self.fusion.alpha)
        return out
