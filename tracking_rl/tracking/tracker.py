"""``Tracker``: a batched multi-object tracker whose life-cycle decisions are delegated to a policy.

Per frame, :meth:`Tracker.step` does (all tracks and detections at once, no per-track Python loop):

a. predict every live track with the Kalman model (:mod:`~tracking_rl.tracking.motion`; lost tracks have
   their size velocities zeroed first, as ByteTrack does) and, with ``config.cmc`` other than ``none``, warp the
   predictions by the frame's camera motion (:mod:`~tracking_rl.tracking.cmc`: the ``camera`` passed with the
   frame, or an estimate from the boxes);
b. associate predicted boxes with detections (:class:`TrackerConfig`: one stage over everything, or
   ByteTrack's three stages) into matched pairs, unmatched tracks and unmatched detections;
c. build one feature row per candidate decision (:mod:`~tracking_rl.tracking.features`);
d. ask ``policy.decide(kind, features)`` for the actions (:mod:`~tracking_rl.tracking.policy`), one call per
   non-empty kind, in the order matched, unmatched_track, unmatched_detection;
e. apply them: UPDATE (Kalman update, hits, confirmation), COAST (TRACKED -> LOST), TERMINATE (drop),
   START (new track, new id), REJECT / IGNORE_DETECTION (detection discarded);
f. return a :class:`FrameResult`: the TRACKED tracks updated on this frame (id, filtered box, score, the
   detection they took) and the frame's :class:`DecisionRecord` (features, actions, ids), from which an RL
   task builds transitions and rewards.

:meth:`Tracker.decisions` is the same frame as a generator: instead of calling the policy in (d) it yields
a :class:`PendingDecision` per non-empty kind and takes the actions from ``generator.send(actions)``; its
return value (``StopIteration.value``) is the :class:`FrameResult`. :meth:`Tracker.step` is
:func:`answer_decisions` of that generator with ``policy.decide``: one code path. The tracker's state
changes only when a frame's last decision is answered, so a generator dropped half-way leaves the tracker
as it was.

One data type throughout: numpy. Inputs are array-likes (``np.asarray`` of them, copied); features, actions,
pending decisions, records, results and the track table (:class:`~tracking_rl.tracking.state.TrackArrays`)
are numpy arrays, float64 reals and int64 indices, where an op on a few hundred numbers costs ~1 us instead
of a CPU torch op's ~5-10 us. Torch appears only where the RL agent meets the TensorDict environment
(:mod:`tracking_rl.mot.env`).

Defined behaviours: ids start at 1 and are never reused, so a target that comes back after its track was
terminated gets a new id; tentative tracks are not reported; a track's output box is the Kalman posterior
(not the raw detection). Boxes are taken as given, never clipped to the image: a box partly or wholly
outside the image is associated and tracked like any other (IoU is pure geometry); its ``BORDER_DIST``
feature is negative (below ``-w / min(W, H)`` for a box wholly outside), which a policy may act on.
Degenerate boxes (``x2 == x1`` or ``y2 == y1``) have IoU 0 with everything. Inputs with NaN / inf, boxes
with ``x2 < x1`` or ``y2 < y1``, and mismatched shapes raise ``ValueError`` naming the argument and row.
"""

from __future__ import annotations

from collections.abc import Callable, Generator
from dataclasses import dataclass

import numpy as np

from tracking_rl.core.schema import MOTAssociation
from tracking_rl.tracking import cmc as CMC
from tracking_rl.tracking import features as F
from tracking_rl.tracking.association import assign, box_iou, mask_iou, paired_mask_iou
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
from tracking_rl.tracking.state import TrackArrays, TrackState

TENTATIVE, TRACKED, LOST = int(TrackState.TENTATIVE), int(TrackState.TRACKED), int(TrackState.LOST)
UPDATE, COAST = int(MatchedAction.UPDATE), int(UnmatchedTrackAction.COAST)
TERMINATE, START = int(UnmatchedTrackAction.TERMINATE), int(UnmatchedDetectionAction.START)


@dataclass(frozen=True)
class TrackerConfig:
    """How candidate decisions are formed, and the confirmation rule.

    The fields named in the schema's ``task.association`` (:class:`~tracking_rl.core.schema.MOTAssociation`) have
    no default here: a caller passes them (``TrackerConfig(**task.association)``).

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

    Output: the TRACKED tracks updated on the frame; with ``report_lost``, also the LOST tracks the policy
    coasted on it, at their predicted box ("coast on the prediction"; ByteTrack never reports a lost track).

    Camera-motion compensation ``cmc`` (:mod:`~tracking_rl.tracking.cmc`; the schema's default ``none``): the
    predictions are warped by the frame-to-frame transform before association, ``truth`` from the ``camera``
    passed with each frame (:meth:`Tracker.decisions`), ``boxes`` estimated from the TRACKED tracks' predicted
    boxes and the detections with score ``>= high_score``.
    """

    match_iou: float
    two_stage: bool
    high_score: float
    low_score: float
    second_match_iou: float
    tentative_match_iou: float
    fuse_score: bool
    mask_weight: float
    min_hits: int
    report_lost: bool
    activate_first_frame: bool = True
    mask_iou_resolution: int = 32
    cmc: str = MOTAssociation.cmc

    def __post_init__(self):
        CMC.check_mode(self.cmc, "TrackerConfig.cmc")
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

    numpy arrays: ``features`` float64 ``[n, NUM_FEATURES]``, ``actions`` int64 ``[n]``; ``track_id`` int64
    ``[n]`` (the track's id; for an unmatched detection the id of the track it started, -1 if rejected);
    ``det_index`` int64 ``[n]`` (row of the frame's detections, -1 for an unmatched track); ``track_box``
    float64 ``[n, 4]`` the predicted xyxy box (NaN for an unmatched detection).
    """

    kind: str
    features: np.ndarray
    actions: np.ndarray
    track_id: np.ndarray
    det_index: np.ndarray
    track_box: np.ndarray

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
    """The output tracks of one frame (``K`` rows, in id order) and its decision record: ``ids`` int64
    ``[K]``, ``boxes`` float64 xyxy ``[K, 4]``, ``scores`` float64 ``[K]``, ``det_index`` int64 ``[K]`` (the
    detection row each took on this frame, -1 for a coasted LOST track with ``report_lost``)."""

    frame: int
    ids: np.ndarray
    boxes: np.ndarray
    scores: np.ndarray
    det_index: np.ndarray
    record: DecisionRecord

    @property
    def xywh(self) -> np.ndarray:
        return xyxy_to_xywh(self.boxes)

    def __len__(self) -> int:
        return self.ids.shape[0]


@dataclass
class PendingDecision:
    """One kind's batch of decisions waiting for its actions (``n >= 1`` rows), yielded by
    :meth:`Tracker.decisions`.

    numpy arrays: ``features`` float64 ``[n, NUM_FEATURES]``; ``track_id`` int64 ``[n]``: the track's id (-1
    for an unmatched detection); ``det_index`` int64 ``[n]``: row of this frame's detections (-1 for an
    unmatched track); ``track_box`` float64 ``[n, 4]``: the track's predicted xyxy box (NaN for an unmatched
    detection), for whoever scores the decisions. Answer with ``generator.send(actions)``, ``actions`` int64
    ``[n]`` (checked by :func:`~tracking_rl.tracking.policy.check_actions`).
    """

    kind: str
    features: np.ndarray
    track_id: np.ndarray
    det_index: np.ndarray
    track_box: np.ndarray

    def __len__(self) -> int:
        return self.features.shape[0]


FrameGenerator = Generator[PendingDecision, object, FrameResult]


def answer_decisions(frame: FrameGenerator, decide: Callable[[str, np.ndarray], object],
                     on_answer: Callable[[PendingDecision, object], None] | None = None) -> FrameResult:
    """Run a :meth:`Tracker.decisions` generator to its end, answering each batch with
    ``decide(kind, features)`` (and telling ``on_answer(pending, actions)``, e.g. a reward bookkeeper);
    returns the frame's :class:`FrameResult`."""
    try:
        pending = next(frame)
    except StopIteration as done:
        return done.value
    while True:
        actions = decide(pending.kind, pending.features)
        if on_answer is not None:
            on_answer(pending, actions)
        try:
            pending = frame.send(actions)
        except StopIteration as done:
            return done.value


def _as_float_array(x, name: str) -> np.ndarray:
    """A float64 numpy copy of ``x`` (a copy, so a caller reusing its buffer cannot change a pending frame).
    ``np.asarray`` first: it reads any array-like (a CPU tensor too) without the copy request that an
    ``__array__`` without a ``copy`` argument (torch's) answers with a DeprecationWarning."""
    try:
        return np.array(np.asarray(x), dtype=np.float64)
    except (TypeError, ValueError, RuntimeError) as err:
        raise ValueError(f"Tracker: {name} is not an array of numbers ({err})") from err


class Tracker:
    """Multi-object tracker over ``width x height`` images; ``policy`` makes every life-cycle decision.

    ``config`` defaults to ``policy.tracker_config``; a policy without one needs ``config``.
    """

    def __init__(self, width: float, height: float, policy, config: TrackerConfig | None = None,
                 motion: KalmanBoxMotion | None = None):
        if not (float(width) > 0 and float(height) > 0):
            raise ValueError(f"Tracker: image size must be positive, got width={width!r}, height={height!r}")
        if not callable(getattr(policy, "decide", None)):
            raise ValueError(f"Tracker: policy {policy!r} has no decide(kind, features) method")
        self.width, self.height = float(width), float(height)
        self.policy = policy
        self.config = config if config is not None else getattr(policy, "tracker_config", None)
        if self.config is None:
            raise ValueError(f"Tracker: pass config=TrackerConfig(...); policy {policy!r} has no tracker_config")
        self.motion = motion if motion is not None else KalmanBoxMotion()
        self._version = 0
        self.reset()

    def reset(self) -> None:
        """Forget every track; the next frame is frame 1 and the next id is 1."""
        self._tracks = TrackArrays.empty()
        self._snapshot: TrackArrays | None = None
        self._camera: np.ndarray | None = None  # the last committed frame's world-to-image transform (cmc=truth)
        self.frame_id = 0
        self.next_id = 1
        self._version += 1

    @property
    def tracks(self) -> TrackArrays:
        """The live tracks as :class:`TrackArrays` (a copy, made on first access after a frame; assign a
        table to this attribute to replace the tracker's tracks with a copy of it)."""
        if self._snapshot is None:
            self._snapshot = self._tracks.copy()
        return self._snapshot

    @tracks.setter
    def tracks(self, table: TrackArrays) -> None:
        self._tracks = table.copy()
        self._snapshot = None
        self._version += 1

    @property
    def two_stage(self) -> bool:
        return self.config.two_stage

    # ------------------------------------------------------------------------------------------
    def _check_inputs(self, boxes, scores, masks):
        """Validated numpy copies: ``boxes [N, 4]`` and ``scores [N]`` float64, ``masks`` bool ``[N, M, M]``."""
        where = f"Tracker (frame {self.frame_id + 1})"
        boxes = _as_float_array(boxes, "boxes_xyxy")
        if boxes.size == 0:
            boxes = boxes.reshape(0, 4)
        if boxes.ndim != 2 or boxes.shape[1] != 4:
            raise ValueError(f"{where}: boxes_xyxy has shape {tuple(boxes.shape)}, expected [N, 4]")
        n = boxes.shape[0]
        scores = _as_float_array(scores, "scores")
        if scores.size == 0 and n == 0:
            scores = scores.reshape(0)
        if scores.shape != (n,):
            raise ValueError(f"{where}: scores has shape {tuple(scores.shape)}, expected ({n},) "
                             "(one per box)")
        if not np.isfinite(boxes).all():
            i = int((~np.isfinite(boxes)).any(1).argmax())
            raise ValueError(f"{where}: boxes_xyxy row {i} holds NaN or inf: {boxes[i].tolist()}")
        if not np.isfinite(scores).all():
            i = int((~np.isfinite(scores)).argmax())
            raise ValueError(f"{where}: scores hold NaN or inf (row {i}: {scores[i]})")
        if (boxes[:, 2:] < boxes[:, :2]).any():
            i = int((boxes[:, 2:] < boxes[:, :2]).any(1).argmax())
            raise ValueError(f"{where}: box row {i} has x2 < x1 or y2 < y1: {boxes[i].tolist()} "
                             "(expected x1, y1, x2, y2)")
        if masks is not None:
            masks = np.asarray(masks)
            if masks.ndim != 3 or masks.shape[0] != n:
                raise ValueError(f"{where}: masks has shape {tuple(masks.shape)}, expected [{n}, M, M]")
            masks = masks.copy() if masks.dtype == bool else masks >= 0.5
            known = self._tracks.mask
            if known is not None and known.shape[1:] != masks.shape[1:]:
                raise ValueError(f"{where}: masks are {tuple(masks.shape[1:])}, earlier frames' were "
                                 f"{tuple(known.shape[1:])}: every frame must use the same mask size")
        return boxes, scores, masks

    @staticmethod
    def _ask(kind: str, features: np.ndarray, track_id: np.ndarray, det_index: np.ndarray,
             track_box: np.ndarray):
        """Sub-generator of one kind: yields its :class:`PendingDecision` unless it has no rows; returns
        ``(pending, actions)``, the actions as checked int64 ``[n]`` (the one check of the decision)."""
        pending = PendingDecision(kind, features, track_id, det_index, track_box)
        n = features.shape[0]
        if n == 0:
            return pending, np.zeros(0, np.int64)
        actions = yield pending
        if actions is None:
            raise ValueError(f"Tracker.decisions: no actions for the {n} {kind!r} decision(s); answer a "
                             "pending decision with generator.send(actions), not next(generator)")
        return pending, check_actions(kind, actions, n)

    @staticmethod
    def _match(sim: np.ndarray, rows: np.ndarray, cols: np.ndarray, minimum: float):
        """Optimal assignment of track indices ``rows`` to detection indices ``cols`` on ``sim``, pairs with
        ``sim >= minimum`` only (as ``1 - sim <= 1 - minimum``): (matched rows, matched cols)."""
        if rows.size == 0 or cols.size == 0:
            return rows[:0], cols[:0]
        cost = 1.0 - sim[rows][:, cols]
        r, c = assign(cost <= 1.0 - minimum, cost)
        return rows[r], cols[c]

    def _associate(self, sim_base: np.ndarray, scores: np.ndarray, state: np.ndarray):
        """(track idx, det idx, stage) of the candidate pairs, int64 arrays (stage: 1, 2 or 3)."""
        cfg = self.config
        t, n = sim_base.shape
        fused = sim_base * scores if cfg.fuse_score else sim_base
        if not cfg.two_stage:
            ti, di = self._match(fused, np.arange(t), np.arange(n), cfg.match_iou)
            return ti, di, np.ones(ti.size, np.int64)
        tentative = state == TENTATIVE
        high = scores >= cfg.high_score
        # (1) TRACKED and LOST tracks, high-score detections
        t1, d1 = self._match(fused, np.flatnonzero(~tentative), np.flatnonzero(high), cfg.match_iou)
        # (2) the TRACKED tracks left, low-score detections
        t2 = d2 = t1[:0]
        low = np.flatnonzero((scores > cfg.low_score) & ~high)
        if low.size:
            left = state == TRACKED
            left[t1] = False
            t2, d2 = self._match(sim_base, np.flatnonzero(left), low, cfg.second_match_iou)
        # (3) TENTATIVE tracks, the high-score detections left
        t3 = d3 = t1[:0]
        tentative = np.flatnonzero(tentative)
        if tentative.size:
            high[d1] = False
            t3, d3 = self._match(fused, tentative, np.flatnonzero(high), cfg.tentative_match_iou)
        stage = np.concatenate([np.full(t1.size, 1), np.full(t2.size, 2), np.full(t3.size, 3)])
        return np.concatenate([t1, t2, t3]), np.concatenate([d1, d2, d3]), stage

    # ------------------------------------------------------------------------------------------
    def step(self, boxes_xyxy, scores, masks=None, camera=None) -> FrameResult:
        """Process one frame's detections (``boxes_xyxy [N, 4]``, ``scores [N]``, optional box-frame
        ``masks [N, M, M]``), asking ``self.policy`` for every decision; see the module docstring. ``camera``:
        see :meth:`decisions`."""
        return answer_decisions(self.decisions(boxes_xyxy, scores, masks, camera), self.policy.decide)

    def decisions(self, boxes_xyxy, scores, masks=None, camera=None) -> FrameGenerator:
        """The frame of :meth:`step` as a generator: yields a :class:`PendingDecision` per non-empty kind
        (matched, unmatched_track, unmatched_detection, in that order), takes its actions from
        ``generator.send(actions)`` and returns (``StopIteration.value``) the :class:`FrameResult`.

        ``camera``: the frame's world-to-image transform ``T_t`` (``[2, 3]``, ``x -> A[:, :2] x + A[:, 2]``;
        ``Sequence.camera[t - 1]``), required with ``config.cmc == "truth"`` (the predictions are warped by
        ``T_t T_(t-1)^-1``) and ignored otherwise.

        The inputs are checked at once (a ``ValueError`` here, not at the first ``next``); the tracker
        moves to the next frame when the last decision is answered (a frame with no decision at all:
        at the first ``next``)."""
        inputs = self._check_inputs(boxes_xyxy, scores, masks)
        if self.config.cmc != "truth":
            camera = None
        elif camera is None:
            raise ValueError(f"task.association.cmc=truth: frame {self.frame_id + 1} comes without the camera's "
                             "transform (only simulated sequences carry one, not a data set on disk): use "
                             "cmc=boxes or cmc=none")
        else:
            camera = CMC.check_transform(camera, f"Tracker (frame {self.frame_id + 1}): camera")
        return self._frame(*inputs, camera)

    def _frame(self, boxes: np.ndarray, scores: np.ndarray, masks: np.ndarray | None,
               camera: np.ndarray | None = None) -> FrameGenerator:
        """One frame: (a) predict, (b) associate, (c, d) features and the three decisions (yielded), (e) apply
        them (update, coast / terminate, start), commit, (f) the :class:`FrameResult`; see the module docstring."""
        cfg, motion, W, H = self.config, self.motion, self.width, self.height
        version, frame = self._version, self.frame_id + 1
        tr = self._tracks
        t, n = len(tr), boxes.shape[0]

        # (a) predict (new arrays: the stored tracks stay as they are until the frame is committed)
        mean, cov = motion.predict(tr.mean, tr.cov, freeze_size=tr.state == LOST)
        age, tsu = tr.age + 1, tr.time_since_update + 1
        pred_boxes = motion.boxes_xyxy(mean)
        if cfg.cmc != "none" and t:
            warp = self._camera_motion(pred_boxes, tr.state, boxes, scores, camera)
            if warp is not None:
                mean, cov = CMC.warp_state(mean, cov, warp)
                pred_boxes = motion.boxes_xyxy(mean)
        unc = motion.uncertainty(mean, cov)

        # (b) association
        iou, det_iou, have_masks, sim_base = self._similarity(tr, pred_boxes, boxes, masks)
        ti, di, stage = self._associate(sim_base, scores, tr.state)

        # (c, d) features (per-track and per-detection columns once, see features) and decisions
        track_rows = F.track_rows(age, tsu, tr.hit_streak, tr.hits, unc, tr.state)
        det_rows = F.detection_rows(boxes, scores, W, H, det_iou)
        feat_m = self._matched_features(tr, track_rows, det_rows, ti, di, stage, iou, pred_boxes, boxes, masks,
                                        have_masks)
        ask_m, a_m = yield from self._ask(MATCHED, feat_m, tr.id[ti], di, pred_boxes[ti])
        accepted = a_m == UPDATE

        # unmatched tracks (including those whose detection was ignored); ref box: the predicted box
        free_t = np.ones(t, bool)
        free_t[ti[accepted]] = False
        ut = np.flatnonzero(free_t)
        feat_u = self._unmatched_track_features(track_rows, ut, iou, pred_boxes, n)
        ask_u, a_u = yield from self._ask(UNMATCHED_TRACK, feat_u, tr.id[ut], np.full(ut.size, -1, np.int64),
                                          pred_boxes[ut])

        # unmatched detections (not in any candidate pair)
        free_d = np.ones(n, bool)
        free_d[di] = False
        ud = np.flatnonzero(free_d)
        feat_d = F.set_defaults(det_rows[ud])
        feat_d[:, F.BOX_IOU] = iou[:, ud].max(0) if t else 0.0
        ask_d, a_d = yield from self._ask(UNMATCHED_DETECTION, feat_d, np.full(ud.size, -1, np.int64), ud,
                                          np.full((ud.size, 4), np.nan))

        # (e) apply: update, coast / terminate, start; commit
        new, last_det = self._updated(tr, mean, cov, age, tsu, ti[accepted], di[accepted], boxes, scores, masks,
                                      ut[a_u == COAST], ut[a_u == TERMINATE])
        start_d = ud[a_d == START]
        new, last_det, new_ids = self._started(new, last_det, start_d, boxes, scores, masks, frame)
        self._commit(version, frame, new, start_d.size, camera)

        # (f) outputs and record
        d_ids = np.full(ud.size, -1, np.int64)
        d_ids[a_d == START] = new_ids
        record = DecisionRecord(
            frame=frame,
            matched=Decision(MATCHED, ask_m.features, a_m, ask_m.track_id, ask_m.det_index, ask_m.track_box),
            unmatched_track=Decision(UNMATCHED_TRACK, ask_u.features, a_u, ask_u.track_id, ask_u.det_index,
                                     ask_u.track_box),
            unmatched_detection=Decision(UNMATCHED_DETECTION, ask_d.features, a_d, d_ids, ask_d.det_index,
                                         ask_d.track_box))
        reported = (new.state == TRACKED) & (new.time_since_update == 0)
        if cfg.report_lost:
            reported |= new.state == LOST
        out = np.flatnonzero(reported)
        return FrameResult(frame=frame, ids=new.id[out], boxes=motion.boxes_xyxy(new.mean[out]),
                           scores=new.score[out], det_index=last_det[out], record=record)

    def _camera_motion(self, pred_boxes: np.ndarray, state: np.ndarray, boxes: np.ndarray, scores: np.ndarray,
                       camera: np.ndarray | None) -> np.ndarray | None:
        """The frame-to-frame transform ``[2, 3]`` the predictions are warped by (``None``: no warp): ``truth``
        ``T_t T_(t-1)^-1`` (none before the first camera), ``boxes`` :func:`~tracking_rl.tracking.cmc.estimate_from_boxes`
        of the TRACKED tracks' predicted boxes and the detections with score ``>= config.high_score``."""
        if self.config.cmc == "truth":
            return None if self._camera is None else CMC.frame_motion(self._camera, camera)
        return CMC.estimate_from_boxes(pred_boxes[state == TRACKED], boxes[scores >= self.config.high_score])

    def _similarity(self, tr: TrackArrays, pred_boxes: np.ndarray, boxes: np.ndarray, masks: np.ndarray | None):
        """``(iou [T, N], det_iou [N, N], have_masks, sim_base [T, N])``: the predicted boxes' and the detections'
        own IoU with the detections (one IoU call) and the association similarity, ``(1 - w) IoU + w maskIoU``
        (``w = config.mask_weight``) for the tracks that have a mask, else the IoU."""
        cfg, t = self.config, len(tr)
        iou_with_dets = box_iou(np.concatenate([pred_boxes, boxes]), boxes)
        iou, det_iou = iou_with_dets[:t], iou_with_dets[t:]
        have_masks = masks is not None and tr.mask is not None and bool(tr.has_mask.any())
        sim_base = iou
        if have_masks and cfg.mask_weight > 0:
            miou = mask_iou(pred_boxes, tr.mask, boxes, masks, cfg.mask_iou_resolution)
            sim_base = np.where(tr.has_mask[:, None], (1 - cfg.mask_weight) * iou + cfg.mask_weight * miou, iou)
        return iou, det_iou, have_masks, sim_base

    def _matched_features(self, tr: TrackArrays, track_rows, det_rows, ti, di, stage, iou, pred_boxes, boxes, masks, have_masks):
        """Features of the candidate pairs ``(ti, di)``: the track's and the detection's columns, their IoU, the
        association stage and, with masks, the pair's mask IoU (-1 for a track without a mask)."""
        feat_m = F.set_defaults(track_rows[ti] + det_rows[di])              # disjoint columns
        feat_m[:, F.BOX_IOU] = iou[ti, di]
        feat_m[:, F.STAGE] = stage
        if have_masks and ti.size:
            valid = tr.has_mask[ti]
            pm = paired_mask_iou(pred_boxes[ti], tr.mask[ti], boxes[di], masks[di], self.config.mask_iou_resolution)
            feat_m[:, F.MASK_IOU] = np.where(valid, pm, -1.0)
            feat_m[:, F.HAS_MASK] = valid
        return feat_m

    def _unmatched_track_features(self, track_rows, ut, iou, pred_boxes, n: int):
        """Features of the unmatched tracks ``ut``: the track's columns and, of its predicted box, the best IoU with
        a detection, the distance to the image border, the crowding and the size."""
        W, H = self.width, self.height
        feat_u = F.set_defaults(track_rows[ut])
        iou_u = iou[ut]
        feat_u[:, F.BOX_IOU] = iou_u.max(1) if n else 0.0
        feat_u[:, F.BORDER_DIST] = F.border_distance(pred_boxes[ut], W, H)
        feat_u[:, F.CROWDING] = F.crowding(iou_u)
        feat_u[:, F.BOX_SIZE] = F.box_size(pred_boxes[ut], W, H)
        return feat_u

    def _updated(self, tr: TrackArrays, mean, cov, age, tsu, up_t, up_d, boxes, scores, masks, coast, terminate):
        """``(tracks, last_det)`` after the decisions on the frame's tracks ``tr``: tracks ``up_t`` updated with detections
        ``up_d`` (Kalman update, hits, streak, score, mask; TENTATIVE -> TRACKED at ``config.min_hits``, LOST ->
        TRACKED), tracks ``coast`` coasting (streak 0, TRACKED -> LOST), tracks ``terminate`` dropped. ``mean``,
        ``cov``, ``age``, ``tsu``: the predicted ones (updated in place); ``last_det``: each track's detection or -1."""
        cfg, motion, t = self.config, self.motion, len(tr)
        mean[up_t], cov[up_t] = motion.update(mean[up_t], cov[up_t], xyxy_to_cxcywh(boxes[up_d]))
        hits, streak, score, state = tr.hits.copy(), tr.hit_streak.copy(), tr.score.copy(), tr.state.copy()
        hits[up_t] += 1
        streak[up_t] += 1
        tsu[up_t] = 0
        score[up_t] = scores[up_d]
        st = state[up_t]
        state[up_t[(st == LOST) | ((st == TENTATIVE) & (hits[up_t] >= cfg.min_hits))]] = TRACKED
        has_mask, track_mask = tr.has_mask, tr.mask
        if masks is not None and up_t.size:
            track_mask = np.zeros((t, *masks.shape[1:]), bool) if track_mask is None else track_mask.copy()
            track_mask[up_t] = masks[up_d]
            has_mask = has_mask.copy()
            has_mask[up_t] = True
        last_det = np.full(t, -1, np.int64)
        last_det[up_t] = up_d
        # coast / terminate
        streak[coast] = 0
        state[coast] = np.where(state[coast] == TRACKED, LOST, state[coast])
        keep = np.ones(t, bool)
        keep[terminate] = False
        new = TrackArrays(id=tr.id, state=state, mean=mean, cov=cov, age=age, hits=hits, hit_streak=streak,
                          time_since_update=tsu, score=score, start_frame=tr.start_frame, has_mask=has_mask,
                          mask=track_mask)
        if not keep.all():
            new, last_det = new.select(keep), last_det[keep]
        return new, last_det

    def _started(self, new: TrackArrays, last_det, start_d, boxes, scores, masks, frame: int):
        """``(tracks, last_det, new_ids)``: ``new`` with a track started on each detection ``start_d`` (ids from
        ``next_id`` on; TRACKED at once when ``config.min_hits <= 1`` or on frame 1 with
        ``config.activate_first_frame``, else TENTATIVE)."""
        cfg = self.config
        k = start_d.size
        new_ids = np.arange(self.next_id, self.next_id + k, dtype=np.int64)
        if k:
            confirmed = cfg.min_hits <= 1 or (cfg.activate_first_frame and frame == 1)
            m0, c0 = self.motion.initiate(xyxy_to_cxcywh(boxes[start_d]))
            zeros = np.zeros(k, np.int64)
            born = TrackArrays(
                id=new_ids, state=np.full(k, TRACKED if confirmed else TENTATIVE, np.int64), mean=m0, cov=c0,
                age=zeros, hits=zeros + 1, hit_streak=zeros + 1, time_since_update=zeros, score=scores[start_d],
                start_frame=zeros + frame, has_mask=np.full(k, masks is not None),
                mask=masks[start_d] if masks is not None else None)
            new, last_det = new.cat(born), np.concatenate([last_det, start_d])
        return new, last_det, new_ids

    def _commit(self, version: int, frame: int, new: TrackArrays, started: int,
                camera: np.ndarray | None = None) -> None:
        """Store ``new`` as the tracks of ``frame`` (``started`` of them new; ``camera`` its world-to-image
        transform, for ``cmc=truth``); a ``RuntimeError`` if the tracker was reset or moved on since ``version``
        (the frame's decisions were answered too late)."""
        if self._version != version:
            raise RuntimeError(f"Tracker.decisions (frame {frame}): the tracker was reset or moved on to "
                               "another frame while this one waited for its decisions")
        self._tracks, self._snapshot, self._camera = new, None, camera
        self.frame_id, self.next_id = frame, self.next_id + started
        self._version += 1
