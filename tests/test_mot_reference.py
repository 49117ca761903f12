"""The outside trackers (tracking_rl/mot/reference.py) on Roboflow's real `trackers` package."""
import inspect
import sys
import warnings

import numpy as np
import pytest
import torch

from envs.mot_scene import simulate
from tracking_rl.mot.detections import detect
from functools import partial

from tracking_rl.mot.reference import INSTALL, PEERS, run_peer, warp_boxes

trackers = pytest.importorskip("trackers", reason=f"needs `{INSTALL}`")
run_supervision_bytetrack = partial(run_peer, "supervision")


def _two_apart(n=20, score=0.9):
    """Two 40 x 40 boxes starting side by side and moving apart by 4 px/frame each."""
    frames, truth = [], []
    for k in range(n):
        a = [100.0 - 4 * k, 100.0, 140.0 - 4 * k, 140.0]
        b = [150.0 + 4 * k, 100.0, 190.0 + 4 * k, 140.0]
        frames.append((np.array([b, a]), np.array([score, score])))  # order not tied to the identity
        truth.append((a, b))
    return frames, truth


def test_no_arguments_builds_the_library_defaults():
    """Nothing is restated here: an empty ``task.peers.<name>`` is the class's own defaults."""
    frames, _ = _two_apart(12)
    for name, cls in PEERS.items():
        direct = getattr(trackers, cls)()
        res = run_peer(name, frames)
        import supervision as sv
        want = [direct.update(sv.Detections(xyxy=np.asarray(b, np.float32), confidence=np.asarray(s, np.float32)))
                for b, s in frames]
        assert len(res) == sum(int((np.asarray(w.tracker_id) >= 0).sum()) for w in want), name


def test_two_targets_moving_apart_keep_their_ids():
    frames, truth = _two_apart()
    res = run_supervision_bytetrack(frames)
    assert res.ids.tolist() == [1, 2]
    # confirmed on the 2nd consecutive match (minimum_consecutive_frames=2): rows from frame 2 on
    np.testing.assert_array_equal(np.bincount(res.frame, minlength=21)[1:], [0] + [2] * 19)
    for i in (1, 2):
        rows = res.select(res.id == i)
        which = 0 if rows.xyxy[0, 0] < 120 else 1
        want = np.array([truth[f - 1][which] for f in rows.frame])
        np.testing.assert_allclose(rows.xyxy, want, atol=1e-4)  # float32 inside the library
    np.testing.assert_allclose(res.score, 0.9, atol=1e-6)
    assert (np.diff(res.frame) >= 0).all()


def test_empty_frames():
    assert len(run_supervision_bytetrack([])) == 0
    empty = (np.zeros((0, 4)), np.zeros(0))
    out = run_supervision_bytetrack([empty] * 5)
    assert len(out) == 0 and out.xywh.shape == (0, 4)
    # a gap of 3 empty frames (< lost_track_buffer): no rows there, the ids survive it
    frames, _ = _two_apart(12)
    frames[5:8] = [empty] * 3
    res = run_supervision_bytetrack(frames)
    assert res.ids.tolist() == [1, 2]
    assert not np.isin(res.frame, [6, 7, 8]).any() and np.isin(res.frame, [9, 10, 11, 12]).sum() == 8


def test_torch_and_mapping_input():
    frames, _ = _two_apart(6)
    want = run_supervision_bytetrack(frames)
    got = run_supervision_bytetrack([{"boxes": torch.tensor(b), "scores": torch.tensor(s)} for b, s in frames])
    assert got.equals(want)


@pytest.mark.parametrize("m, first", [(1, 2), (2, 2), (3, 3), (5, 5)])
def test_activation_after_minimum_consecutive_frames(m, first):
    """The library confirms a tracklet on its ``minimum_consecutive_frames``-th consecutive match but never on
    the frame that spawned it."""
    frames, _ = _two_apart(10)
    res = run_supervision_bytetrack(frames, minimum_consecutive_frames=m)
    assert res.frame.min() == first
    assert len(res) == 2 * (10 - first + 1)


def test_low_scores_do_not_start_tracks_but_extend_them():
    frames, _ = _two_apart(10, score=0.65)  # >= high_conf_det_threshold 0.6, < track_activation_threshold 0.7
    assert len(run_supervision_bytetrack(frames)) == 0
    assert len(run_supervision_bytetrack(frames, track_activation_threshold=0.6)) == 2 * 9
    frames, _ = _two_apart(10)
    frames[4:] = [(b, np.full(2, 0.3)) for b, _ in frames[4:]]  # low scores: the second association stage
    res = run_supervision_bytetrack(frames)
    assert res.ids.tolist() == [1, 2] and len(res) == 2 * 9
    res = run_supervision_bytetrack(frames, minimum_consecutive_frames=6)  # not confirmed before the scores drop
    assert len(res) == 2 * 5 and res.frame.min() == 6


def test_runs_on_a_simulated_sequence_without_warnings():
    seq = detect(simulate({"frames": 40}, 1, 0), None, 0)[0]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = run_supervision_bytetrack(seq.frame_detections(), width=seq.width, height=seq.height)
    assert len(res) > 0 and res.id.min() >= 1 and 1 <= res.frame.min() and res.frame.max() <= 40
    assert len(res.ids) <= 3 * len(seq.gt.ids)
    assert set(res.columns()) == {"frame", "id", "xywh", "score", "category", "visibility"}


@pytest.mark.parametrize("name", list(PEERS))
def test_each_peer_keeps_two_identities_on_a_simulated_sequence(name):
    frames, truth = _two_apart(20)
    res = run_peer(name, frames)
    assert res.ids.tolist() == [1, 2], name
    for i in (1, 2):  # each id stays on one target, with that target's boxes
        rows = res.select(res.id == i)
        which = 0 if rows.xyxy[0, 0] < 120 else 1
        np.testing.assert_allclose(rows.xyxy, [truth[f - 1][which] for f in rows.frame], atol=1e-3)
    seq = detect(simulate({"frames": 40}, 1, 0), None, 0)[0]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = run_peer(name, seq.frame_detections())
    assert len(res) > 0 and res.id.min() >= 1 and res.frame.max() <= 40


def _similarity(k):
    """A camera path: drift, roll and zoom growing with the frame index."""
    th, sc = 0.02 * k, 1.0 + 0.01 * k
    c, s = sc * np.cos(th), sc * np.sin(th)
    return np.array([[c, -s, 3.0 * k], [s, c, -2.0 * k]])


def test_warp_boxes_round_trips_and_moves_the_centre():
    boxes = np.array([[10.0, 20.0, 50.0, 40.0], [0.0, 0.0, 4.0, 8.0]])
    a = _similarity(5)
    out = warp_boxes(boxes, a)
    np.testing.assert_allclose(warp_boxes(out, a, inverse=True), boxes, atol=1e-9)
    centre = np.array([30.0, 30.0])
    np.testing.assert_allclose((out[0, :2] + out[0, 2:]) / 2, a[:, :2] @ centre + a[:, 2], atol=1e-9)
    np.testing.assert_allclose(out[0, 2:] - out[0, :2], np.array([40.0, 20.0]) * 1.05, atol=1e-9)


@pytest.mark.parametrize("name", list(PEERS))
def test_cmc_truth_tracks_in_the_world_frame(name):
    """Detections seen through a moving camera with its cameras given: the same tracks as on the world-frame
    detections, mapped into each frame's image."""
    world, _ = _two_apart(20)
    cams = [_similarity(k) for k in range(20)]
    image = [(warp_boxes(b, a), s) for (b, s), a in zip(world, cams)]
    want = run_peer(name, world)
    got = run_peer(name, image, cameras=cams)
    assert got.frame.tolist() == want.frame.tolist() and got.id.tolist() == want.id.tolist()
    mapped = np.concatenate([warp_boxes(want.select(want.frame == f).xyxy, cams[f - 1]) for f in np.unique(want.frame)])
    np.testing.assert_allclose(got.xyxy, mapped, atol=1e-2)  # float32 inside the library


def test_missing_package_says_how_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "trackers", None)
    with pytest.raises(ImportError, match="pip install --no-deps trackers==2.6.1"):
        run_supervision_bytetrack([])
