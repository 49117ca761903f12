"""Rewards of the life-cycle decisions, from the per-frame ground-truth matching (IoU >= 0.5).

Every detection of a frame gets a label: the id of the ground-truth target it matches (an optimal one-to-one
assignment at IoU >= ``iou_threshold``, :func:`label_detections`) or -1, a false positive. Every track
carries the label of the detection it started on or was last updated with (-1: none, a track born on a
false positive). Each decision then has one right action, and a wrong one costs the penalty named for
its error (:class:`RewardConfig`):

===================  =============================================  ===========  ==========================
kind                 case                                           right        penalty of the wrong action
===================  =============================================  ===========  ==========================
matched              detection is a false positive                  IGNORE       ``false_update``
                     detection of another target than the track's   IGNORE       ``id_switch``
                     detection of the track's target (or the        UPDATE       ``missed_update``
                     track has no target yet)
unmatched track      the track's target is in the ground truth of   COAST        ``premature_termination``
                     this or one of the next ``horizon`` frames,
                     and, if on this frame, the predicted box
                     overlaps its box by IoU >= ``coast_iou``
                     otherwise (gone, drifted off, or a track       TERMINATE    ``dead_coast``
                     without target)
unmatched detection  a false positive, or a target a track was      REJECT       ``false_birth``
                     updated with on this frame (a duplicate)
                     a target no track took on this frame           START        ``missed_birth``
===================  =============================================  ===========  ==========================

A right decision earns ``correct``. The rewards are known when the decision is made (the ground truth of
the coming ``horizon`` frames is privileged information of the training signal only, never a feature).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
from scipy.optimize import linear_sum_assignment

from tracking_rl.core.schema import MOTReward

from tracking_rl.tracking.association import box_iou
from tracking_rl.tracking.policy import (
    MATCHED,
    UNMATCHED_DETECTION,
    UNMATCHED_TRACK,
    MatchedAction,
    UnmatchedDetectionAction,
    UnmatchedTrackAction,
)


@dataclass
class RewardConfig(MOTReward):
    """Reward of a right decision and the penalty of each error (``task.reward.<name>``): the schema's
    :class:`~tracking_rl.core.schema.MOTReward` (its fields and defaults), checked."""

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
                raise ValueError(f"task.reward.{f.name}: expected a finite number, got {value!r}")
        if int(self.horizon) != self.horizon or self.horizon < 0:
            raise ValueError(f"task.reward.horizon: expected an integer >= 0 (frames), got {self.horizon!r}")
        if not 0.0 < self.iou_threshold <= 1.0:
            raise ValueError(f"task.reward.iou_threshold: expected a number in (0, 1], got {self.iou_threshold!r}")
        if not 0.0 <= self.coast_iou <= 1.0:
            raise ValueError(f"task.reward.coast_iou: expected a number in [0, 1], got {self.coast_iou!r}")


def label_detections(det_xyxy: np.ndarray, gt_xyxy: np.ndarray, gt_ids: np.ndarray,
                     iou_threshold: float = 0.5) -> np.ndarray:
    """``[N]`` int64: the id of the ground-truth box each detection is assigned to (optimal one-to-one
    assignment maximising IoU among pairs with IoU >= ``iou_threshold``), -1 for a false positive."""
    det_xyxy = np.asarray(det_xyxy, np.float64).reshape(-1, 4)
    labels = np.full(det_xyxy.shape[0], -1, np.int64)
    if not len(labels) or not len(gt_ids):
        return labels
    iou = box_iou(det_xyxy, np.asarray(gt_xyxy, np.float64).reshape(-1, 4))
    rows, cols = linear_sum_assignment(np.where(iou >= iou_threshold, -iou, 0.0))
    ok = iou[rows, cols] >= iou_threshold
    labels[rows[ok]] = np.asarray(gt_ids, np.int64)[cols[ok]]
    return labels


def matched_rewards(actions: np.ndarray, det_label: np.ndarray, track_label: np.ndarray,
                    cfg: RewardConfig) -> np.ndarray:
    """Rewards of ``matched`` decisions (see the module table)."""
    fp = det_label < 0
    switch = ~fp & (track_label >= 0) & (track_label != det_label)
    right_is_ignore = fp | switch
    update = actions == MatchedAction.UPDATE
    wrong = np.where(fp, cfg.false_update, np.where(switch, cfg.id_switch, cfg.missed_update))
    return np.where(update != right_is_ignore, cfg.correct, wrong)


def unmatched_track_rewards(actions: np.ndarray, alive: np.ndarray, cfg: RewardConfig) -> np.ndarray:
    """Rewards of ``unmatched_track`` decisions; ``alive``: the track's target is in the ground truth of
    this frame or of one of the next ``cfg.horizon`` frames."""
    coast = actions == UnmatchedTrackAction.COAST
    return np.where(coast == alive, cfg.correct, np.where(alive, cfg.premature_termination, cfg.dead_coast))


def unmatched_detection_rewards(actions: np.ndarray, det_label: np.ndarray, covered: np.ndarray,
                                cfg: RewardConfig) -> np.ndarray:
    """Rewards of ``unmatched_detection`` decisions; ``covered``: the detection's target was taken by a
    track updated on this frame."""
    right_is_reject = (det_label < 0) | covered
    start = actions == UnmatchedDetectionAction.START
    return np.where(start != right_is_reject, cfg.correct, np.where(right_is_reject, cfg.false_birth,
                                                                    cfg.missed_birth))


def next_presence(gt_frame: np.ndarray, gt_id: np.ndarray, num_frames: int) -> dict[int, np.ndarray]:
    """For each ground-truth id, the sorted (1-based) frames it appears in."""
    out: dict[int, np.ndarray] = {}
    order = np.lexsort((gt_frame, gt_id))
    ids, starts = np.unique(gt_id[order], return_index=True)
    for i, (g, s) in enumerate(zip(ids, starts)):
        end = starts[i + 1] if i + 1 < len(starts) else len(order)
        out[int(g)] = gt_frame[order[s:end]]
    return out


class RewardBook:
    """The bookkeeping one sequence needs to reward decisions: detection labels per frame, the label each
    track carries, and which targets appear in the coming frames.

    ``begin_frame(frame, det_xyxy)`` labels the frame's detections; ``rewards(kind, track_id, det_index,
    actions, track_box)`` rewards a batch of decisions of that frame (call the kinds in the tracker's order:
    matched first; ``track_box`` the predicted boxes, needed by unmatched tracks when ``coast_iou > 0``);
    ``end_frame(record)`` takes the tracker's :class:`DecisionRecord` and updates the track labels. Everything
    is numpy, as the tracker's records are (``track_id``, ``det_index``, ``actions``: anything ``np.asarray``
    turns into integers).
    """

    def __init__(self, gt, num_frames: int, cfg: RewardConfig):
        self.cfg = cfg
        self.frame_of = np.asarray(gt.frame, np.int64)
        self.gt_id = np.asarray(gt.id, np.int64)
        self.gt_xyxy = np.asarray(gt.xyxy, np.float64).reshape(-1, 4)
        order = np.argsort(self.frame_of, kind="stable")
        self.order = order
        self.bounds = np.searchsorted(self.frame_of[order], np.arange(1, num_frames + 2))
        self.frames_of_id = next_presence(self.frame_of, self.gt_id, num_frames)
        self.track_label: dict[int, int] = {}
        self.frame = 0
        self.det_label = np.zeros(0, np.int64)
        self.covered: set[int] = set()
        self.frame_box: dict[int, np.ndarray] = {}

    def begin_frame(self, frame: int, det_xyxy: np.ndarray) -> np.ndarray:
        self.frame = int(frame)
        rows = self.order[self.bounds[frame - 1]:self.bounds[frame]]
        self.frame_box = dict(zip(self.gt_id[rows].tolist(), self.gt_xyxy[rows]))
        self.det_label = label_detections(det_xyxy, self.gt_xyxy[rows], self.gt_id[rows], self.cfg.iou_threshold)
        self.covered = set()
        return self.det_label

    def _labels(self, track_id: np.ndarray) -> np.ndarray:
        return np.array([self.track_label.get(int(t), -1) for t in track_id], np.int64)

    def alive(self, label: int) -> bool:
        frames = self.frames_of_id.get(int(label))
        if frames is None:
            return False
        k = np.searchsorted(frames, self.frame)
        return bool(k < len(frames) and frames[k] <= self.frame + self.cfg.horizon)

    def coast_right(self, label: int, box) -> bool:
        """COAST is right: the target is alive and, if on this frame, within ``coast_iou`` of the prediction."""
        if label < 0 or not self.alive(label):
            return False
        here = self.frame_box.get(int(label))
        if here is None or self.cfg.coast_iou <= 0:
            return True
        if box is None:
            raise ValueError("RewardBook.rewards: unmatched tracks need their predicted boxes when coast_iou > 0")
        return bool(box_iou(np.asarray(box, np.float64)[None], here[None])[0, 0] >= self.cfg.coast_iou)

    def rewards(self, kind: str, track_id, det_index, actions, track_box=None) -> np.ndarray:
        actions = np.asarray(actions, np.int64)
        track_id, det_index = np.asarray(track_id, np.int64), np.asarray(det_index, np.int64)
        if kind == MATCHED:
            det = self.det_label[det_index]
            out = matched_rewards(actions, det, self._labels(track_id), self.cfg)
            self.covered |= {int(g) for g in det[(actions == MatchedAction.UPDATE) & (det >= 0)]}
            return out
        if kind == UNMATCHED_TRACK:
            boxes = [None] * len(track_id) if track_box is None else track_box
            alive = np.array([self.coast_right(g, b) for g, b in zip(self._labels(track_id), boxes)], bool)
            return unmatched_track_rewards(actions, alive, self.cfg)
        if kind == UNMATCHED_DETECTION:
            det = self.det_label[det_index]
            covered = np.array([int(g) in self.covered for g in det], bool)
            return unmatched_detection_rewards(actions, det, covered, self.cfg)
        raise ValueError(f"RewardBook.rewards: unknown decision kind {kind!r}")

    def end_frame(self, record) -> None:
        """Carry labels: an UPDATE with a labelled detection relabels its track; a START labels the new track."""
        m = record.matched
        update = m.actions == MatchedAction.UPDATE
        for t, d in zip(m.track_id[update], m.det_index[update]):
            if self.det_label[d] >= 0:
                self.track_label[int(t)] = int(self.det_label[d])
        u = record.unmatched_detection
        start = u.actions == UnmatchedDetectionAction.START
        for t, d in zip(u.track_id[start], u.det_index[start]):
            self.track_label[int(t)] = int(self.det_label[d])
