"""Tracker core: IoU / assignment, Kalman box motion, the policy-driven tracker and its ByteTrack policy."""

import dataclasses
import math
import warnings

import numpy as np
import pytest
import torch
from scipy.optimize import linear_sum_assignment

from tracking_rl.data.tracks import Tracks
from tracking_rl.tracking import (
    MATCHED,
    UNMATCHED_DETECTION,
    UNMATCHED_TRACK,
    ByteTrackPolicy,
    ByteTrackTracker,
    ConstantPolicy,
    KalmanBoxMotion,
    MatchedAction,
    Tracker,
    TrackerConfig,
    TrackState,
    UnmatchedDetectionAction,
    UnmatchedTrackAction,
    box_iou,
    detections_from_tracks,
    linear_assignment,
    mask_iou,
    paired_mask_iou,
    run_tracker,
)
from tracking_rl.tracking import association
from tracking_rl.tracking import features as F
from tracking_rl.tracking.policy import check_actions

W, H = 1280, 720
#: a plain single-stage tracker: one assignment at IoU >= 0.3, no score fusion, lost tracks not reported
PLAIN = TrackerConfig(match_iou=0.3, two_stage=False, high_score=0.5, low_score=0.1, second_match_iou=0.5,
                      tentative_match_iou=0.3, fuse_score=False, mask_weight=0.0, min_hits=2, report_lost=False)
f64 = lambda x: np.array(x, dtype=np.float64)


# -------------------------------------------------------------------------------------------------
# synthetic sequences
# -------------------------------------------------------------------------------------------------
def linear_boxes(start_xy, velocity, size, n_frames):
    """xyxy ``[n_frames, 4]`` of a box whose top-left moves linearly from ``start_xy``."""
    k = np.arange(n_frames)[:, None]
    xy = np.asarray(start_xy, float) + k * np.asarray(velocity, float)
    return np.concatenate([xy, xy + np.asarray(size, float)], axis=1)


def grid_scene(n_targets=8, n_frames=50, noise=0.5, seed=0):
    """Targets on a well separated grid, each moving linearly (|v| <= 2 px/frame). -> gt ``[F, n, 4]``."""
    rng = np.random.default_rng(seed)
    cols = 5
    gt = []
    for i in range(n_targets):
        x0, y0 = 60 + 250 * (i % cols), 60 + 300 * (i // cols)
        size = rng.uniform(30, 60, size=2)
        vel = rng.uniform(-2, 2, size=2)
        gt.append(linear_boxes((x0, y0), vel, size, n_frames))
    gt = np.stack(gt, axis=1)
    dets = gt + rng.normal(0, noise, gt.shape)
    return gt, dets


def shuffled_frames(dets, score=0.9, seed=1):
    """Per frame ``(boxes, scores)`` in a random order, and the permutation (det row -> gt index)."""
    rng = np.random.default_rng(seed)
    frames, perms = [], []
    for boxes in dets:
        perm = rng.permutation(len(boxes))
        frames.append((boxes[perm], np.full(len(boxes), score)))
        perms.append(perm)
    return frames, perms


def step(tracker, boxes, scores=None, masks=None):
    boxes = np.asarray(boxes, float).reshape(-1, 4)
    scores = np.full(len(boxes), 0.9) if scores is None else np.asarray(scores, float)
    return tracker.step(boxes, scores, masks)


# -------------------------------------------------------------------------------------------------
# IoU and assignment
# -------------------------------------------------------------------------------------------------
def test_box_iou_hand_values():
    a = f64([[0, 0, 10, 10], [0, 0, 10, 10], [-10, -10, 10, 10]])
    b = f64([[5, 5, 15, 15], [0, 0, 10, 10], [2, 2, 4, 4], [10, 0, 20, 10], [30, 30, 40, 40]])
    iou = box_iou(a, b)
    assert iou.shape == (3, 5)
    assert iou[0, 0].item() == pytest.approx(25 / 175)
    assert iou[0, 1].item() == 1.0
    assert iou[0, 2].item() == pytest.approx(4 / 100)
    assert iou[0, 3].item() == 0.0  # touching edges
    assert iou[0, 4].item() == 0.0
    # partly outside the image: pure geometry, no clipping
    assert iou[2, 1].item() == pytest.approx(100 / 400)
    assert iou[2, 0].item() == pytest.approx(25 / (400 + 100 - 25))


def test_box_iou_empty_and_degenerate():
    b = f64([[0, 0, 1, 1], [2, 2, 3, 3]])
    assert box_iou(np.zeros((0, 4)), b).shape == (0, 2)
    assert box_iou(b, np.zeros((0, 4))).shape == (2, 0)
    assert box_iou(np.zeros((0, 4)), np.zeros((0, 4))).shape == (0, 0)
    point = f64([[5, 5, 5, 5]])
    assert box_iou(point, point).item() == 0.0  # zero area: IoU 0, not NaN
    assert box_iou(b, b).dtype == np.float64


def test_mask_iou_box_frame_masks():
    full = np.ones((1, 8, 8), bool)
    a, b = f64([[0, 0, 10, 10]]), f64([[5, 0, 15, 10]])
    # full masks on a grid aligned with the boxes: exactly the box IoU
    assert paired_mask_iou(a, full, b, full, resolution=30).item() == pytest.approx(1 / 3)
    assert paired_mask_iou(a, full, b, full).item() == pytest.approx(1 / 3, abs=1 / 32)
    left = np.zeros((1, 8, 8), bool)
    left[:, :, :4] = True
    right = ~left
    assert paired_mask_iou(a, left, a, right).item() == 0.0
    assert paired_mask_iou(a, left, a, left).item() == 1.0
    # left half of [0, 10] is [0, 5]; right half of [5, 15] is [10, 15]: disjoint
    assert paired_mask_iou(a, left, b, right).item() == 0.0
    # masks of different resolutions, float masks thresholded at 0.5
    assert paired_mask_iou(a, full, a, np.ones((1, 28, 28)) * 0.7).item() == 1.0
    boxes_a = f64([[0, 0, 10, 10], [100, 100, 110, 110]])
    m = mask_iou(boxes_a, np.broadcast_to(full, (2, 8, 8)), b, full)
    assert m.shape == (2, 1) and m[1, 0].item() == 0.0 and m[0, 0].item() == pytest.approx(1 / 3, abs=1 / 32)
    assert mask_iou(boxes_a[:0], full[:0], b, full).shape == (0, 1)


def test_linear_assignment_hand_case_and_threshold():
    cost = np.array([[4.0, 1, 3], [2, 0, 5], [3, 2, 2]])
    m, ur, uc = linear_assignment(cost, threshold=10)
    assert m.tolist() == [[0, 1], [1, 0], [2, 2]] and ur.size == 0 and uc.size == 0
    # only (0,1)=1 and (1,1)=0 admissible: one match, the cheaper one
    m, ur, uc = linear_assignment(cost, threshold=1.5)
    assert m.tolist() == [[1, 1]] and ur.tolist() == [0, 2] and uc.tolist() == [0, 2]
    assert m.dtype == ur.dtype == uc.dtype == np.int64
    # equal to the threshold is admissible, above is never matched, even if that leaves everything unmatched
    m, _, _ = linear_assignment(np.array([[0.5, 0.9]]), threshold=0.5)
    assert m.tolist() == [[0, 0]]
    m, ur, uc = linear_assignment(np.array([[0.6, 0.9]]), threshold=0.5)
    assert m.size == 0 and ur.tolist() == [0] and uc.tolist() == [0, 1]
    # rectangular, with a forbidden (inf) entry
    m, ur, uc = linear_assignment(np.array([[0.1, np.inf, 0.3], [0.2, 0.1, 0.9]]), threshold=0.5)
    assert m.tolist() == [[0, 0], [1, 1]] and uc.tolist() == [2]
    with pytest.raises(ValueError, match="NaN"):
        linear_assignment(np.array([[np.nan]]), threshold=1)


def test_linear_assignment_empty():
    m, ur, uc = linear_assignment(np.zeros((0, 3)), threshold=1)
    assert m.shape == (0, 2) and ur.size == 0 and uc.tolist() == [0, 1, 2]
    m, ur, uc = linear_assignment(np.zeros((2, 0)), threshold=1)
    assert m.shape == (0, 2) and ur.tolist() == [0, 1] and uc.size == 0


# -------------------------------------------------------------------------------------------------
# Kalman motion
# -------------------------------------------------------------------------------------------------
def test_kalman_constant_velocity_and_coasting():
    km = KalmanBoxMotion()
    # two tracks at once: different sizes and velocities
    z = lambda k: f64([[100 + 3.0 * k, 50 + 1.5 * k, 40, 60], [400 - 2.0 * k, 300, 80, 30 + 0.5 * k]])
    mean, cov = km.initiate(z(0))
    assert mean.shape == (2, 8) and cov.shape == (2, 8, 8)
    for k in range(1, 9):
        mean, cov = km.predict(mean, cov)
        mean, cov = km.update(mean, cov, z(k))
    mean, cov = km.predict(mean, cov)
    assert np.abs(mean[:, :4] - z(9)).max() < 1.0
    assert mean[0, 4] == pytest.approx(3.0, abs=0.3)
    # updating a subset equals updating all rows and keeping that subset (rows are independent)
    m_all, c_all = km.update(mean, cov, z(9))
    m1, c1 = km.update(mean[1:], cov[1:], z(9)[1:])
    assert np.allclose(m1, m_all[1:]) and np.allclose(c1, c_all[1:])
    # coasting: the uncertainty and the position covariance grow every frame
    u = [km.uncertainty(mean, cov)]
    tr = [cov[:, 0, 0] + cov[:, 1, 1]]
    for _ in range(5):
        mean, cov = km.predict(mean, cov)
        u.append(km.uncertainty(mean, cov))
        tr.append(cov[:, 0, 0] + cov[:, 1, 1])
    assert all((b > a).all() for a, b in zip(u, u[1:]))
    assert all((b > a).all() for a, b in zip(tr, tr[1:]))
    assert np.allclose(cov, cov.transpose(0, 2, 1))
    # scale free: the same motion at twice the size has the same normalised uncertainty
    m2, c2 = km.initiate(f64([[100, 100, 40, 60], [100, 100, 80, 120]]))
    m2, c2 = km.predict(m2, c2)
    u2 = km.uncertainty(m2, c2)
    assert u2[0] == pytest.approx(u2[1])


def test_kalman_freeze_size_on_lost():
    km = KalmanBoxMotion()
    mean = f64([[100, 100, 40, 60, 1, 1, -5, -5]])
    cov = np.eye(8)[None]
    m_free, _ = km.predict(mean, cov)
    m_frozen, _ = km.predict(mean, cov, freeze_size=np.array([True]))
    assert m_free[0, 2] == 35 and m_frozen[0, 2] == 40 and m_frozen[0, 0] == 101


# -------------------------------------------------------------------------------------------------
# tracker + ByteTrack
# -------------------------------------------------------------------------------------------------
def test_perfect_detections_one_id_per_target():
    gt, dets = grid_scene(n_targets=8, n_frames=50, noise=0.5)
    frames, perms = shuffled_frames(dets)
    trk = ByteTrackTracker(W, H)
    assert trk.two_stage
    track_of_gt = {}
    for k, ((boxes, scores), perm) in enumerate(zip(frames, perms)):
        res = trk.step(boxes, scores)
        assert res.frame == k + 1 and len(res) == 8 and len(set(res.ids.tolist())) == 8
        for tid, d, box in zip(res.ids.tolist(), res.det_index.tolist(), res.boxes):
            g = int(perm[d])
            assert track_of_gt.setdefault(g, tid) == tid  # never switches
            assert np.abs(box - gt[k, g]).max() < 3.0
    assert sorted(track_of_gt.values()) == list(range(1, 9))
    # run_tracker gives the same as MOTChallenge rows (1-based frames, xywh)
    out = run_tracker(ByteTrackTracker(W, H), frames)
    assert isinstance(out, Tracks) and len(out) == 50 * 8
    assert out.frames.tolist() == list(range(1, 51)) and out.ids.tolist() == list(range(1, 9))
    f1 = out.at_frame(1)
    g_of = {track_of_gt[g]: g for g in track_of_gt}
    for tid, xywh in zip(f1.id, f1.xywh):
        x1, y1, x2, y2 = gt[0, g_of[tid]]
        assert np.allclose(xywh, [x1, y1, x2 - x1, y2 - y1], atol=2.0)
    assert np.all(out.score == 0.9)


def test_crossing_targets_keep_ids():
    n = 60
    a = linear_boxes((100, 300), (6, 0), (50, 80), n)
    b = linear_boxes((500, 320), (-6, 0), (50, 80), n)
    trk = ByteTrackTracker(W, H)
    ids_a, ids_b = set(), set()
    overlapped = False
    for k in range(n):
        overlapped |= box_iou(f64(a[k:k + 1]), f64(b[k:k + 1])).item() > 0.3
        order = [1, 0] if k % 2 else [0, 1]  # detection order changes
        res = step(trk, np.stack([a[k], b[k]])[order])
        assert len(res) == 2
        for tid, d in zip(res.ids.tolist(), res.det_index.tolist()):
            (ids_a if order[d] == 0 else ids_b).add(tid)
    assert overlapped and ids_a == {1} and ids_b == {2}


def three_targets(n):
    return [linear_boxes((100 + 300 * i, 200), (2, 1), (40, 60), n) for i in range(3)]


def test_missed_target_coasts_and_keeps_id():
    n = 40
    targets = three_targets(n)
    trk = ByteTrackTracker(W, H)  # max_time_lost = 30
    seen = []
    for k in range(n):
        missing = 20 <= k < 25
        boxes = [t[k] for i, t in enumerate(targets) if not (i == 0 and missing)]
        res = step(trk, boxes)
        assert len(res) == (2 if missing else 3)
        if not missing:
            seen.append(res.ids[res.det_index == 0].item())
        else:
            lost = trk.tracks.state[trk.tracks.id == 1]
            assert lost.tolist() == [TrackState.LOST]
    assert set(seen) == {1}


def test_lost_track_terminated_after_max_time_lost():
    trk = ByteTrackTracker(W, H, max_time_lost=5)
    targets = three_targets(30)
    for k in range(30):
        boxes = [t[k] for i, t in enumerate(targets) if not (i == 0 and k >= 10)]  # target 0 last seen frame 10
        res = step(trk, boxes)
        frame = k + 1
        alive = 1 in trk.tracks.id.tolist()
        if frame <= 15:
            assert alive, frame
        else:
            assert not alive, frame
        if frame == 16:
            rec = res.record[UNMATCHED_TRACK]
            row = rec.track_id.tolist().index(1)
            assert rec.actions[row] == UnmatchedTrackAction.TERMINATE
            assert rec.features[row, F.TIME_SINCE_UPDATE] == 6
    assert trk.tracks.id.tolist() == [2, 3]


def test_reappearing_after_long_absence_gets_new_id():
    trk = ByteTrackTracker(W, H, max_time_lost=5)
    box = linear_boxes((300, 300), (1, 0), (50, 50), 45)
    out = {}
    for k in range(45):
        res = step(trk, box[k:k + 1] if not 10 <= k < 30 else [])
        out[k + 1] = res.ids.tolist()
    assert all(out[f] == [1] for f in range(1, 11))
    assert all(out[f] == [] for f in range(11, 31))
    assert out[31] == []  # new track is tentative on its first frame
    assert all(out[f] == [2] for f in range(32, 46))  # a new id, then kept


def test_low_score_detection_matched_in_second_stage():
    box = linear_boxes((300, 300), (2, 0), (50, 50), 15)
    trk = ByteTrackTracker(W, H)
    for k in range(10):
        step(trk, box[k:k + 1], [0.9])
    res = step(trk, box[10:11], [0.3])  # low_thresh 0.1 < 0.3 < high_thresh 0.5
    assert res.ids.tolist() == [1] and res.scores.tolist() == [0.3]
    rec = res.record[MATCHED]
    assert len(rec) == 1 and rec.features[0, F.STAGE] == 2
    assert rec.features[0, F.DET_SCORE] == pytest.approx(0.3)
    # below low_thresh: never associated, the track coasts and the detection is rejected
    res = step(trk, box[11:12], [0.05])
    assert len(res) == 0 and len(res.record[MATCHED]) == 0
    assert res.record[UNMATCHED_TRACK].actions.tolist() == [UnmatchedTrackAction.COAST]
    assert res.record[UNMATCHED_DETECTION].actions.tolist() == [UnmatchedDetectionAction.REJECT]
    res = step(trk, box[12:13], [0.9])
    assert res.ids.tolist() == [1]
    # a low-score detection of no track starts nothing
    res = step(trk, [[900, 500, 950, 550]], [0.3])
    assert res.record[UNMATCHED_DETECTION].actions.tolist() == [UnmatchedDetectionAction.REJECT]
    assert trk.tracks.id.tolist() == [1]


def test_empty_frames():
    trk = ByteTrackTracker(W, H)
    res = trk.step(np.zeros((0, 4)), np.zeros(0))
    assert len(res) == 0 and res.boxes.shape == (0, 4)
    for kind in (MATCHED, UNMATCHED_TRACK, UNMATCHED_DETECTION):
        assert res.record[kind].features.shape == (0, F.NUM_FEATURES)
    step(trk, [[10, 10, 50, 50], [100, 100, 150, 150]])
    step(trk, [[10, 10, 50, 50], [100, 100, 150, 150]])
    res = trk.step([], [])
    assert len(res) == 0 and len(trk.tracks) == 2
    assert res.record[UNMATCHED_TRACK].features[:, F.BOX_IOU].tolist() == [0.0, 0.0]
    res = step(trk, [[10, 10, 50, 50], [100, 100, 150, 150]])
    assert res.ids.tolist() == [1, 2]


def test_300_detections():
    rng = np.random.default_rng(3)
    xy = rng.uniform(0, [1880, 1040], size=(300, 2))
    wh = rng.uniform(10, 40, size=(300, 2))
    scores = rng.uniform(0.6, 1.0, 300)
    trk = ByteTrackTracker(1920, 1080)
    for k in range(3):
        boxes = np.concatenate([xy + k, xy + k + wh], axis=1)
        res = trk.step(boxes, scores)
        assert res.boxes.shape == (len(res), 4) and res.ids.shape == (len(res),)
        assert len(res) == 300 and len(set(res.ids.tolist())) == 300
    assert res.record[MATCHED].features.shape == (300, F.NUM_FEATURES)
    assert len(trk.tracks) == 300


def test_boxes_partly_outside_image():
    box = linear_boxes((40, 300), (-4, 0), (60, 40), 30)  # leaves through the left border
    trk = ByteTrackTracker(W, H)
    for k in range(30):
        res = step(trk, box[k:k + 1])
        assert res.ids.tolist() == [1]
        if k:
            f = res.record[MATCHED].features[0]
            assert f[F.BORDER_DIST] == pytest.approx(box[k, 0] / min(W, H))
    assert box[-1, 0] < 0 and f[F.BORDER_DIST] < 0


def test_custom_policy_rejecting_detections_starts_nothing():
    class RejectAll:
        calls = []

        def decide(self, kind, features):
            self.calls.append(kind)
            return np.full(features.shape[0], UnmatchedDetectionAction.REJECT)

    gt, dets = grid_scene(n_targets=5, n_frames=10)
    policy = RejectAll()
    trk = Tracker(W, H, policy, config=PLAIN)
    out = run_tracker(trk, [(b, np.full(5, 0.9)) for b in dets])
    assert len(out) == 0 and len(trk.tracks) == 0 and set(policy.calls) == {UNMATCHED_DETECTION}
    # keep-everything policy in the same tracker class: tracks start and persist
    out = run_tracker(Tracker(W, H, ConstantPolicy(), config=PLAIN), [(b, np.full(5, 0.9)) for b in dets])
    assert out.ids.tolist() == [1, 2, 3, 4, 5] and len(out) == 50


def test_policy_that_terminates_on_first_miss_and_ignores():
    box = linear_boxes((300, 300), (2, 0), (50, 50), 10)
    policy = ByteTrackPolicy(max_time_lost=0)
    trk = Tracker(W, H, policy, config=PLAIN)
    ids = [step(trk, box[k:k + 1] if k != 4 else []).ids.tolist() for k in range(10)]
    assert ids[:4] == [[1]] * 4 and ids[4] == [] and ids[5] == [] and ids[6:] == [[2]] * 4
    # IGNORE_DETECTION on every pair: the track coasts (asked about as unmatched) and the detection is dropped
    trk = Tracker(W, H, ConstantPolicy(matched=MatchedAction.IGNORE_DETECTION), config=PLAIN)
    step(trk, box[:1])
    res = step(trk, box[1:2])
    assert len(res) == 0 and res.record[MATCHED].actions.tolist() == [MatchedAction.IGNORE_DETECTION]
    assert res.record[UNMATCHED_TRACK].track_id.tolist() == [1]
    assert len(res.record[UNMATCHED_DETECTION]) == 0 and trk.tracks.state.tolist() == [TrackState.LOST]


def test_bad_policy_and_inputs_raise():
    class Bad:
        def decide(self, kind, features):
            return np.full(features.shape[0], 7)

    with pytest.raises(ValueError, match="unmatched_detection"):
        step(Tracker(W, H, Bad(), config=PLAIN), [[0, 0, 10, 10]])
    trk = ByteTrackTracker(W, H)
    with pytest.raises(ValueError, match="NaN"):
        trk.step([[0, 0, np.nan, 10]], [0.9])
    with pytest.raises(ValueError, match="x2 < x1"):
        trk.step([[10, 0, 0, 10]], [0.9])
    with pytest.raises(ValueError, match="scores"):
        trk.step([[0, 0, 10, 10]], [0.9, 0.8])


def test_decision_record_features():
    box = linear_boxes((300, 300), (3, 1), (50, 70), 20)
    other = np.array([[320, 330, 380, 400]])  # overlaps the target's first box (crowding)
    trk = ByteTrackTracker(W, H)
    res = step(trk, np.concatenate([box[:1], other]))
    rec = res.record[UNMATCHED_DETECTION]
    assert rec.actions.tolist() == [UnmatchedDetectionAction.START] * 2 and rec.track_id.tolist() == [1, 2]
    assert rec.features[:, F.CROWDING].tolist() == [1.0, 1.0]
    assert rec.features[:, F.MASK_IOU].tolist() == [-1.0, -1.0] and rec.features[:, F.HAS_MASK].sum() == 0
    assert np.isnan(rec.track_box).all()
    step(trk, box[1:2])  # track 2 coasts once, then stays missing (LOST)
    for k in range(2, 8):
        res = step(trk, box[k:k + 1])
        m = res.record[MATCHED]
        assert m.track_id.tolist() == [1] and m.det_index.tolist() == [0]
        expected = box_iou(f64(box[k:k + 1]), m.track_box).item()
        assert m.features[0, F.BOX_IOU] == pytest.approx(expected) and expected > 0.8
        assert m.features[0, F.TRACK_AGE] == k
        assert m.features[0, F.HIT_STREAK] == k and m.features[0, F.HITS] == k
        assert m.features[0, F.TIME_SINCE_UPDATE] == 1 and m.features[0, F.IS_TRACKED] == 1
        assert m.features[0, F.STAGE] == 1
        assert m.features[0, F.DET_SCORE] == pytest.approx(0.9)
        u = res.record[UNMATCHED_TRACK]
        assert u.track_id.tolist() == [2] and u.features[0, F.TIME_SINCE_UPDATE] == k
        assert u.features[0, F.IS_LOST] == 1 and u.features[0, F.HIT_STREAK] == 0
    # target 1 coasting: frames-since-seen counts up and uncertainty grows
    tsu, unc = [], []
    for k in range(8, 12):
        res = step(trk, [])
        u = res.record[UNMATCHED_TRACK]
        row = u.track_id.tolist().index(1)
        tsu.append(u.features[row, F.TIME_SINCE_UPDATE])
        unc.append(u.features[row, F.UNCERTAINTY])
    assert tsu == [1, 2, 3, 4] and all(b > a for a, b in zip(unc, unc[1:]))
    res = step(trk, box[12:13])
    assert res.ids.tolist() == [1] and res.record[MATCHED].features[0, F.TIME_SINCE_UPDATE] == 5
    assert len(F.FEATURE_NAMES) == F.NUM_FEATURES == 16 and F.FEATURE_NAMES[F.BOX_IOU] == "BOX_IOU"


def test_masks_feature_and_mask_cost():
    box = linear_boxes((300, 300), (2, 0), (40, 40), 6)
    full = np.ones((1, 16, 16), bool)
    trk = Tracker(W, H, ByteTrackPolicy(), config=dataclasses.replace(PLAIN, two_stage=True, match_iou=0.2,
                                                                 mask_weight=0.5, fuse_score=True))
    for k in range(6):
        res = step(trk, box[k:k + 1], masks=full)
        assert res.ids.tolist() == [1]
    m = res.record[MATCHED]
    assert m.features[0, F.HAS_MASK] == 1
    iou = m.features[0, F.BOX_IOU]
    assert m.features[0, F.MASK_IOU] == pytest.approx(iou, abs=2 / 32)
    # a mask on the wrong half drops the mask IoU to 0 while the box IoU stays high
    left = np.zeros((1, 16, 16), bool)
    left[:, :, :8] = True
    trk2 = Tracker(W, H, ByteTrackPolicy())
    step(trk2, [[0, 0, 40, 40]], masks=left)
    res = step(trk2, [[0, 0, 40, 40]], masks=~left)
    assert res.record[MATCHED].features[0, F.MASK_IOU] == 0.0
    assert res.record[MATCHED].features[0, F.BOX_IOU] == pytest.approx(1.0)


def test_detections_from_tracks_round_trip():
    dets = Tracks(frame=[1, 1, 3], id=[-1, -1, -1], xywh=[[0, 0, 10, 10], [50, 50, 10, 20], [1, 0, 10, 10]],
                  score=[0.9, 0.8, 0.7])
    frames = detections_from_tracks(dets)
    assert len(frames) == 3 and frames[1][0].shape == (0, 4)
    assert frames[0][0].tolist() == [[0, 0, 10, 10], [50, 50, 60, 70]] and frames[2][1].tolist() == [0.7]
    records = []
    out = run_tracker(Tracker(W, H, ConstantPolicy(), config=PLAIN), frames, records=records)
    assert len(records) == 3 and [r.frame for r in records] == [1, 2, 3]
    assert out.frame.tolist() == [1, 1, 3] and out.id.tolist() == [1, 2, 1]
    assert np.allclose(out.xywh[:2], dets.xywh[:2])
    assert math.isclose(out.score[2], 0.7)


# -------------------------------------------------------------------------------------------------
# the IoU's two paths and the assignment's components
# -------------------------------------------------------------------------------------------------
def test_box_iou_sparse_path_equals_the_dense_path_and_the_formula(monkeypatch):
    rng = np.random.default_rng(5)
    for n, m in ((3, 4), (10, 12), (60, 50), (0, 3)):  # 60 x 50 pairs take the sparse path
        a = rng.uniform(0, 400, (n, 4))
        a[:, 2:] = a[:, :2] + rng.uniform(-5, 60, (n, 2)).clip(0)  # some zero-size boxes
        b = rng.uniform(0, 400, (m, 4))
        b[:, 2:] = b[:, :2] + rng.uniform(-5, 60, (m, 2)).clip(0)
        b[:min(n, m, 3)] = a[:min(n, m, 3)]
        got = box_iou(a, b)
        with monkeypatch.context() as mp:
            mp.setattr(association, "SPARSE_IOU_PAIRS", 10**9)       # every size through the dense path
            assert np.array_equal(box_iou(a, b), got)
        for i in range(n):                                          # the definition, pair by pair
            for j in range(m):
                iw = max(min(a[i, 2], b[j, 2]) - max(a[i, 0], b[j, 0]), 0)
                ih = max(min(a[i, 3], b[j, 3]) - max(a[i, 1], b[j, 1]), 0)
                union = np.prod(a[i, 2:] - a[i, :2]) + np.prod(b[j, 2:] - b[j, :2]) - iw * ih
                assert got[i, j] == pytest.approx(iw * ih / union if union > 0 else 0.0, abs=1e-12)


def test_linear_assignment_components_match_the_full_problem():
    """The solver sees only the rows that compete for columns; the matching is the full problem's."""
    rng = np.random.default_rng(2)
    for _ in range(50):
        n, m = rng.integers(1, 12, size=2)
        cost = rng.uniform(0, 1, (n, m))
        cost[rng.uniform(size=(n, m)) < 0.7] = np.inf  # sparse: many lone pairs
        matches, ur, uc = linear_assignment(cost, threshold=0.8)
        allowed = cost <= 0.8
        r, c = linear_sum_assignment(np.where(allowed, cost, 1e6))
        keep = allowed[r, c]
        assert len(matches) == keep.sum()
        assert cost[matches[:, 0], matches[:, 1]].sum() == pytest.approx(cost[r[keep], c[keep]].sum())
        assert np.all(np.diff(matches[:, 0]) > 0) and len(set(matches[:, 1])) == len(matches)
        assert sorted([*matches[:, 0], *ur]) == list(range(n)) and sorted([*matches[:, 1], *uc]) == list(range(m))


# -------------------------------------------------------------------------------------------------
# Tracker.decisions: the frame as a generator
# -------------------------------------------------------------------------------------------------
class MixedPolicy:
    """Every action of every kind occurs, as a function of exact feature values (integers, scores)."""

    tracker_config = ByteTrackPolicy().tracker_config

    def decide(self, kind, features):
        if kind == MATCHED:
            out = np.floor(features[:, F.DET_SCORE] * 1000) % 5 == 0              # IGNORE_DETECTION
        elif kind == UNMATCHED_TRACK:
            out = (features[:, F.TRACK_AGE] % 4 == 3) | (features[:, F.TIME_SINCE_UPDATE] > 4)  # TERMINATE
        else:
            out = features[:, F.DET_SCORE] < 0.55                                   # REJECT
        return out.astype(np.int64)


def noisy_frames(n_targets=12, n_frames=40, seed=4):
    """Grid targets with misses, low scores and a false positive now and then; ``(boxes, scores)`` per frame."""
    rng = np.random.default_rng(seed)
    _, dets = grid_scene(n_targets=n_targets, n_frames=n_frames, noise=1.0, seed=seed)
    frames = []
    for k, boxes in enumerate(dets):
        keep = rng.uniform(size=len(boxes)) > 0.15
        boxes, scores = boxes[keep], rng.uniform(0.3, 1.0, keep.sum())
        if k % 3 == 0:
            xy = rng.uniform(0, [W - 60, H - 60])
            boxes = np.concatenate([boxes, [[*xy, *(xy + 40)]]])
            scores = np.concatenate([scores, [rng.uniform(0.4, 0.9)]])
        if k in (10, 11):
            boxes, scores = boxes[:0], scores[:0]  # empty frames in the middle
        frames.append((boxes, scores))
    return frames


def assert_same_result(a, b):
    assert a.frame == b.frame
    for name in ("ids", "boxes", "scores", "det_index"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype and np.array_equal(x, y), name
    for kind in (MATCHED, UNMATCHED_TRACK, UNMATCHED_DETECTION):
        da, db = a.record[kind], b.record[kind]
        for name in ("features", "actions", "track_id", "det_index"):
            x, y = getattr(da, name), getattr(db, name)
            assert x.dtype == y.dtype and np.array_equal(x, y), (kind, name)
        assert np.array_equal(da.track_box, db.track_box, equal_nan=True)


def test_decisions_generator_gives_the_same_frames_as_step():
    policy = MixedPolicy()
    by_step, by_gen = Tracker(W, H, policy, config=PLAIN), Tracker(W, H, policy, config=PLAIN)
    seen = {kind: 0 for kind in (MATCHED, UNMATCHED_TRACK, UNMATCHED_DETECTION)}
    for boxes, scores in noisy_frames():
        expected = by_step.step(boxes, scores)
        gen = by_gen.decisions(boxes, scores)
        kinds, actions = [], None
        while True:
            try:
                pending = next(gen) if actions is None else gen.send(actions)
            except StopIteration as done:
                result = done.value
                break
            kinds.append(pending.kind)
            n = len(pending)
            assert n > 0 and pending.features.shape == (n, F.NUM_FEATURES) and pending.features.dtype == np.float64
            assert pending.track_id.dtype == pending.det_index.dtype == np.int64
            assert pending.track_box.shape == (n, 4) and pending.track_box.dtype == np.float64
            assert pending.track_id.shape == pending.det_index.shape == (n,)
            if pending.kind == MATCHED:
                assert (pending.track_id > 0).all() and (pending.det_index >= 0).all()
            elif pending.kind == UNMATCHED_TRACK:
                assert (pending.track_id > 0).all() and (pending.det_index == -1).all()
                assert set(pending.track_id.tolist()) <= set(by_gen.tracks.id.tolist())
            else:
                assert (pending.track_id == -1).all() and (pending.det_index >= 0).all()
            actions = policy.decide(pending.kind, pending.features)
            seen[pending.kind] += int((actions == 1).sum())
        # the non-empty kinds, in the tracker's order
        nonempty = [k for k in (MATCHED, UNMATCHED_TRACK, UNMATCHED_DETECTION) if len(expected.record[k])]
        assert kinds == nonempty
        assert_same_result(result, expected)
        assert np.array_equal(by_gen.tracks.id, by_step.tracks.id) and by_gen.next_id == by_step.next_id
    assert all(seen.values()), seen  # IGNORE_DETECTION, TERMINATE and REJECT all happened


def test_decisions_empty_frame_yields_nothing():
    trk = ByteTrackTracker(W, H)
    gen = trk.decisions(np.zeros((0, 4)), np.zeros(0))
    with pytest.raises(StopIteration) as done:
        next(gen)
    res = done.value.value
    assert res.frame == 1 and trk.frame_id == 1 and len(res) == 0 and len(res.record[MATCHED]) == 0
    assert step(trk, [], []).frame == 2  # the same through step
    # with tracks but no detections: only the unmatched tracks are asked about
    trk = ByteTrackTracker(W, H)
    step(trk, [[10, 10, 50, 50]])
    gen = trk.decisions([], [])
    pending = next(gen)
    assert pending.kind == UNMATCHED_TRACK and pending.track_id.tolist() == [1] and pending.det_index.tolist() == [-1]
    with pytest.raises(StopIteration) as done:
        gen.send(np.array([UnmatchedTrackAction.COAST]))
    assert done.value.value.frame == 2 and trk.tracks.state.tolist() == [TrackState.LOST]


def test_decisions_bad_answers_and_abandoned_frames():
    trk = ByteTrackTracker(W, H)
    step(trk, [[10, 10, 50, 50]])
    before = (trk.frame_id, trk.next_id, trk.tracks.mean.copy())
    # inputs are checked when the generator is made
    with pytest.raises(ValueError, match="NaN"):
        trk.decisions([[0, 0, np.nan, 1]], [0.9])
    gen = trk.decisions([[11, 10, 51, 50]], [0.9])
    assert next(gen).kind == MATCHED
    with pytest.raises(ValueError, match="matched"):
        gen.send(np.array([5]))
    gen = trk.decisions([[11, 10, 51, 50]], [0.9])
    next(gen)
    with pytest.raises(ValueError, match=r"generator\.send"):
        next(gen)
    # a frame dropped half-way leaves the tracker as it was
    gen = trk.decisions([[11, 10, 51, 50]], [0.9])
    next(gen)
    gen.close()
    assert (trk.frame_id, trk.next_id) == before[:2] and np.array_equal(trk.tracks.mean, before[2])
    # a frame answered after the tracker moved on is refused
    stale = trk.decisions([[11, 10, 51, 50]], [0.9])
    next(stale)
    res = step(trk, [[12, 10, 52, 50]])
    assert res.ids.tolist() == [1] and res.frame == 2
    with pytest.raises(RuntimeError, match="moved on"):
        stale.send([MatchedAction.UPDATE])
    assert trk.frame_id == 2


# -------------------------------------------------------------------------------------------------
# defined behaviours
# -------------------------------------------------------------------------------------------------
def test_empty_frame_mid_sequence_tracks_coast_then_resume():
    boxes = [[10, 10, 50, 50], [300, 100, 360, 170]]
    trk = ByteTrackTracker(W, H)
    for _ in range(3):
        step(trk, boxes)
    res = step(trk, [])
    assert len(res) == 0 and res.record[MATCHED].features.shape == (0, F.NUM_FEATURES)
    u = res.record[UNMATCHED_TRACK]
    assert u.track_id.tolist() == [1, 2] and u.actions.tolist() == [UnmatchedTrackAction.COAST] * 2
    assert u.features[:, F.CROWDING].tolist() == [0.0, 0.0] and u.features[:, F.DET_SCORE].tolist() == [0.0, 0.0]
    assert trk.tracks.state.tolist() == [TrackState.LOST] * 2 and len(res.record[UNMATCHED_DETECTION]) == 0
    res = step(trk, boxes)
    assert res.ids.tolist() == [1, 2] and trk.tracks.state.tolist() == [TrackState.TRACKED] * 2
    assert res.record[MATCHED].features[:, F.TIME_SINCE_UPDATE].tolist() == [2.0, 2.0]


def test_500_moving_detections():
    rng = np.random.default_rng(7)
    n = 500
    xy = rng.uniform(0, [1880, 1040], size=(n, 2))
    wh = rng.uniform(15, 40, size=(n, 2))
    vel = rng.uniform(-2, 2, size=(n, 2))
    trk = ByteTrackTracker(1920, 1080)
    for k in range(6):
        c = xy + k * vel + rng.normal(0, 0.5, (n, 2))
        boxes = np.concatenate([c, c + wh], axis=1)
        scores = rng.uniform(0.6, 1.0, n)
        res = trk.step(boxes, scores)
        ids = res.ids.tolist()
        assert len(set(ids)) == len(ids) and len(set(res.det_index.tolist())) == len(ids)
        assert len(res) > 0.9 * n  # a few overlapping pairs may swap or miss, not more
        assert np.isfinite(res.boxes).all()
        # each output box (Kalman posterior) is near the detection it took
        det = boxes[res.det_index]
        assert np.abs(res.boxes - det).max() < 5.0
        assert (box_iou(res.boxes, det).diagonal() > 0.7).all()
    assert res.record[MATCHED].features.shape[0] >= 0.9 * n and len(trk.tracks) < 1.1 * n


@pytest.mark.parametrize("missed", [1, 3, 5])
def test_target_missed_up_to_max_time_lost_keeps_its_id(missed):
    """Missed for ``missed <= max_time_lost`` frames: the LOST track is matched again (ByteTrack's first
    stage takes LOST tracks), same id; the Kalman prediction carries it along while it is missed."""
    trk = ByteTrackTracker(W, H, max_time_lost=5)
    box = linear_boxes((300, 300), (3, 1), (50, 50), 30)
    other = linear_boxes((800, 200), (-2, 0), (60, 40), 30)
    for k in range(30):
        gone = 10 <= k < 10 + missed
        res = step(trk, np.stack([other[k]]) if gone else np.stack([other[k], box[k]]))
        ids = dict(zip(res.det_index.tolist(), res.ids.tolist()))
        if gone:  # the target (id 2) is LOST, the other one (id 1) goes on
            assert ids == {0: 1} and trk.tracks.state[trk.tracks.id == 2].tolist() == [TrackState.LOST]
        else:
            assert ids == {0: 1, 1: 2}, k
    assert trk.next_id == 3


def test_target_missed_longer_than_max_time_lost_gets_a_new_id():
    trk = ByteTrackTracker(W, H, max_time_lost=5)
    box = linear_boxes((300, 300), (0, 0), (50, 50), 30)  # static: it would match again if kept
    out = []
    for k in range(30):
        res = step(trk, [] if 10 <= k < 16 else box[k:k + 1])
        out.append(res.ids.tolist())
        if k == 15:  # 6th missed frame: TIME_SINCE_UPDATE 6 > 5
            assert res.record[UNMATCHED_TRACK].actions.tolist() == [UnmatchedTrackAction.TERMINATE]
    assert out[9] == [1] and out[16] == [] and out[17:] == [[2]] * 13  # new id, tentative on its first frame


def test_box_wholly_outside_the_image_is_tracked_as_given():
    """Boxes are never clipped: a box wholly outside the image is associated and tracked like any other;
    its BORDER_DIST is below -w / min(W, H) (here the box's right edge is 20 px left of the image)."""
    box = linear_boxes((-100, 300), (-2, 0), (80, 40), 10)  # x2 from -20 to -38
    trk = ByteTrackTracker(W, H)
    for k in range(10):
        res = step(trk, box[k:k + 1])
        assert res.ids.tolist() == [1]
        rec = res.record[MATCHED] if k else res.record[UNMATCHED_DETECTION]
        assert rec.features[0, F.BORDER_DIST] == pytest.approx(box[k, 0] / min(W, H))
        assert rec.features[0, F.BORDER_DIST] < -80 / min(W, H)
        assert np.abs(res.boxes - box[k]).max() < 2.0
    # the track coasting further out keeps a negative border distance as an unmatched track
    res = step(trk, [])
    assert res.record[UNMATCHED_TRACK].features[0, F.BORDER_DIST] < -80 / min(W, H)


def test_degenerate_boxes_do_not_break_the_filter():
    """Zero-width / zero-height boxes are accepted; with match_iou 0 they are even matched (IoU 0 is then
    enough) and the Kalman update stays finite (the noise model floors the size at MIN_NOISE_SIZE)."""
    trk = Tracker(W, H, ConstantPolicy(), config=dataclasses.replace(PLAIN, match_iou=0.0, min_hits=1))
    for k in range(5):
        res = step(trk, [[100 + k, 100, 100 + k, 140], [300, 200 + k, 340, 200 + k]])
        assert res.ids.tolist() == [1, 2] and np.isfinite(res.boxes).all()
        assert np.isfinite(trk.tracks.cov).all()


def test_malformed_inputs_name_the_problem():
    trk = ByteTrackTracker(W, H)
    with pytest.raises(ValueError, match=r"boxes_xyxy row 1 holds NaN"):
        trk.step([[0, 0, 10, 10], [0, np.nan, 10, 10]], [0.9, 0.9])
    with pytest.raises(ValueError, match=r"boxes_xyxy row 0 holds NaN or inf"):
        trk.step([[0, 0, np.inf, 10]], [0.9])
    with pytest.raises(ValueError, match=r"scores hold NaN or inf \(row 1"):
        trk.step([[0, 0, 10, 10], [20, 0, 30, 10]], [0.9, np.nan])
    with pytest.raises(ValueError, match=r"box row 1 has x2 < x1 or y2 < y1"):
        trk.step([[0, 0, 10, 10], [0, 10, 10, 0]], [0.9, 0.9])
    with pytest.raises(ValueError, match=r"boxes_xyxy has shape \(4,\)"):
        trk.step([0, 0, 10, 10], [0.9])
    with pytest.raises(ValueError, match=r"scores has shape \(2,\), expected \(1,\)"):
        trk.step([[0, 0, 10, 10]], [0.9, 0.8])
    with pytest.raises(ValueError, match="boxes_xyxy is not an array of numbers"):
        trk.step([["a", 0, 10, 10]], [0.9])
    with pytest.raises(ValueError, match=r"masks has shape \(2, 8, 8\), expected \[1, M, M\]"):
        trk.step([[0, 0, 10, 10]], [0.9], np.ones((2, 8, 8), bool))
    assert trk.frame_id == 0  # nothing was processed
    trk.step([[0, 0, 10, 10]], [0.9], np.ones((1, 8, 8), bool))
    with pytest.raises(ValueError, match="same mask size"):
        trk.step([[0, 0, 10, 10]], [0.9], np.ones((1, 16, 16), bool))


def test_outputs_are_numpy_and_the_tracks_a_snapshot():
    frames = noisy_frames(n_frames=15)
    a = Tracker(W, H, MixedPolicy(), config=PLAIN)
    for boxes, scores in frames:
        res = a.step(boxes, scores)
        assert res.ids.dtype == res.det_index.dtype == np.int64
        assert res.boxes.dtype == res.scores.dtype == np.float64 and res.xywh.shape == res.boxes.shape
        for kind in (MATCHED, UNMATCHED_TRACK, UNMATCHED_DETECTION):
            rec = res.record[kind]
            assert rec.features.dtype == np.float64 and rec.actions.dtype == rec.track_id.dtype == np.int64
    table = a.tracks
    assert table.mean.dtype == table.cov.dtype == np.float64 and table.id.dtype == np.int64
    # the table is a snapshot; assigning one replaces the tracker's tracks (with a copy)
    ids = table.id.copy()
    a.step(*frames[0])
    assert np.array_equal(table.id, ids)
    a.tracks = table.select(table.id == table.id[0])
    assert a.tracks.id.tolist() == [ids[0]]
    a.tracks.state[:] = TrackState.REMOVED  # changing the snapshot does not change the tracker
    assert a._tracks.state.tolist() != [TrackState.REMOVED]


def test_array_like_inputs_are_read_as_numpy_without_warnings():
    """Detections may come as lists or CPU tensors (the benchmark's synthetic frames are tensors): read once, as
    float64 numpy, with no DeprecationWarning from torch's ``__array__``."""
    boxes = [[10.0, 10.0, 50.0, 50.0], [100.0, 100.0, 150.0, 150.0]]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        a = [ByteTrackTracker(W, H).step(torch.tensor(boxes, dtype=dt), torch.tensor([0.9, 0.8], dtype=dt))
             for dt in (torch.float32, torch.float64)]
    b = ByteTrackTracker(W, H).step(boxes, [0.9, 0.8])
    assert_same_result(a[1], b)
    assert a[0].boxes.dtype == np.float64 and np.allclose(a[0].boxes, b.boxes)


def test_check_actions_is_the_one_check_of_a_policy_answer():
    assert check_actions(MATCHED, np.array([0, 1]), 2).tolist() == [0, 1]
    assert check_actions(MATCHED, [True, False], 2).dtype == np.int64  # lists and bools are integers
    assert check_actions(UNMATCHED_TRACK, 1, 1).tolist() == [1]        # one value for one row
    actions = np.array([1, 0], np.int32)
    checked = check_actions(UNMATCHED_DETECTION, actions, 2)
    assert checked.dtype == np.int64 and checked is not actions
    with pytest.raises(ValueError, match="float64 actions, expected integers"):
        check_actions(MATCHED, np.array([0.0, 1.0]), 2)
    with pytest.raises(ValueError, match=r"shape \(3,\), expected \(2,\)"):
        check_actions(MATCHED, [0, 1, 1], 2)
    with pytest.raises(ValueError, match=r"outside \{COAST=0, TERMINATE=1\}"):
        check_actions(UNMATCHED_TRACK, [0, -1], 2)
    with pytest.raises(ValueError, match="unknown decision kind"):
        check_actions("birth", [0], 1)
