"""Standard MOT metrics through TrackEval's own metric classes: HOTA, CLEAR MOT, Identity.

Definitions (computed by ``trackeval.metrics``, not re-implemented here):

* **CLEAR MOT** (Bernardin & Stiefelhagen, "Evaluating multiple object tracking performance: the CLEAR MOT
  metrics", EURASIP JIVP 2008): per frame a one-to-one matching at IoU >= 0.5 that keeps the previous frame's
  pairs where possible; ``MOTA = 1 - (FN + FP + IDSW) / num_gt_dets``, ``MOTP`` = mean IoU of the matches
  (TrackEval's convention, a similarity; py-motmetrics reports the mean distance ``1 - IoU``), MT / PT / ML
  (tracked > 80 %, >= 20 %, < 20 % of a target's frames), Frag.
* **Identity** (Ristani et al., "Performance measures and a data set for multi-target, multi-camera tracking",
  ECCV workshops 2016): one global one-to-one id assignment maximising IDTP; ``IDF1 = 2 IDTP / (2 IDTP + IDFP +
  IDFN)``, ``IDP``, ``IDR``.
* **HOTA** (Luiten et al., "HOTA: a higher order metric for evaluating multi-object tracking", IJCV 2021): at
  each localisation threshold alpha in 0.05, 0.10, ..., 0.95, ``DetA = TP / (TP + FN + FP)``, ``AssA`` = mean
  over the TPs of the association IoU ``TPA / (TPA + FNA + FPA)`` of their (gt id, tracker id) pair, ``HOTA =
  sqrt(DetA * AssA)``; the reported HOTA, DetA, AssA, LocA, DetRe, DetPr, AssRe, AssPr are means over alpha.

Pipeline: :func:`prepare` (our files' rules -> TrackEval's per-sequence data dict), :func:`evaluate_sequence`
(the three metrics -> :class:`Metrics`, flat numbers plus TrackEval's raw result), :func:`combine` (TrackEval's
``combine_sequences``), :func:`evaluate` / :func:`evaluate_tracks` (many sequences in one call) and
:func:`flat_metrics` (an ``eval.json``'s flat numbers).

py-motmetrics 1.4.0 on numpy 2: ``motmetrics.distances.iou_matrix`` (and so ``utils.compare_to_groundtruth``)
fails, it calls ``np.asfarray``, removed in numpy 2.0 (``AttributeError``). ``MOTAccumulator.update`` with a
distance matrix we compute ourselves and ``metrics.create().compute(..., return_dataframe=False)`` do work
(numpy 2.4, pandas 3.1): :func:`motmetrics_summary` uses exactly that path, as an independent cross-check.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np
from scipy.optimize import linear_sum_assignment
from trackeval.datasets._base_dataset import _BaseDataset
from trackeval.metrics import CLEAR, HOTA, Identity

from tracking_rl.data.regions import in_regions
from tracking_rl.data.table import MISSING
from tracking_rl.data.tracks import Tracks

MATCH_IOU = 0.5
"""IoU threshold of a CLEAR / Identity match (TrackEval's default ``THRESHOLD``)."""

_EPS = np.finfo("float").eps
_HOTA_KEYS = ("HOTA", "DetA", "AssA", "LocA", "DetRe", "DetPr", "AssRe", "AssPr")
_CLEAR_KEYS = {"MOTA": "MOTA", "MOTP": "MOTP", "MODA": "MODA", "Recall": "CLR_Re", "Precision": "CLR_Pr",
               "IDSW": "IDSW", "Frag": "Frag", "MT": "MT", "PT": "PT", "ML": "ML",
               "FP": "CLR_FP", "FN": "CLR_FN", "TP": "CLR_TP"}
_IDENTITY_KEYS = ("IDF1", "IDP", "IDR", "IDTP", "IDFP", "IDFN")


def _metric_classes() -> dict[str, Any]:
    config = {"THRESHOLD": MATCH_IOU, "PRINT_CONFIG": False}  # PRINT_CONFIG: no config dump on stdout
    return {"HOTA": HOTA(), "CLEAR": CLEAR(dict(config)), "Identity": Identity(dict(config))}


def box_ious(a_xywh, b_xywh) -> np.ndarray:
    """IoU ``[N, K]`` of boxes ``(left, top, width, height)``: TrackEval's ``_calculate_box_ious`` (0 for
    zero-area boxes)."""
    a = np.asarray(a_xywh, dtype=np.float64).reshape(-1, 4)
    b = np.asarray(b_xywh, dtype=np.float64).reshape(-1, 4)
    return _BaseDataset._calculate_box_ious(a, b, box_format="xywh")


def _matched_pairs(similarity: np.ndarray, threshold: float) -> tuple[np.ndarray, np.ndarray]:
    """Hungarian one-to-one matching keeping pairs with similarity >= threshold (TrackEval's preprocessing)."""
    scores = np.where(similarity < threshold - _EPS, 0.0, similarity)
    rows, cols = linear_sum_assignment(-scores)
    ok = scores[rows, cols] > _EPS
    return rows[ok], cols[ok]


def _by_frame(frame: np.ndarray, num_frames: int) -> list[np.ndarray]:
    order = np.argsort(frame, kind="stable")
    bounds = np.searchsorted(frame[order], np.arange(1, num_frames + 2))
    return [order[bounds[t]:bounds[t + 1]] for t in range(num_frames)]


def _relabel(ids_per_t: list[np.ndarray]) -> tuple[list[np.ndarray], int]:
    unique = np.unique(np.concatenate(ids_per_t)) if ids_per_t else np.zeros(0, np.int64)
    return [np.searchsorted(unique, ids).astype(int) for ids in ids_per_t], len(unique)


def prepare(gt: Tracks, pred: Tracks, *, num_frames: int | None = None, classes: Iterable[int] | None = None,
            ignore_regions: Tracks | None = None, zero_marked_iou: float = 0.5, name: str = "") -> dict:
    """TrackEval's per-sequence data dict (what ``get_preprocessed_seq_data`` hands its metrics) from our rows.

    Keys: ``num_timesteps``, ``num_gt_ids``, ``num_tracker_ids``, ``num_gt_dets``, ``num_tracker_dets`` (ints);
    per timestep ``t = frame - 1``: ``gt_ids``, ``tracker_ids`` (int arrays, ids relabelled to ``0..n-1`` in
    sorted order as TrackEval's datasets do), ``similarity_scores`` (IoU ``[n_gt_t, n_tracker_t]``); ``seq``.

    Rules, in this order:

    1. ``classes`` (if given): predictions of other categories are dropped (category -1, "not given", is kept);
    2. ``ignore_regions`` (if given; ``frame`` and ``xywh`` rows): a prediction with >= 50 % of its area inside
       its frame's regions is dropped (:func:`tracking_rl.data.regions.in_regions`);
    3. per frame, the remaining predictions are matched one-to-one (Hungarian, IoU >= ``zero_marked_iou``) to
       all ground-truth rows of the frame, whatever their class, and those matched to a row with ``score == 0``
       (MOTChallenge consider flag 0) are dropped: TrackEval's MOTChallenge step that drops tracker boxes
       matched to distractors, applied here to every consider-0 row;
    4. ground-truth rows with ``score == 0`` and, if ``classes`` is given, of other categories are removed.

    ``num_frames`` defaults to the last frame of ``gt`` or ``pred`` (0 if both are empty); a row outside
    ``1..num_frames`` or an id twice in one frame (after the rules) is a ``ValueError``.
    """
    if num_frames is None:
        num_frames = int(max(gt.frame.max(initial=0), pred.frame.max(initial=0)))
    for what, rows in (("gt", gt), ("pred", pred)):
        if len(rows) and (rows.frame.min() < 1 or rows.frame.max() > num_frames):
            raise ValueError(f"{name}: {what} has frames outside 1..{num_frames}")
    if classes is not None:
        classes = list(classes)
        pred = pred.select((pred.category == MISSING) | np.isin(pred.category, classes))
    if ignore_regions is not None and len(pred):
        pred = pred.select(~in_regions(pred, ignore_regions))
    keep_gt = gt.score != 0
    if classes is not None:
        keep_gt &= np.isin(gt.category, classes)

    gt_ids, tracker_ids, similarity_scores = [], [], []
    for t, (g, p) in enumerate(zip(_by_frame(gt.frame, num_frames), _by_frame(pred.frame, num_frames))):
        sim = box_ious(gt.xywh[g], pred.xywh[p])
        keep_p = np.ones(len(p), dtype=bool)
        if len(p) and np.any(gt.score[g] == 0):
            rows, cols = _matched_pairs(sim, zero_marked_iou)
            keep_p[cols[gt.score[g][rows] == 0]] = False
        kg = keep_gt[g]
        gt_ids.append(gt.id[g][kg])
        tracker_ids.append(pred.id[p][keep_p])
        similarity_scores.append(sim[kg][:, keep_p])
        for what, ids in (("gt", gt_ids[-1]), ("pred", tracker_ids[-1])):
            if len(np.unique(ids)) != len(ids):
                raise ValueError(f"{name}: {what} has an id more than once in frame {t + 1}")

    gt_ids, num_gt_ids = _relabel(gt_ids)
    tracker_ids, num_tracker_ids = _relabel(tracker_ids)
    return {"num_timesteps": num_frames, "num_gt_ids": num_gt_ids, "num_tracker_ids": num_tracker_ids,
            "num_gt_dets": sum(map(len, gt_ids)), "num_tracker_dets": sum(map(len, tracker_ids)),
            "gt_ids": gt_ids, "tracker_ids": tracker_ids, "similarity_scores": similarity_scores, "seq": name}


class Metrics(dict):
    """Flat ``{metric: float}`` of one sequence (or a combination), with TrackEval's raw per-metric results in
    :attr:`raw` (``{"HOTA": ..., "CLEAR": ..., "Identity": ...}``, what :func:`combine` needs).

    Keys: ``HOTA, DetA, AssA, LocA, DetRe, DetPr, AssRe, AssPr`` (means over alpha), ``HOTA(0), LocA(0)``,
    ``MOTA, MOTP, MODA, Recall, Precision, IDSW, Frag, MT, PT, ML, FP, FN, TP`` (CLEAR), ``IDF1, IDP, IDR,
    IDTP, IDFP, IDFN`` (Identity). Counts are integral floats. Empty inputs follow TrackEval's early returns:
    no predictions or no ground truth give HOTA, DetA, AssA, IDF1, MOTA, MOTP 0 and LocA 1 for that sequence;
    note that a :func:`combine` recomputes MOTA as ``(TP - FP - IDSW) / max(1, TP + FN)``, i.e. ``-FP`` for a
    combination without ground truth.
    """

    def __init__(self, raw: dict[str, dict]):
        hota, clear, identity = raw["HOTA"], raw["CLEAR"], raw["Identity"]
        flat = {key: np.mean(hota[key]) for key in _HOTA_KEYS}
        flat.update({"HOTA(0)": hota["HOTA(0)"], "LocA(0)": hota["LocA(0)"]})
        flat.update({key: clear[field] for key, field in _CLEAR_KEYS.items()})
        flat.update({key: identity[key] for key in _IDENTITY_KEYS})
        super().__init__({key: float(value) for key, value in flat.items()})
        self.raw = raw


def evaluate_sequence(data: dict) -> Metrics:
    """TrackEval's ``HOTA``, ``CLEAR`` and ``Identity`` ``eval_sequence`` on one :func:`prepare` dict."""
    return Metrics({name: metric.eval_sequence(data) for name, metric in _metric_classes().items()})


def combine(results: Mapping[str, Metrics]) -> Metrics:
    """Combine sequences with each metric's ``combine_sequences`` (summed counts, TP-weighted AssA / LocA,
    HOTA recomputed per alpha: not the mean of the per-sequence values)."""
    if not results:
        raise ValueError("no sequences to combine")
    return Metrics({name: metric.combine_sequences({seq: r.raw[name] for seq, r in results.items()})
                    for name, metric in _metric_classes().items()})


def evaluate(sequences) -> dict[str, Any]:
    """Evaluate several sequences: ``{"per_sequence": {name: Metrics}, "combined": Metrics}``.

    ``sequences``: a mapping ``name -> (gt, pred)`` or ``name -> (gt, pred, prepare_kwargs)``, or an iterable
    of ``(name, gt, pred)`` / ``(name, gt, pred, prepare_kwargs)`` (``prepare_kwargs``: keyword arguments of
    :func:`prepare`, e.g. ``num_frames``, ``classes``, ``ignore_regions``).
    """
    items = [(name, *value) for name, value in sequences.items()] if isinstance(sequences, Mapping) else sequences
    per_sequence: dict[str, Metrics] = {}
    for name, gt, pred, *kwargs in items:
        if name in per_sequence:
            raise ValueError(f"sequence {name!r} given twice")
        per_sequence[name] = evaluate_sequence(prepare(gt, pred, name=name, **(kwargs[0] if kwargs else {})))
    return {"per_sequence": per_sequence, "combined": combine(per_sequence)}


def evaluate_tracks(sequences, predictions: Mapping[str, Tracks]) -> dict[str, Any]:
    """:func:`evaluate` for :class:`~tracking_rl.data.sequence.Sequence` objects and the tracker's output
    ``{sequence name: Tracks}`` (one entry per sequence, no others), passing each sequence's ``num_frames``,
    ``classes`` and ``ignore`` regions."""
    sequences = list(sequences)
    names = {seq.name for seq in sequences}
    if names != set(predictions):
        raise ValueError(f"predictions for {sorted(set(predictions))} but sequences {sorted(names)}")
    return evaluate([(seq.name, seq.gt, predictions[seq.name],
                      {"num_frames": seq.num_frames, "classes": seq.classes, "ignore_regions": seq.ignore})
                     for seq in sequences])


def flat_metrics(result: Mapping[str, Any], prefix: str = "") -> dict[str, float]:
    """Flat numbers of an :func:`evaluate` result: the combined metrics as ``<prefix>HOTA`` etc., each
    sequence's as ``<prefix>seq/<name>/HOTA``."""
    flat = {f"{prefix}{key}": value for key, value in result["combined"].items()}
    for name, metrics in result["per_sequence"].items():
        flat.update({f"{prefix}seq/{name}/{key}": value for key, value in metrics.items()})
    return flat


_MOTMETRICS_KEYS = {"MOTA": "mota", "MOTP": "motp", "IDF1": "idf1", "IDP": "idp", "IDR": "idr",
                    "IDSW": "num_switches", "Frag": "num_fragmentations", "MT": "mostly_tracked",
                    "PT": "partially_tracked", "ML": "mostly_lost", "FP": "num_false_positives",
                    "FN": "num_misses", "TP": "num_detections", "Recall": "recall", "Precision": "precision"}


def motmetrics_summary(gt: Tracks, pred: Tracks, **prepare_kwargs) -> dict[str, float]:
    """The same sequence scored by py-motmetrics (``MOTAccumulator`` + ``metrics.create().compute``) on the rows
    :func:`prepare` keeps, distance ``1 - IoU`` and no pairing below IoU 0.5 (its ``iou_matrix(max_iou=0.5)``).

    Keys as in :class:`Metrics` (``MOTA, MOTP, IDF1, IDP, IDR, IDSW, Frag, MT, PT, ML, FP, FN, TP, Recall,
    Precision``), but ``MOTP`` is motmetrics' mean **distance** ``1 - IoU`` over the matches, and a ratio
    with a zero denominator (e.g. an empty sequence) is NaN, motmetrics' convention, where TrackEval gives 0.
    """
    import motmetrics as mm  # lazy: optional extra (motmetrics)

    data = prepare(gt, pred, **prepare_kwargs)
    acc = mm.MOTAccumulator(auto_id=True)
    for g, p, sim in zip(data["gt_ids"], data["tracker_ids"], data["similarity_scores"]):
        acc.update(g, p, np.where(sim >= MATCH_IOU - _EPS, 1.0 - sim, np.nan))
    summary = mm.metrics.create().compute(acc, metrics=list(_MOTMETRICS_KEYS.values()), return_dataframe=False)
    return {key: float(summary[name]) for key, name in _MOTMETRICS_KEYS.items()}


def motmetrics_overall(sequences, predictions: Mapping[str, Tracks]) -> dict[str, float]:
    """py-motmetrics' overall MOTA, MOTP (distance), IDF1 and IDSW over many :class:`Sequence` objects: one
    accumulator over the sequences one after the other, ids kept apart per sequence (so the counts are sums,
    as TrackEval's combination). Keys ``motmetrics/<name>``; an empty dict when motmetrics is not installed."""
    try:
        import motmetrics as mm  # lazy: optional extra (motmetrics)
    except ImportError:
        return {}
    acc = mm.MOTAccumulator(auto_id=True)
    for k, seq in enumerate(sequences):
        data = prepare(seq.gt, predictions[seq.name], num_frames=seq.num_frames, classes=seq.classes,
                       ignore_regions=seq.ignore)
        base = (k + 1) * 10_000_000
        for g, p, sim in zip(data["gt_ids"], data["tracker_ids"], data["similarity_scores"]):
            acc.update(g + base, p + base, np.where(sim >= MATCH_IOU - _EPS, 1.0 - sim, np.nan))
    names = {"MOTA": "mota", "MOTP": "motp", "IDF1": "idf1", "IDSW": "num_switches"}
    summary = mm.metrics.create().compute(acc, metrics=list(names.values()), return_dataframe=False)
    return {f"motmetrics/{key}": float(summary[name]) for key, name in names.items()}
