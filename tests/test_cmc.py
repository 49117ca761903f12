"""Camera-motion compensation in the tracker (``task.association.cmc``, tracking_rl/tracking/cmc.py): the Kalman
predictions warped by the frame-to-frame camera motion before association, from the scene's stored camera
(``truth``) or estimated from the boxes (``boxes``); off (``none``) by default."""
import numpy as np
import pytest

from envs.config import ConfigError
from tracking_rl.data.sequence import Sequence
from tracking_rl.data.tracks import Tracks
from tracking_rl.experiment.validate import validate
from tracking_rl.mot.evaluation import association_config, make_tracker, run_tracker_on, score
from tracking_rl.mot.play import play_sequence
from tracking_rl.mot.sources import check_camera, eval_sequences
from tracking_rl.tracking import cmc as C
from tracking_rl.tracking.bytetrack import ByteTrackTracker

#: static targets: 100 x 100 px boxes spread over a 1280 x 720 image, each detected on every frame
WORLD = np.array([[100.0 + 220 * i, 120.0 + 260 * j, 200.0 + 220 * i, 220.0 + 260 * j]
                  for i in range(5) for j in range(2)])
SHIFT = np.array([7.0, -4.0])  # the camera's image drift per frame (px)


def _similarity(theta: float, scale: float, shift) -> np.ndarray:
    m = scale * np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])
    return np.concatenate([m, np.asarray(shift, np.float64)[:, None]], axis=1)


def _translation(t: int) -> np.ndarray:
    """The world-to-image transform of frame ``t`` (1-based) of a camera drifting ``SHIFT`` per frame."""
    return np.concatenate([np.eye(2), ((t - 1) * SHIFT)[:, None]], axis=1)


def _predicted_minus_detected(cmc: str, frames: int = 4) -> list[np.ndarray]:
    """Per frame from 2 on: the matched pairs' predicted boxes minus their detections, static targets seen by the
    drifting camera, ByteTrack rules."""
    tracker = ByteTrackTracker(1280, 720, cmc=cmc)
    scores = np.full(len(WORLD), 0.9)
    out = []
    for t in range(1, frames + 1):
        boxes = WORLD + np.tile((t - 1) * SHIFT, 2)
        res = tracker.step(boxes, scores, camera=_translation(t))
        if t > 1:
            m = res.record.matched
            assert len(m) == len(WORLD)
            out.append(m.track_box - boxes[m.det_index])
    return out


def test_truth_puts_the_predictions_of_static_targets_on_their_detections():
    for diff in _predicted_minus_detected("truth"):
        np.testing.assert_allclose(diff, 0.0, atol=1e-9)
    # without compensation the first prediction (zero velocity) is off by exactly the camera's shift
    off = _predicted_minus_detected("none")
    np.testing.assert_allclose(off[0], -np.tile(SHIFT, (len(WORLD), 2)), atol=1e-9)
    assert all(np.abs(d).max() > 1.0 for d in off)


def test_boxes_estimates_the_pure_translation_too():
    for diff in _predicted_minus_detected("boxes"):
        np.testing.assert_allclose(diff, 0.0, atol=1e-6)


def test_fit_similarity_recovers_a_known_transform():
    rng = np.random.default_rng(0)
    a = _similarity(0.03, 1.02, [6.0, -4.0])
    src = rng.uniform(0, 1000, (12, 2))
    np.testing.assert_allclose(C.fit_similarity(src, C.apply(a, src)), a, atol=1e-12)
    # composition and inverse: T_t T_(t-1)^-1 of two frames
    b = _similarity(-0.01, 0.99, [3.0, 2.0])
    np.testing.assert_allclose(C.frame_motion(b, C.compose(a, b)), a, atol=1e-12)


def test_boxes_recovers_a_known_similarity_from_matched_boxes_and_drops_an_outlier():
    rng = np.random.default_rng(1)
    a = _similarity(0.01, 1.01, [5.0, -3.0])
    centre = rng.uniform([100, 100], [1180, 620], (10, 2))
    size = rng.uniform(80, 120, (10, 2))
    pred = np.concatenate([centre - size / 2, centre + size / 2], axis=1)
    c2, s2 = C.apply(a, centre), 1.01 * size
    det = np.concatenate([c2 - s2 / 2, c2 + s2 / 2], axis=1)
    np.testing.assert_allclose(C.estimate_from_boxes(pred, det), a, atol=1e-9)
    # a mismatched pair (a target that moved 40 px on its own) is trimmed: the fit stays on the camera
    det[3] += np.array([40.0, 0.0, 40.0, 0.0])
    np.testing.assert_allclose(C.estimate_from_boxes(pred, det), a, atol=1e-9)
    # with jitter (1 px per coordinate) the estimate is within a pixel over the image
    noisy = det + rng.normal(0, 1.0, det.shape)
    est = C.estimate_from_boxes(pred, noisy)
    corners = np.array([[0.0, 0.0], [1280.0, 0.0], [0.0, 720.0], [1280.0, 720.0]])
    assert np.abs(C.apply(est, corners) - C.apply(a, corners)).max() < 1.5
    # too few pairs: the identity
    np.testing.assert_array_equal(C.estimate_from_boxes(pred[:2], det[:2]), np.eye(2, 3))


def test_the_warp_maps_centre_size_velocity_and_covariance():
    a = _similarity(np.pi / 2, 2.0, [10.0, 20.0])
    mean = np.array([[100.0, 50.0, 30.0, 40.0, 1.0, 2.0, 0.5, -0.5]])
    cov = np.eye(8)[None] * np.arange(1.0, 9.0)[None, :, None]
    m2, p2 = C.warp_state(mean, cov, a)
    np.testing.assert_allclose(m2, [[10 - 100.0, 20 + 200.0, 60.0, 80.0, -4.0, 2.0, 1.0, -1.0]], atol=1e-9)
    np.testing.assert_allclose(np.diag(p2[0]), [8.0, 4.0, 12.0, 16.0, 24.0, 20.0, 28.0, 32.0], atol=1e-9)


# ------------------------------------------------------------------ the whole stack, scene=uav_mot
def _bytetrack(compose, cmc: str, seed: int, count: int = 8) -> dict:
    cfg = compose("task=mot", "scene=uav_mot", f"task.association.cmc={cmc}")
    sequences = eval_sequences(cfg, count, seed)
    assert sequences[0].camera is not None and sequences[0].camera.shape == (100, 2, 3)
    preds, stats = run_tracker_on(cfg, "bytetrack", sequences, with_rewards=False)
    return score(sequences, preds, stats)


def test_truth_helps_bytetrack_on_uav_mot(compose):
    pytest.importorskip("trackeval")
    # checked over seeds 0, 50, 100, 200, 300 (8 sequences each): truth has the higher IDF1 and fewer ID switches
    # on every one (e.g. seed 200: IDF1 0.774 -> 0.780, IDSW 20 -> 12); boxes is not better than none there
    for seed in (0, 200):
        none, truth = _bytetrack(compose, "none", seed), _bytetrack(compose, "truth", seed)
        print(f"seed {seed}: none IDF1 {none['IDF1']:.4f} IDSW {none['IDSW']:.0f} | "
              f"truth IDF1 {truth['IDF1']:.4f} IDSW {truth['IDSW']:.0f}")
        assert truth["IDF1"] > none["IDF1"]
        assert truth["IDSW"] < none["IDSW"]


def test_off_and_a_static_camera_change_nothing(compose):
    cfg = compose("task=mot")  # scene=table4: a static camera (identity transforms)
    seq = eval_sequences(cfg, 1, 3)[0]
    base, _ = play_sequence(make_tracker(cfg, "bytetrack", seq.width, seq.height), seq)
    no_camera = Sequence(seq.name, seq.width, seq.height, seq.num_frames, seq.gt, seq.detections)
    again, _ = play_sequence(make_tracker(cfg, "bytetrack", seq.width, seq.height), no_camera)
    truth_cfg = compose("task=mot", "task.association.cmc=truth")
    truth, _ = play_sequence(make_tracker(truth_cfg, "bytetrack", seq.width, seq.height), seq)
    for other in (again, truth):
        for name in ("frame", "id", "xywh", "score"):
            np.testing.assert_array_equal(getattr(other, name), getattr(base, name))
    assert association_config(cfg.task).cmc == "none"


# ------------------------------------------------------------------ errors
def test_a_bad_value_is_rejected_naming_the_key(compose):
    cfg = compose("task=mot", "task.association.cmc=foo")
    with pytest.raises(ConfigError) as err:
        validate(cfg)
    assert str(err.value) == "task.association.cmc: expected one of none | boxes | truth, got 'foo'"
    with pytest.raises(ConfigError, match=r"^task\.association\.cmc: expected one of none \| boxes \| truth"):
        association_config(cfg.task)
    with pytest.raises(ValueError, match="TrackerConfig.cmc: expected one of none | boxes | truth, got 'foo'"):
        ByteTrackTracker(100, 100, cmc="foo")


def test_truth_without_a_camera_is_a_one_line_error(compose):
    seq = Sequence("disk", 200, 200, 2, Tracks.empty(),
                   Tracks(frame=np.array([1]), id=np.array([-1]), xywh=np.array([[10.0, 10, 20, 20]]),
                          score=np.array([0.9])))
    with pytest.raises(ValueError) as err:
        play_sequence(ByteTrackTracker(200, 200, cmc="truth"), seq)
    assert str(err.value).startswith("task.association.cmc=truth: frame 1 comes without the camera's transform")
    assert "\n" not in str(err.value)
    cfg = compose("task=mot", "data=mot17", "data.root=x", "task.association.cmc=truth")
    with pytest.raises(ConfigError) as err:
        check_camera(cfg)
    assert str(err.value).startswith("task.association.cmc: truth reads the simulator's stored camera")
    assert "\n" not in str(err.value)


def test_the_training_environment_passes_the_camera(compose):
    import torch

    from tracking_rl.mot.env import MOTDecisionEnv
    from tracking_rl.mot.evaluation import reward_config
    from tracking_rl.mot.sources import train_stream

    cfg = compose("task=mot", "scene=uav_mot", "task.association.cmc=truth")
    env = MOTDecisionEnv(train_stream(cfg, 0), 2, tracker_config=association_config(cfg.task),
                         reward=reward_config(cfg.task))
    td = env.reset()
    for _ in range(60):
        td = env.step(td.set("action", torch.zeros(2, dtype=torch.int64)))["next"]
    for play in env._plays:
        assert play.tracker.config.cmc == "truth" and play.frame > 1
        np.testing.assert_array_equal(play.tracker._camera, play.sequence.camera[play.tracker.frame_id - 1])


def test_the_outside_trackers_take_truth_and_refuse_boxes(compose):
    """tracker=sort | supervision | ocsort | botsort: truth tracks in the scene's world frame (a different result
    from none on a moving camera), boxes (our tracker's estimate from its own predictions) and truth on a sequence
    without a camera are one-line errors naming the key."""
    pytest.importorskip("trackers")
    seq = eval_sequences(compose("task=mot", "scene=uav_mot"), 1, 0)[0]
    none, _ = run_tracker_on(compose("task=mot", "scene=uav_mot"), "sort", [seq], with_rewards=False)
    truth, _ = run_tracker_on(compose("task=mot", "scene=uav_mot", "task.association.cmc=truth"), "sort", [seq],
                              with_rewards=False)
    assert not np.array_equal(none[seq.name].xywh, truth[seq.name].xywh) or len(none[seq.name]) != len(truth[seq.name])
    with pytest.raises(ConfigError) as err:
        run_tracker_on(compose("task=mot", "scene=uav_mot", "task.association.cmc=boxes"), "ocsort", [seq])
    assert str(err.value).startswith("task.association.cmc=boxes: the outside trackers (sort | supervision | ocsort "
                                     "| botsort) take none | truth")
    no_camera = Sequence(seq.name, seq.width, seq.height, seq.num_frames, seq.gt, seq.detections)
    with pytest.raises(ConfigError) as err:
        run_tracker_on(compose("task=mot", "task.association.cmc=truth"), "botsort", [no_camera])
    assert str(err.value).startswith(f"task.association.cmc=truth: sequence {seq.name} has no camera")
    assert "\n" not in str(err.value)
