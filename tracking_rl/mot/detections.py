"""A noisy oracle detector: detections drawn from a sequence's ground truth, with the errors real detectors make.

For each ground-truth row (a target in a frame) with visible fraction ``v`` (``Tracks.visibility``; a missing
visibility, -1, counts as 1):

* **detected** with probability ``p(v) = p_detect ** (1 / v)`` if ``v >= min_visible``, else never: the miss
  hazard ``-log p`` grows as ``1 / v`` as the target hides (``p_detect = 0.9``: 0.9 at ``v = 1``, 0.81 at 0.5, 0.70
  at 0.3), and ``p_detect = 1`` detects every target at ``v >= min_visible``;
* **box**: the amodal ground-truth box (it may reach outside the image) with independent ``N(0, jitter * w)`` noise
  on ``x1, x2`` and ``N(0, jitter * h)`` on ``y1, y2`` (a box keeps a width and height of at least 1 px);
* **score**: ``clip(score_base + score_slope * v + N(0, score_std), 0, 1)`` (defaults ``0.45 + 0.5 v``), so
  partly hidden targets get low confidences as real detectors give them;
* **duplicate**: with probability ``p_duplicate`` a detected target also gets a second box, the first shifted by
  ``N(0, duplicate_shift)`` box sizes along x and y, scored ``score * U(0.5, 1)``.

False alarms:

* **false positives**: ``Poisson(fp_rate)`` per frame, centre uniform in the image, size ``fp_size_px`` (default: the
  sequence's median ground-truth box) times ``U(1 - fp_size_jitter, 1 + fp_size_jitter)`` per side, score
  ``Beta(*fp_score_beta)`` (default ``Beta(2, 5)``: mean 0.29, about 11% above 0.5, a tail that overlaps the true
  detections);
* **clutter**: ``clutter.count`` static background spots per sequence (centre uniform in the image, size as the
  false positives) that the detector keeps firing on, each with probability ``clutter.rate`` per frame, box
  jittered as a true detection, score ``clip(clutter.score + N(0, score_std), 0, 1)``.

Miss bursts (``burst``: the scene's ``scene.mot.burst``, :class:`BurstConfig`; off when ``miss_rate = 0``): real
detectors miss the same target for many frames in a row. Each target (track id) of a sequence has a two-state
Gilbert-Elliott chain, good / bad, over its frames; in the bad state the target is missed, in the good state the
rule ``p(v)`` above applies. Per frame::

    P(bad -> good) = r = 1 / mean_length,        P(good -> bad) = p = miss_rate * r / (1 - miss_rate).

*Derivation.* A bad run ends on each frame with probability ``r``, so its length ``L`` is geometric,
``P(L = l) = (1 - r)^(l - 1) r``, of mean ``1 / r``: ``r = 1 / mean_length``. The stationary law
``(pi_good, pi_bad)`` balances the flows between the two states, ``pi_good p = pi_bad r``; asking
``pi_bad = miss_rate`` (so ``pi_good = 1 - miss_rate``) gives ``p = miss_rate r / (1 - miss_rate)``. ``p`` is a
probability only when ``p <= 1``, i.e. ``mean_length >= miss_rate / (1 - miss_rate)`` (checked: ``miss_rate = 0.9``
needs bursts of 9 frames or more). A chain's first state is drawn from the stationary law (bad with probability
``miss_rate``), so every frame is bad with probability ``miss_rate``, the state's lag-``k`` correlation is
``lambda^k`` with ``lambda = 1 - p - r``, and a fully visible target is missed with probability
``1 - (1 - miss_rate) p_detect``.

*Frames without the target.* A target's chain runs from its first ground-truth row to its last and advances once
per frame of the sequence in between, also over frames where the target has no row (it left the view and came
back: a data set's id; the simulator never reuses one). The bad state stands for a condition of the target in the
world (its aspect, its background, its blur), which goes on in time whether or not it is in view: after a gap of
``g`` frames its state is the ``g``-step chain's, correlated with the state before the gap for short gaps and
stationary again for long ones (``lambda^g -> 0``), whereas a chain that advanced only on present frames would
resume after any gap as if one frame had passed. Frames before the first row or after the last are not drawn: the chain
being stationary, starting it at the first row is the same law as running it from frame 1.

*Vectorised* (:func:`chain_states`): one uniform ``u`` per chain frame (at the first frame its stationary draw,
bad iff ``u < miss_rate``) couples the transitions: the next state is bad iff ``u < p`` (from good) or
``u < 1 - r`` (from bad). With ``lo = min(p, 1 - r)`` and ``hi = max(p, 1 - r)``, ``u < lo`` sets the state bad
whatever it was, ``u >= hi`` sets it good, and ``lo <= u < hi`` keeps it (``p < 1 - r``: runs longer than
independent draws give, the usual case) or flips it (``p > 1 - r``). A frame's state is then the value of the last
setting frame, flipped once per flipping frame since: a running maximum of the setting frames' indices
(``np.maximum.accumulate``) and a cumulative sum of the flips, over all the sequence's chains at once (concatenated,
each starting with a setting frame).

Randomness: sequence ``k`` of a ``detect(..., seed)`` call uses its own ``numpy.random.Generator`` seeded with
``(seed, k)``; every draw is vectorised over the sequence's rows and frames (no per-detection loop). The bursts'
uniforms are the generator's last draws, so every other draw (hits, boxes, scores, duplicates, false positives,
clutter) is the same with the bursts on or off: turning them on only removes true detections (and their
duplicates); off (``miss_rate = 0``) nothing is drawn and the detections are exactly those without bursts.
"""
from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from envs.config import ConfigError, as_container, build_dataclass, requirement
from tracking_rl.core import schema as S
from tracking_rl.data.table import MISSING
from tracking_rl.data.tracks import Tracks
from tracking_rl.data.sequence import Sequence

PREFIX = "task.detector"
#: where the miss bursts are set: the scene's (a scene option cannot set task.detector, whose schema composes after it)
BURST_PREFIX = "scene.mot.burst"
#: the shortest mean bad run: a bad spell lasts at least one frame
MIN_MEAN_LENGTH = 1.0
#: the rounding allowed in ``p <= 1`` (``1 - miss_rate`` is inexact: miss_rate 0.9, mean_length 9 gives p = 1 + 2e-16)
P_ROUNDING = 1e-9

#: :attr:`DetectionTruth.kind` codes
TRUE, DUPLICATE, FALSE_POSITIVE, CLUTTER = 0, 1, 2, 3


@dataclass
class ClutterConfig(S.MOTClutter):
    """Persistent false alarms: ``count`` spots per sequence, each firing with probability ``rate`` per frame
    (the schema's ``task.detector.clutter``), at score ``score``."""

    score: float = 0.6


@dataclass
class NoisyDetectorConfig(S.MOTDetector):
    """Parameters of the noisy oracle detector (module docstring for the formulas): the schema's
    ``task.detector`` (its keys and defaults) and the model's constants below."""

    score_base: float = 0.45
    score_slope: float = 0.5
    score_std: float = 0.1
    duplicate_shift: float = 0.2
    fp_score_beta: tuple[float, float] = (2.0, 5.0)
    fp_size_px: tuple[float, float] | None = None
    fp_size_jitter: float = 0.3
    clutter: ClutterConfig = field(default_factory=ClutterConfig)

    @classmethod
    def from_dict(cls, node: Mapping[str, Any] | NoisyDetectorConfig | None = None,
                  prefix: str = PREFIX) -> NoisyDetectorConfig:
        """Build and validate from a (nested) mapping or an OmegaConf node; unknown keys raise ``ConfigError``."""
        if isinstance(node, NoisyDetectorConfig):
            return node.validate(prefix)
        return build_dataclass(cls, as_container(node), prefix, _detector_value).validate(prefix)

    def validate(self, prefix: str = PREFIX) -> NoisyDetectorConfig:
        """Raise ``ConfigError`` naming ``<prefix>.<key>`` and what was expected for any out-of-range value."""
        need = requirement(prefix)

        for key in ("p_detect", "min_visible", "p_duplicate"):
            v = getattr(self, key)
            need(0 <= v <= 1, key, "a probability in [0, 1]", v)
        for key in ("jitter", "score_std", "duplicate_shift", "fp_rate"):
            v = getattr(self, key)
            need(v >= 0, key, "a value >= 0", v)
        need(0 <= self.fp_size_jitter < 1, "fp_size_jitter", "a fraction in [0, 1)", self.fp_size_jitter)
        need(len(self.fp_score_beta) == 2 and all(a > 0 for a in self.fp_score_beta), "fp_score_beta",
             "Beta parameters [a, b] > 0", self.fp_score_beta)
        need(self.fp_size_px is None or (len(self.fp_size_px) == 2 and all(s > 0 for s in self.fp_size_px)),
             "fp_size_px", "null (the median ground-truth size) or a positive [w, h] in pixels", self.fp_size_px)
        c = self.clutter
        need(isinstance(c.count, (int, np.integer)) and not isinstance(c.count, bool) and c.count >= 0,
             "clutter.count", "an integer >= 0", c.count)
        need(0 <= c.rate <= 1, "clutter.rate", "a probability in [0, 1]", c.rate)
        need(0 <= c.score <= 1, "clutter.score", "a confidence in [0, 1]", c.score)
        return self


@dataclass
class BurstConfig(S.MOTBurst):
    """Per-target miss bursts (the schema's ``scene.mot.burst``; the module docstring's *Miss bursts*): a
    target is in the bad state (missed) a stationary share ``miss_rate`` of its frames, in runs of ``mean_length``
    frames on average; ``miss_rate = 0``: off (:attr:`on` false, nothing drawn)."""

    @property
    def on(self) -> bool:
        return self.miss_rate > 0

    @property
    def exit_prob(self) -> float:
        """``r = P(bad -> good) = 1 / mean_length``."""
        return 1.0 / self.mean_length

    @property
    def enter_prob(self) -> float:
        """``p = P(good -> bad) = miss_rate r / (1 - miss_rate)`` (at most 1: :meth:`validate`)."""
        return min(1.0, self._enter_prob())

    def _enter_prob(self) -> float:
        return self.miss_rate * self.exit_prob / (1.0 - self.miss_rate)

    @classmethod
    def from_dict(cls, node: Mapping[str, Any] | S.MOTBurst | None = None, prefix: str = BURST_PREFIX) -> BurstConfig:
        """Build and validate from a mapping, an OmegaConf node or the schema's dataclass; unknown keys raise
        ``ConfigError``."""
        if isinstance(node, S.MOTBurst):
            node = dataclasses.asdict(node)
        return build_dataclass(cls, as_container(node), prefix, _number).validate(prefix)

    def validate(self, prefix: str = BURST_PREFIX) -> BurstConfig:
        """Raise ``ConfigError`` naming ``<prefix>.<key>`` and what was expected: ``miss_rate`` in [0, 1),
        ``mean_length >= 1`` and ``p <= 1``, i.e. ``mean_length >= miss_rate / (1 - miss_rate)``."""
        need = requirement(prefix)
        need(0 <= self.miss_rate < 1, "miss_rate", "a stationary share of bad frames in [0, 1)", self.miss_rate)
        need(self.mean_length >= MIN_MEAN_LENGTH, "mean_length",
             f"a mean bad-run length >= {MIN_MEAN_LENGTH:g} (frames)", self.mean_length)
        p, shortest = self._enter_prob(), self.miss_rate / (1.0 - self.miss_rate)
        need(p <= 1 + P_ROUNDING, "mean_length",
             f"a mean bad-run length >= miss_rate / (1 - miss_rate) = {shortest:.4g} frames with miss_rate="
             f"{self.miss_rate:g} (else P(good -> bad) = miss_rate / ((1 - miss_rate) mean_length) = {p:.4g} > 1)",
             self.mean_length)
        return self


def _number(cls, key: str, value, full: str):
    """A number (not a bool, string or container)."""
    if isinstance(value, (bool, str, list, tuple, Mapping)) or value is None:
        raise ConfigError(f"{full}: expected a number, got {value!r}")
    return value


def _detector_value(cls, key: str, value, full: str):
    """Detector values: ``fp_score_beta`` / ``fp_size_px`` pairs of numbers (or null), numbers elsewhere."""
    if key in ("fp_score_beta", "fp_size_px") and value is not None:
        try:
            return tuple(float(x) for x in value)
        except (TypeError, ValueError) as err:
            raise ConfigError(f"{full}: expected a pair of numbers, got {value!r}") from err
    if isinstance(value, (str, list, tuple, Mapping)):
        raise ConfigError(f"{full}: expected a number, got {value!r}")
    return value


@dataclass(eq=False)
class DetectionTruth:
    """What each detection row of a sequence really is (same order as ``Sequence.detections``): ``gt_id`` the
    ground-truth id it was drawn from (-1 for false positives and clutter), ``kind`` one of :data:`TRUE`,
    :data:`DUPLICATE`, :data:`FALSE_POSITIVE`, :data:`CLUTTER`."""

    gt_id: np.ndarray
    kind: np.ndarray


# --------------------------------------------------------------------------------------------- pieces
def detection_probability(visibility: np.ndarray, p_detect: float, min_visible: float) -> np.ndarray:
    """``p(v) = p_detect ** (1 / v)`` for ``v >= min_visible`` (and ``v > 0``), else 0."""
    ok = (visibility >= min_visible) & (visibility > 0)
    return np.where(ok, float(p_detect) ** (1.0 / np.where(ok, visibility, 1.0)), 0.0)


def jitter_boxes(xyxy: np.ndarray, jitter: float, rng: np.random.Generator) -> np.ndarray:
    """``xyxy [N, 4]`` plus ``N(0, jitter * w)`` on x1, x2 and ``N(0, jitter * h)`` on y1, y2; width and height
    kept >= 1 px."""
    wh = xyxy[:, 2:] - xyxy[:, :2]
    out = xyxy + rng.standard_normal(xyxy.shape) * jitter * np.concatenate([wh, wh], axis=1)
    out[:, 2:] = np.maximum(out[:, 2:], out[:, :2] + 1.0)
    return out


def true_scores(visibility: np.ndarray, cfg: NoisyDetectorConfig, rng: np.random.Generator) -> np.ndarray:
    """``clip(score_base + score_slope * v + N(0, score_std), 0, 1)``."""
    noise = rng.standard_normal(visibility.shape) * cfg.score_std
    return np.clip(cfg.score_base + cfg.score_slope * visibility + noise, 0.0, 1.0)


def random_boxes(n: int, size: np.ndarray, size_jitter: float, width: int, height: int,
                 rng: np.random.Generator) -> np.ndarray:
    """``n`` xyxy boxes with centres uniform in the image and sides ``size * U(1 - j, 1 + j)``."""
    wh = size * (1 + size_jitter * (2 * rng.random((n, 2)) - 1))
    centre = rng.random((n, 2)) * np.array([width, height], dtype=np.float64)
    return np.concatenate([centre - wh / 2, centre + wh / 2], axis=1)


def chain_states(u: np.ndarray, start: np.ndarray, burst: BurstConfig) -> np.ndarray:
    """The bad-state indicator ``[N]`` (bool) of concatenated Gilbert-Elliott chains driven by the uniforms
    ``u [N]`` in [0, 1): ``start [N]`` marks each chain's first frame (``start[0]`` must be true), whose state is
    stationary (bad iff ``u < miss_rate``); at every other frame the state moves good -> bad iff ``u < p`` and
    stays bad iff ``u < 1 - r`` (:attr:`BurstConfig.enter_prob`, :attr:`BurstConfig.exit_prob`). Computed without
    a loop through the coupling of the module docstring: the last frame that sets the state (``u < lo``: bad,
    ``u >= hi``: good, or a chain start) and, where ``p > 1 - r``, the parity of the flips since."""
    u = np.asarray(u, dtype=np.float64)
    start = np.asarray(start, dtype=bool)
    if len(u) == 0:
        return np.zeros(0, dtype=bool)
    if not start[0]:
        raise ValueError("chain_states: start[0] must be true (the first frame starts a chain)")
    to_bad, stay_bad = burst.enter_prob, 1.0 - burst.exit_prob
    lo, hi = min(to_bad, stay_bad), max(to_bad, stay_bad)
    sets = start | (u < lo) | (u >= hi)
    value = np.where(start, u < burst.miss_rate, u < lo)
    last = np.maximum.accumulate(np.where(sets, np.arange(len(u)), 0))
    state = value[last]
    if to_bad > stay_bad:  # lo <= u < hi flips the state
        flips = np.cumsum(~sets)
        state = state ^ ((flips - flips[last]) % 2).astype(bool)
    return state


def burst_states(frame: np.ndarray, ids: np.ndarray, burst: BurstConfig, rng: np.random.Generator) -> np.ndarray:
    """The bad-state indicator ``[N]`` of ground-truth rows ``(frame [N], ids [N])``: one chain per id over the
    frames from its first row to its last (absent frames included, module docstring), ``sum(last - first + 1)``
    uniforms drawn from ``rng`` at once, ids in sorted order."""
    frame = np.asarray(frame, dtype=np.int64)
    ids = np.asarray(ids, dtype=np.int64)
    if len(ids) == 0:
        return np.zeros(0, dtype=bool)
    uid, inv = np.unique(ids, return_inverse=True)
    first = np.full(len(uid), np.iinfo(np.int64).max)
    last = np.full(len(uid), np.iinfo(np.int64).min)
    np.minimum.at(first, inv, frame)
    np.maximum.at(last, inv, frame)
    span = last - first + 1
    offset = np.cumsum(span) - span
    start = np.zeros(int(span.sum()), dtype=bool)
    start[offset] = True
    states = chain_states(rng.random(len(start)), start, burst)
    return states[offset[inv] + frame - first[inv]]


def _xywh(xyxy: np.ndarray) -> np.ndarray:
    return np.concatenate([xyxy[:, :2], xyxy[:, 2:] - xyxy[:, :2]], axis=1)


def detect_sequence(seq: Sequence, cfg: NoisyDetectorConfig, rng: np.random.Generator,
                    burst: BurstConfig | None = None) -> tuple[Sequence, DetectionTruth]:
    """One sequence's detections (see the module docstring), rows ordered by frame; returns a new
    :class:`Sequence` (the input is not modified) and the :class:`DetectionTruth` of its rows. ``burst`` (``None``
    or off: none) removes the true detections of targets in their bad state, and their duplicates, with the
    generator's last draws."""
    gt = seq.gt
    F = seq.num_frames
    vis = np.where(gt.visibility < 0, 1.0, gt.visibility)
    gt_xyxy = gt.xyxy
    # true detections
    hit = rng.random(len(gt)) < detection_probability(vis, cfg.p_detect, cfg.min_visible)
    t_xyxy = jitter_boxes(gt_xyxy[hit], cfg.jitter, rng)
    t_score = true_scores(vis[hit], cfg, rng)
    t_frame, t_id = gt.frame[hit], gt.id[hit]
    # duplicates of the true detections
    dup = rng.random(len(t_frame)) < cfg.p_duplicate
    d_wh = t_xyxy[dup, 2:] - t_xyxy[dup, :2]
    shift = rng.standard_normal((int(dup.sum()), 2)) * cfg.duplicate_shift * d_wh
    d_xyxy = t_xyxy[dup] + np.concatenate([shift, shift], axis=1)
    d_score = t_score[dup] * rng.uniform(0.5, 1.0, int(dup.sum()))
    # false positives
    size = np.asarray(cfg.fp_size_px, dtype=np.float64) if cfg.fp_size_px is not None else (
        np.median(gt.xywh[:, 2:], axis=0) if len(gt) else np.array([100.0, 100.0]))
    counts = rng.poisson(cfg.fp_rate, F)
    f_frame = np.repeat(np.arange(1, F + 1), counts)
    f_xyxy = random_boxes(len(f_frame), size, cfg.fp_size_jitter, seq.width, seq.height, rng)
    f_score = rng.beta(*cfg.fp_score_beta, len(f_frame))
    # clutter: static spots firing with probability clutter.rate per frame
    spots = random_boxes(cfg.clutter.count, size, cfg.fp_size_jitter, seq.width, seq.height, rng)
    fires = rng.random((F, cfg.clutter.count)) < cfg.clutter.rate  # [F, count]
    c_frame_idx, c_spot = np.nonzero(fires)
    c_xyxy = jitter_boxes(spots[c_spot], cfg.jitter, rng)
    c_score = np.clip(cfg.clutter.score + rng.standard_normal(len(c_spot)) * cfg.score_std, 0.0, 1.0)
    # miss bursts: the last draws, so that every draw above is the same with the bursts on or off
    if burst is not None and burst.on:
        kept = ~burst_states(gt.frame, gt.id, burst, rng)[hit]
        d_xyxy, d_score = d_xyxy[kept[dup]], d_score[kept[dup]]
        t_xyxy, t_score, t_frame, t_id, dup = t_xyxy[kept], t_score[kept], t_frame[kept], t_id[kept], dup[kept]

    frame = np.concatenate([t_frame, t_frame[dup], f_frame, c_frame_idx + 1]).astype(np.int64)
    xyxy = np.concatenate([t_xyxy, d_xyxy, f_xyxy, c_xyxy]).reshape(-1, 4)
    score = np.concatenate([t_score, d_score, f_score, c_score])
    gt_id = np.concatenate([t_id, t_id[dup], np.full(len(f_frame) + len(c_spot), MISSING)]).astype(np.int64)
    kind = np.concatenate([np.full(len(t_frame), TRUE), np.full(int(dup.sum()), DUPLICATE),
                           np.full(len(f_frame), FALSE_POSITIVE), np.full(len(c_spot), CLUTTER)]).astype(np.int8)
    order = np.argsort(frame, kind="stable")
    dets = Tracks(frame=frame[order], id=np.full(len(frame), MISSING), xywh=_xywh(xyxy[order]), score=score[order])
    return dataclasses.replace(seq, detections=dets), DetectionTruth(gt_id=gt_id[order], kind=kind[order])


def detect_with_truth(sequences: list[Sequence], cfg: NoisyDetectorConfig | Mapping | None = None,
                      seed: int = 0, burst: BurstConfig | Mapping | None = None,
                      ) -> tuple[list[Sequence], list[DetectionTruth]]:
    """:func:`detect` and, per sequence, the :class:`DetectionTruth` of its detection rows."""
    cfg = NoisyDetectorConfig.from_dict(cfg)
    burst = BurstConfig.from_dict(burst)
    out = [detect_sequence(seq, cfg, np.random.default_rng([int(seed) & 0xFFFFFFFF, k]), burst)
           for k, seq in enumerate(sequences)]
    return [s for s, _ in out], [t for _, t in out]


def detect(sequences: list[Sequence], cfg: NoisyDetectorConfig | Mapping | None = None,
           seed: int = 0, burst: BurstConfig | Mapping | None = None) -> list[Sequence]:
    """Copies of ``sequences`` with ``detections`` drawn from their ground truth (``frame``, ``xywh``, ``score``,
    ``id`` = -1); ``cfg`` the detector (``task.detector``), ``burst`` its miss bursts (``scene.mot.burst``; ``None``:
    the schema's, off). Sequence ``k`` uses a generator seeded with ``(seed, k)``: it depends only on its own ground
    truth, ``cfg``, ``burst``, ``seed`` and ``k``."""
    return detect_with_truth(sequences, cfg, seed, burst)[0]
