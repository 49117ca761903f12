"""``Tracker``: a batched multi-object tracker whose life-cycle decisions are delegated to a policy.

Per frame, :meth:`Tracker.step` does (all tracks and detections as tensors, no per-track Python loop):

a. predict every live track with the Kalman model (:mod:`~tracking_rl.tracking.motion`; lost tracks have
   their size velocities zeroed first, as ByteTrack does);
b. associate predicted boxes with detections (:class:`TrackerConfig`: one stage over everything, or
   ByteTrack's three stages) into matched pairs, unmatched tracks and unmatched detections;
c. build one feature row per candidate decision (:mod:`~tracking_rl.tracking.features`);
d. ask ``policy.decide(kind, features)`` for the actions (:mod:`~tracking_rl.tracking.policy`);
e. apply them: UPDATE (Kalman update, hits, confirmation), COAST (TRACKED -> LOST), TERMINATE (drop),
   START (new track, new id), REJECT / IGNORE_DETECTION (detection discarded);
f. return a :class:`FrameResult`: the TRACKED tracks updated on this frame (id, filtered box, score, the
   detection they took) and the frame's :class:`DecisionRecord` (features, actions, ids), from which an RL
   task builds transitions and rewards.

Defined behaviours: ids start at 1 and are never reused, so a target that comes back after its track was
terminated gets a new id; tentative tracks are not reported; a track's output box is the Kalman posterior
(not the raw detection).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from tracking_rl.tracking import features as F
from tracking_rl.tracking.association import box_iou, linear_assignment, mask_iou, paired_mask_iou
from tracking_rl.tracking.boxes import xyxy_to_cxcywh, xyxy_to_xywh
from tracking_rl.tracking.motion import KalmanBoxMotion
from tracking_rl.tracking.policy import (
    MATCHED,
    UNMATCHED_DETECTION,
    UNMATCHED_TRACK,
    MatchedAction,
    UnmatchedDetectionAction,
    UnmatchedTrackAction,
    check_actions,
)
from tracking_rl.tracking.state import TrackState, TrackTable


@dataclass(frozen=True)
class TrackerConfig:
    """How candidate decisions are formed, and the confirmation rule.

    Similarity of a (track, detection) pair: box IoU with the predicted box; with ``mask_weight > 0`` and
    masks on both sides, ``(1 - mask_weight) IoU + mask_weight maskIoU``; with ``fuse_score``, times the
    detection score (ByteTrack's ``fuse_score``; first and tentative stages only). A pair is a candidate only
    if its similarity is at least the stage's minimum (``1 - similarity <= 1 - minimum`` in the assignment).

    * ``two_stage=False``: one optimal assignment of all tracks to all detections, minimum ``match_iou``.
    * ``two_stage=True`` (ByteTrack): (1) TRACKED and LOST tracks against detections with score
      ``>= high_score``, minimum ``match_iou``; (2) the TRACKED tracks left against the detections with
      ``low_score < score < high_score``, plain IoU, minimum ``second_match_iou``; (3) TENTATIVE tracks
      against the high-score detections left, minimum ``tentative_match_iou``. Detections with
      ``score <= low_score`` are never associated (they reach the policy as unmatched detections).

    Confirmation: a TENTATIVE track becomes TRACKED when an update brings ``hits`` to ``min_hits``; new
    tracks start TRACKED when ``min_hits <= 1`` or, with ``activate_first_frame``, on frame 1.
    """

    match_iou: float = 0.3
    two_stage: bool = False
    high_score: float = 0.5
    low_score: float = 0.1
    second_match_iou: float = 0.5
    tentative_match_iou: float = 0.3
    fuse_score: bool = False
    mask_weight: float = 0.0
    min_hits: int = 2
    activate_first_frame: bool = True
    mask_iou_resolution: int = 32

    def __post_init__(self):
        for name in ("match_iou", "high_score", "low_score", "second_match_iou", "tentative_match_iou",
                     "mask_weight"):
            value = getattr(self, name)
            if not 0.0 <= float(value) <= 1.0:
                raise ValueError(f"TrackerConfig.{name}: expected a number in [0, 1], got {value!r}")
        if self.two_stage and not self.low_score < self.high_score:
            raise ValueError(f"TrackerConfig: low_score ({self.low_score}) must be below high_score "
                             f"({self.high_score})")
        if int(self.min_hits) != self.min_hits or self.min_hits < 1:
            raise ValueError(f"TrackerConfig.min_hits: expected an integer >= 1, got {self.min_hits!r}")
        if int(self.mask_iou_resolution) != self.mask_iou_resolution or self.mask_iou_resolution < 1:
            raise ValueError(f"TrackerConfig.mask_iou_resolution: expected an integer >= 1, "
                             f"got {self.mask_iou_resolution!r}")


@dataclass
class Decision:
    """One kind's batch of decisions on one frame (``n`` rows).

    ``features [n, NUM_FEATURES]``, ``actions`` int64 ``[n]``; ``track_id`` int64 ``[n]`` (the track's id;
    for an unmatched detection the id of the track it started, -1 if rejected); ``det_index`` int64 ``[n]``
    (row of the frame's detections, -1 for an unmatched track); ``track_box [n, 4]`` the predicted xyxy box
    (NaN for an unmatched detection).
    """

    kind: str
    features: torch.Tensor
    actions: torch.Tensor
    track_id: torch.Tensor
    det_index: torch.Tensor
    track_box: torch.Tensor

    def __len__(self) -> int:
        return self.actions.shape[0]


@dataclass
class DecisionRecord:
    """All decisions of one (1-based) frame; ``record[kind]`` works too."""

    frame: int
    matched: Decision
    unmatched_track: Decision
    unmatched_detection: Decision

    def __getitem__(self, kind: str) -> Decision:
        if kind not in (MATCHED, UNMATCHED_TRACK, UNMATCHED_DETECTION):
            raise KeyError(kind)
        return getattr(self, kind)


@dataclass
class FrameResult:
    """The output tracks of one frame (``K`` rows, in id order) and its decision record."""

    frame: int
    ids: torch.Tensor
    boxes: torch.Tensor
    scores: torch.Tensor
    det_index: torch.Tensor
    record: DecisionRecord

    @property
    def xywh(self) -> torch.Tensor:
        return xyxy_to_xywh(self.boxes)

    def __len__(self) -> int:
        return self.ids.shape[0]


class Tracker:
    """Multi-object tracker over ``width x height`` images; ``policy`` makes every life-cycle decision.

    ``config`` defaults to ``policy.tracker_config`` when the policy has one, else :class:`TrackerConfig()`.
    """

    def __init__(self, width: float, height: float, policy, config: TrackerConfig | None = None,
                 motion: KalmanBoxMotion | None = None, dtype: torch.dtype = torch.float64,
                 device: str | torch.device = "cpu"):
        if not (float(width) > 0 and float(height) > 0):
            raise ValueError(f"Tracker: image size must be positive, got width={width!r}, height={height!r}")
        if not callable(getattr(policy, "decide", None)):
            raise ValueError(f"Tracker: policy {policy!r} has no decide(kind, features) method")
        self.width, self.height = float(width), float(height)
        self.policy = policy
        self.config = config if config is not None else (getattr(policy, "tracker_config", None)
                                                         or TrackerConfig())
        self.motion = motion if motion is not None else KalmanBoxMotion()
        self.dtype, self.device = dtype, torch.device(device)
        self.reset()

    def reset(self) -> None:
        """Forget every track; the next frame is frame 1 and the next id is 1."""
        self.tracks = TrackTable.empty(self.dtype, self.device)
        self.frame_id = 0
        self.next_id = 1

    @property
    def two_stage(self) -> bool:
        return self.config.two_stage

    # ------------------------------------------------------------------------------------------
    def _check_inputs(self, boxes, scores, masks):
        boxes = torch.as_tensor(boxes, dtype=self.dtype, device=self.device)
        if boxes.numel() == 0:
            boxes = boxes.reshape(0, 4)
        if boxes.ndim != 2 or boxes.shape[1] != 4:
            raise ValueError(f"Tracker.step: boxes_xyxy has shape {tuple(boxes.shape)}, expected [N, 4]")
        n = boxes.shape[0]
        scores = torch.as_tensor(scores, dtype=self.dtype, device=self.device)
        if scores.numel() == 0 and n == 0:
            scores = scores.reshape(0)
        if scores.shape != (n,):
            raise ValueError(f"Tracker.step: scores has shape {tuple(scores.shape)}, expected ({n},)")
        if not torch.isfinite(boxes).all():
            raise ValueError(f"Tracker.step (frame {self.frame_id + 1}): boxes_xyxy holds NaN or inf")
        if not torch.isfinite(scores).all():
            raise ValueError(f"Tracker.step (frame {self.frame_id + 1}): scores hold NaN or inf")
        if ((boxes[:, 2] < boxes[:, 0]) | (boxes[:, 3] < boxes[:, 1])).any():
            raise ValueError(f"Tracker.step (frame {self.frame_id + 1}): a box has x2 < x1 or y2 < y1 "
                             "(expected x1, y1, x2, y2)")
        if masks is not None:
            masks = torch.as_tensor(masks, device=self.device)
            if masks.ndim != 3 or masks.shape[0] != n:
                raise ValueError(f"Tracker.step: masks has shape {tuple(masks.shape)}, expected [{n}, M, M]")
            masks = masks if masks.dtype == torch.bool else masks >= 0.5
        return boxes, scores, masks

    def _decide(self, kind: str, features: torch.Tensor) -> torch.Tensor:
        n = features.shape[0]
        if n == 0:
            return torch.zeros(0, dtype=torch.int64, device=self.device)
        return check_actions(kind, self.policy.decide(kind, features), n, self.device)

    @staticmethod
    def _match(sim: torch.Tensor, rows: torch.Tensor, cols: torch.Tensor, minimum: float):
        """Optimal assignment of track indices ``rows`` to detection indices ``cols`` on ``sim``."""
        if rows.numel() == 0 or cols.numel() == 0:
            empty = rows[:0]
            return empty, cols[:0], rows, cols
        m, ur, uc = linear_assignment(1.0 - sim[rows][:, cols], 1.0 - minimum)
        m, ur, uc = m.to(rows.device), ur.to(rows.device), uc.to(rows.device)
        return rows[m[:, 0]], cols[m[:, 1]], rows[ur], cols[uc]

    def _associate(self, iou, sim_base, scores, state):
        """(track idx, det idx, stage) of the candidate pairs, as int64 tensors."""
        cfg = self.config
        t, n = iou.shape
        fused = sim_base * scores[None, :] if cfg.fuse_score else sim_base
        all_t = torch.arange(t, device=self.device)
        all_d = torch.arange(n, device=self.device)
        if not cfg.two_stage:
            ti, di, _, _ = self._match(fused, all_t, all_d, cfg.match_iou)
            return ti, di, torch.ones_like(ti)
        tentative = state == TrackState.TENTATIVE
        high = scores >= cfg.high_score
        low = (scores > cfg.low_score) & ~high
        t1, d1, ut1, ud1 = self._match(fused, all_t[~tentative], all_d[high], cfg.match_iou)
        t2, d2, _, _ = self._match(sim_base, ut1[state[ut1] == TrackState.TRACKED], all_d[low],
                                   cfg.second_match_iou)
        t3, d3, _, _ = self._match(fused, all_t[tentative], ud1, cfg.tentative_match_iou)
        stage = torch.cat([torch.full_like(t1, 1), torch.full_like(t2, 2), torch.full_like(t3, 3)])
        return torch.cat([t1, t2, t3]), torch.cat([d1, d2, d3]), stage

    def _track_columns(self, idx, unc):
        tr = self.tracks
        st = tr.state[idx]
        return {F.TRACK_AGE: tr.age[idx], F.TIME_SINCE_UPDATE: tr.time_since_update[idx],
                F.HIT_STREAK: tr.hit_streak[idx], F.HITS: tr.hits[idx], F.UNCERTAINTY: unc[idx],
                F.IS_TENTATIVE: st == TrackState.TENTATIVE, F.IS_TRACKED: st == TrackState.TRACKED,
                F.IS_LOST: st == TrackState.LOST}

    # ------------------------------------------------------------------------------------------
    def step(self, boxes_xyxy, scores, masks=None) -> FrameResult:
        """Process one frame's detections (``boxes_xyxy [N, 4]``, ``scores [N]``, optional box-frame
        ``masks [N, M, M]``); see the module docstring."""
        boxes, scores, masks = self._check_inputs(boxes_xyxy, scores, masks)
        self.frame_id += 1
        cfg, W, H, dev, dt = self.config, self.width, self.height, self.device, self.dtype
        n = boxes.shape[0]
        long = dict(dtype=torch.int64, device=dev)

        # (a) predict
        tr = self.tracks
        if len(tr):
            mean, cov = self.motion.predict(tr.mean, tr.cov, freeze_size=tr.state == TrackState.LOST)
            tr = self.tracks = tr.replace(mean=mean, cov=cov, age=tr.age + 1,
                                          time_since_update=tr.time_since_update + 1)
        t = len(tr)
        pred_boxes = self.motion.boxes_xyxy(tr.mean)
        unc = self.motion.uncertainty(tr.mean, tr.cov)

        # (b) association
        iou = box_iou(pred_boxes, boxes)
        have_masks = masks is not None and tr.mask is not None and bool(tr.has_mask.any())
        sim_base = iou
        if have_masks and cfg.mask_weight > 0:
            miou = mask_iou(pred_boxes, tr.mask, boxes, masks, cfg.mask_iou_resolution)
            sim_base = torch.where(tr.has_mask[:, None], (1 - cfg.mask_weight) * iou + cfg.mask_weight * miou,
                                   iou)
        ti, di, stage = self._associate(iou, sim_base, scores, tr.state)
        det_crowd = F.detection_crowding(boxes)

        # (c, d) matched pairs
        cols = self._track_columns(ti, unc)
        cols.update({F.DET_SCORE: scores[di], F.BOX_IOU: iou[ti, di], F.BORDER_DIST: F.border_distance(
            boxes[di], W, H), F.CROWDING: det_crowd[di], F.BOX_SIZE: F.box_size(boxes[di], W, H),
            F.STAGE: stage})
        if have_masks and ti.numel():
            valid = tr.has_mask[ti]
            pm = paired_mask_iou(pred_boxes[ti], tr.mask[ti], boxes[di], masks[di], cfg.mask_iou_resolution)
            cols[F.MASK_IOU] = torch.where(valid, pm, torch.full_like(pm, -1.0))
            cols[F.HAS_MASK] = valid
        feat_m = F.assemble(ti.numel(), cols, dt, dev)
        act_m = self._decide(MATCHED, feat_m)
        accepted = act_m == MatchedAction.UPDATE

        # unmatched tracks (including those whose detection was ignored)
        free_t = torch.ones(t, dtype=torch.bool, device=dev)
        free_t[ti[accepted]] = False
        ut = free_t.nonzero(as_tuple=True)[0]
        cols = self._track_columns(ut, unc)
        cols.update({F.BOX_IOU: iou[ut].amax(1) if n else 0.0,
                     F.BORDER_DIST: F.border_distance(pred_boxes[ut], W, H),
                     F.CROWDING: F.crowding(iou[ut]), F.BOX_SIZE: F.box_size(pred_boxes[ut], W, H)})
        feat_u = F.assemble(ut.numel(), cols, dt, dev)
        act_u = self._decide(UNMATCHED_TRACK, feat_u)

        # unmatched detections (not in any candidate pair)
        free_d = torch.ones(n, dtype=torch.bool, device=dev)
        free_d[di] = False
        ud = free_d.nonzero(as_tuple=True)[0]
        cols = {F.DET_SCORE: scores[ud], F.BOX_IOU: iou[:, ud].amax(0) if t else 0.0,
                F.BORDER_DIST: F.border_distance(boxes[ud], W, H), F.CROWDING: det_crowd[ud],
                F.BOX_SIZE: F.box_size(boxes[ud], W, H)}
        feat_d = F.assemble(ud.numel(), cols, dt, dev)
        act_d = self._decide(UNMATCHED_DETECTION, feat_d)

        # (e) apply: update
        up_t, up_d = ti[accepted], di[accepted]
        mean, cov = tr.mean.clone(), tr.cov.clone()
        mean[up_t], cov[up_t] = self.motion.update(mean[up_t], cov[up_t], xyxy_to_cxcywh(boxes[up_d]))
        hits, streak, tsu = tr.hits.clone(), tr.hit_streak.clone(), tr.time_since_update.clone()
        score, state = tr.score.clone(), tr.state.clone()
        hits[up_t] += 1
        streak[up_t] += 1
        tsu[up_t] = 0
        score[up_t] = scores[up_d]
        st = state[up_t]
        st = torch.where(st == TrackState.LOST, int(TrackState.TRACKED), st)
        st = torch.where((st == TrackState.TENTATIVE) & (hits[up_t] >= cfg.min_hits), int(TrackState.TRACKED), st)
        state[up_t] = st
        has_mask, track_mask = tr.has_mask.clone(), tr.mask
        if masks is not None and up_t.numel():
            if track_mask is None:
                track_mask = torch.zeros(t, *masks.shape[1:], dtype=torch.bool, device=dev)
            elif track_mask.shape[1:] != masks.shape[1:]:
                raise ValueError(f"Tracker.step (frame {self.frame_id}): masks are {tuple(masks.shape[1:])}, "
                                 f"earlier frames' were {tuple(track_mask.shape[1:])}")
            track_mask = track_mask.clone()
            track_mask[up_t] = masks[up_d]
            has_mask[up_t] = True
        last_det = torch.full((t,), -1, **long)
        last_det[up_t] = up_d
        # coast / terminate
        coast = ut[act_u == UnmatchedTrackAction.COAST]
        streak[coast] = 0
        state[coast] = torch.where(state[coast] == TrackState.TRACKED, int(TrackState.LOST), state[coast])
        keep = torch.ones(t, dtype=torch.bool, device=dev)
        keep[ut[act_u == UnmatchedTrackAction.TERMINATE]] = False
        ids_before = tr.id
        tr = tr.replace(mean=mean, cov=cov, hits=hits, hit_streak=streak, time_since_update=tsu, score=score,
                        state=state, has_mask=has_mask, mask=track_mask).select(keep)
        last_det = last_det[keep]
        # start
        start_d = ud[act_d == UnmatchedDetectionAction.START]
        k = start_d.numel()
        new_ids = torch.arange(self.next_id, self.next_id + k, **long)
        self.next_id += k
        if k:
            confirmed = cfg.min_hits <= 1 or (cfg.activate_first_frame and self.frame_id == 1)
            m0, c0 = self.motion.initiate(xyxy_to_cxcywh(boxes[start_d]))
            zeros = torch.zeros(k, **long)
            new = TrackTable(
                id=new_ids, state=torch.full((k,), int(TrackState.TRACKED if confirmed else TrackState.TENTATIVE),
                                             **long),
                mean=m0, cov=c0, age=zeros, hits=zeros + 1, hit_streak=zeros + 1, time_since_update=zeros,
                score=scores[start_d], start_frame=zeros + self.frame_id,
                has_mask=torch.full((k,), masks is not None, dtype=torch.bool, device=dev),
                mask=masks[start_d] if masks is not None else None)
            tr = tr.cat(new)
            last_det = torch.cat([last_det, start_d])
        self.tracks = tr

        # (f) outputs and record
        d_ids = torch.full((ud.numel(),), -1, **long)
        d_ids[act_d == UnmatchedDetectionAction.START] = new_ids
        nan_boxes = torch.full((ud.numel(), 4), float("nan"), dtype=dt, device=dev)
        record = DecisionRecord(
            frame=self.frame_id,
            matched=Decision(MATCHED, feat_m, act_m, ids_before[ti], di, pred_boxes[ti]),
            unmatched_track=Decision(UNMATCHED_TRACK, feat_u, act_u, ids_before[ut],
                                     torch.full((ut.numel(),), -1, **long), pred_boxes[ut]),
            unmatched_detection=Decision(UNMATCHED_DETECTION, feat_d, act_d, d_ids, ud, nan_boxes))
        out = (tr.state == TrackState.TRACKED) & (tr.time_since_update == 0)
        return FrameResult(frame=self.frame_id, ids=tr.id[out], boxes=self.motion.boxes_xyxy(tr.mean[out]),
                           scores=tr.score[out], det_index=last_det[out], record=record)
