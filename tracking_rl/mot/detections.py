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

Randomness: sequence ``k`` of a ``detect(..., seed)`` call uses its own ``numpy.random.Generator`` seeded with
``(seed, k)``; every draw is vectorised over the sequence's rows and frames (no per-detection loop).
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


def _xywh(xyxy: np.ndarray) -> np.ndarray:
    return np.concatenate([xyxy[:, :2], xyxy[:, 2:] - xyxy[:, :2]], axis=1)


def detect_sequence(seq: Sequence, cfg: NoisyDetectorConfig,
                    rng: np.random.Generator) -> tuple[Sequence, DetectionTruth]:
    """One sequence's detections (see the module docstring), rows ordered by frame; returns a new
    :class:`Sequence` (the input is not modified) and the :class:`DetectionTruth` of its rows."""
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
                      seed: int = 0) -> tuple[list[Sequence], list[DetectionTruth]]:
    """:func:`detect` and, per sequence, the :class:`DetectionTruth` of its detection rows."""
    cfg = NoisyDetectorConfig.from_dict(cfg)
    out = [detect_sequence(seq, cfg, np.random.default_rng([int(seed) & 0xFFFFFFFF, k]))
           for k, seq in enumerate(sequences)]
    return [s for s, _ in out], [t for _, t in out]


def detect(sequences: list[Sequence], cfg: NoisyDetectorConfig | Mapping | None = None,
           seed: int = 0) -> list[Sequence]:
    """Copies of ``sequences`` with ``detections`` drawn from their ground truth (``frame``, ``xywh``, ``score``,
    ``id`` = -1). Sequence ``k`` uses a generator seeded with ``(seed, k)``: it depends only on its own ground
    truth, ``cfg``, ``seed`` and ``k``."""
    return detect_with_truth(sequences, cfg, seed)[0]
