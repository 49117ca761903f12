"""Run a tracker over a sequence and collect MOTChallenge-style results as :class:`Tracks`."""

from __future__ import annotations

from collections.abc import Iterable, Mapping

import numpy as np

from tracking_rl.data.tracks import Tracks, detections_from_tracks
from tracking_rl.tracking.boxes import xyxy_to_xywh


def _unpack(item, k: int):
    if isinstance(item, Mapping):
        missing = {"boxes", "scores"} - set(item)
        if missing:
            raise ValueError(f"run_tracker: frame {k + 1} lacks the key(s) {sorted(missing)} "
                             "(expected 'boxes' (xyxy), 'scores', optional 'masks')")
        return item["boxes"], item["scores"], item.get("masks")
    if isinstance(item, (tuple, list)) and len(item) in (2, 3):
        return item[0], item[1], item[2] if len(item) == 3 else None
    raise ValueError(f"run_tracker: frame {k + 1} is {type(item).__name__}; expected (boxes_xyxy, scores"
                     "[, masks]) or a mapping with 'boxes', 'scores'[, 'masks']")


def run_tracker(tracker, detections_per_frame: Iterable, *, reset: bool = True,
                records: list | None = None) -> Tracks:
    """Feed ``detections_per_frame`` (item ``k`` = frame ``k + 1``: ``(boxes_xyxy [N, 4], scores [N][,
    masks])`` or ``{"boxes", "scores"[, "masks"]}``) to ``tracker.step`` and return its output rows.

    Result: a :class:`Tracks` with 1-based ``frame`` (the tracker's frame counter; the tracker is reset
    first unless ``reset=False``), ``id``, ``xywh`` (the output boxes), ``score``; rows by frame, then id.
    ``records``, if given, receives each frame's :class:`~tracking_rl.tracking.tracker.DecisionRecord`.
    """
    if reset:
        tracker.reset()
    results = []
    for k, item in enumerate(detections_per_frame):
        results.append(tracker.step(*_unpack(item, k)))
        if records is not None:
            records.append(results[-1].record)
    return tracks_from_results(results)


def tracks_from_results(results) -> Tracks:
    """The output rows of a sequence of :class:`~tracking_rl.tracking.tracker.FrameResult` as :class:`Tracks`
    (1-based ``frame``, ``id``, ``xywh``, ``score``)."""
    frames, ids, boxes, scores = [], [], [], []
    for res in results:
        frames.append(np.full(len(res), res.frame, np.int64))
        ids.append(res.ids)
        boxes.append(xyxy_to_xywh(res.boxes))
        scores.append(res.scores)
    if not frames:
        return Tracks.empty()
    return Tracks(frame=np.concatenate(frames), id=np.concatenate(ids), xywh=np.concatenate(boxes).reshape(-1, 4),
                  score=np.concatenate(scores))
