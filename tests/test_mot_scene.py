"""The image-plane MOT scene (envs/mot_scene.py) and the noisy oracle detector (tracking_rl/mot/detections.py)."""
import numpy as np
import pytest
import torch

from envs.config import ConfigError
from envs.mot_scene import (
    MOTSceneConfig,
    box_visibility,
    occlusion_share,
    preset,
    simulate,
    simulate_batch,
)
from tracking_rl.mot.detections import (
    CLUTTER,
    DUPLICATE,
    FALSE_POSITIVE,
    TRUE,
    NoisyDetectorConfig,
    detect,
    detect_with_truth,
    detection_probability,
)

SMALL = {"frames": 60, "num_targets": 6}


def _centres(tracks):
    return tracks.xywh[:, :2] + tracks.xywh[:, 2:] / 2


def _per_id_steps(gt):
    """Centre displacements between consecutive rows of the same id (rows sorted by id, frame)."""
    order = np.lexsort((gt.frame, gt.id))
    ids, frames, c = gt.id[order], gt.frame[order], _centres(gt)[order]
    same = (ids[1:] == ids[:-1])
    return frames[1:][same] - frames[:-1][same], np.linalg.norm(c[1:] - c[:-1], axis=1)[same]


# --------------------------------------------------------------------------------------------- scene
def test_same_seed_same_output_and_different_seed_differs():
    a, b, c = (simulate_batch(SMALL, 3, s) for s in (7, 7, 8))
    for key in ("boxes", "ids", "visibility", "occluders"):
        assert torch.equal(getattr(a, key), getattr(b, key))
    assert not torch.equal(a.boxes, c.boxes)
    assert not torch.equal(a.boxes[0], a.boxes[1])  # sequences of a batch differ
    assert all(s.gt.equals(t.gt) for s, t in zip(simulate(SMALL, 3, 7), simulate(SMALL, 3, 7)))


def test_sequence_does_not_depend_on_batch_size():
    small, big = simulate_batch(SMALL, 2, 3), simulate_batch(SMALL, 5, 3)
    for key in ("boxes", "ids", "visibility", "occluders"):
        assert torch.equal(getattr(small, key), getattr(big, key)[:2])
    assert simulate(SMALL, 5, 3)[1].gt.equals(simulate(SMALL, 2, 3)[1].gt)


def test_sequence_fields():
    seq = simulate(None, 1, 0)[0]
    cfg = MOTSceneConfig()
    assert (seq.width, seq.height, seq.num_frames) == (1280, 720, 100)
    assert len(seq.detections) == 0
    gt = seq.gt
    assert gt.frame.min() == 1 and gt.frame.max() == 100
    assert (gt.category == 1).all()
    assert ((gt.visibility >= 0) & (gt.visibility <= 1)).all()
    np.testing.assert_array_equal(gt.score, (gt.visibility >= cfg.gt_min_visible).astype(float))
    assert (gt.score == 0).any() and (gt.score == 1).any()
    np.testing.assert_allclose(gt.xywh[:, 2:], 100.0)


def test_count_in_view_is_num_targets_and_every_row_overlaps_the_image():
    seq = simulate(None, 1, 1)[0]
    np.testing.assert_array_equal(np.bincount(seq.gt.frame)[1:], np.full(100, 10))
    x1, y1, x2, y2 = seq.gt.xyxy.T
    assert ((x2 > 0) & (x1 < 1280) & (y2 > 0) & (y1 < 720)).all()


def test_speed_is_speed_px_per_frame():
    gt = simulate({**SMALL, "speed_px": 7.5, "size_jitter": 0.3}, 2, 0)[0].gt
    dframe, dist = _per_id_steps(gt)
    assert len(dist) > 200
    assert (dframe == 1).all()  # a target is in every frame between its first and last
    np.testing.assert_allclose(dist, 7.5, atol=1e-9)


def test_ids_unique_never_reused_and_targets_enter_and_leave():
    for seq in simulate(None, 4, 5):
        gt = seq.gt
        assert gt.id.min() >= 1
        pairs = gt.frame * 10_000 + gt.id
        assert len(np.unique(pairs)) == len(gt)  # unique within a frame
        for i in gt.ids:  # one contiguous run of frames per id: an id never comes back
            f = gt.frame[gt.id == i]
            assert f.max() - f.min() + 1 == len(f)
        first = {i: gt.frame[gt.id == i].min() for i in gt.ids}
        last = {i: gt.frame[gt.id == i].max() for i in gt.ids}
        assert any(f > 1 for f in first.values()) and any(f < 100 for f in last.values())
        # new ids are larger than all earlier ones
        entered = sorted((first[i], i) for i in gt.ids if first[i] > 1)
        assert [i for _, i in entered] == sorted(i for _, i in entered)
        assert min(i for _, i in entered) == 11


def test_entering_and_leaving_boxes_reach_speed_px_into_the_image():
    cfg = MOTSceneConfig.from_dict({"occluders": {"count": 0}})
    gt = simulate(cfg, 3, 2)[0].gt
    x1, y1, x2, y2 = gt.xyxy.T
    depth = np.minimum.reduce([x2, 1280 - x1, y2, 720 - y1])  # how far the box reaches into the image
    for i in gt.ids:
        rows = np.nonzero(gt.id == i)[0]
        f = gt.frame[rows]
        if f.min() > 1:  # entered: its first box reaches speed_px into the image, partly outside
            assert depth[rows[np.argmin(f)]] <= 10.0 + 1e-9
            assert gt.visibility[rows[np.argmin(f)]] < 0.5
        if f.max() < 100:  # left: one more step of 10 px takes it out
            assert depth[rows[np.argmax(f)]] <= 10.0 + 1e-9
    outside = (x1 < -100 / 8) | (y1 < -100 / 8) | (x2 > 1280 + 100 / 8) | (y2 > 720 + 100 / 8)
    assert outside.sum() > 20
    assert (gt.visibility[outside] < 1).all()
    assert (gt.visibility[~outside & (x1 > 0) & (y1 > 0) & (x2 < 1280) & (y2 < 720)] == 1).all()


def _brute_force(boxes, occluders, width, height):
    """Per-pixel visible fraction: a pixel (centre) counts if inside the image and under no occluder."""
    pad = 200
    ys, xs = np.mgrid[-pad:height + pad, -pad:width + pad] + 0.5
    free = (xs >= 0) & (xs < width) & (ys >= 0) & (ys < height)
    for ox1, oy1, ox2, oy2 in occluders:
        free &= ~((xs >= ox1) & (xs < ox2) & (ys >= oy1) & (ys < oy2))
    out = []
    for bx1, by1, bx2, by2 in boxes:
        inside = (xs >= bx1) & (xs < bx2) & (ys >= by1) & (ys < by2)
        out.append(free[inside].mean())
    return np.array(out)


def test_visibility_matches_per_pixel_count():
    rng = np.random.default_rng(0)
    W, H = 200, 120
    occ = np.array([[20.3, 10.7, 80.1, 60.2], [60.0, 40.5, 130.9, 100.0], [150.2, -20.0, 260.0, 30.4]])
    # pixel-aligned 16 x 16 boxes with a 16 x 16 grid: the sample points are the pixel centres -> exact
    tl = rng.integers(-12, 190, size=(40, 2)).astype(float)
    boxes = np.concatenate([tl, tl + 16], axis=1)
    got = box_visibility(torch.tensor(boxes), torch.tensor(occ), W, H, grid=16).numpy()
    np.testing.assert_array_equal(got, _brute_force(boxes, occ, W, H))
    assert (got < 1).any() and (got > 0).any() and (got == 1).any()
    # arbitrary 50 x 50 boxes, default 8 x 8 grid: midpoint sampling errs by <= 1/16 per crossing edge
    tl = rng.uniform(-30, 180, size=(60, 2))
    boxes = np.concatenate([tl, tl + 50], axis=1)
    got = box_visibility(torch.tensor(boxes), torch.tensor(occ), W, H).numpy()
    err = np.abs(got - _brute_force(boxes, occ, W, H))
    assert err.max() <= 0.25 and err.mean() < 0.04
    # batched over a leading dimension, no occluders
    b = torch.tensor(boxes).reshape(3, 20, 4)
    np.testing.assert_array_equal(box_visibility(b, torch.zeros(3, 0, 4, dtype=torch.float64), W, H).reshape(-1),
                                  box_visibility(torch.tensor(boxes), torch.zeros(0, 4, dtype=torch.float64), W, H))


def test_table4_preset_occlusion_share_is_about_20_percent():
    cfg = preset("table4")
    assert (cfg.num_targets, cfg.size_px, cfg.speed_px, cfg.frames) == (10, (100.0, 100.0), 10.0, 100)
    share = occlusion_share(simulate_batch(cfg, 50, 0))
    assert 0.15 <= share <= 0.25
    assert occlusion_share(simulate_batch({"occluders": {"count": 0}}, 50, 0)) < share - 0.03


def test_crowd100_preset():
    cfg = preset("crowd100", frames=20)
    seq = simulate(cfg, 1, 0)[0]
    assert (seq.width, seq.height) == (1920, 1080)
    np.testing.assert_array_equal(np.bincount(seq.gt.frame)[1:], np.full(20, 100))


@pytest.mark.parametrize("node, key", [
    ({"speed_px": -1}, "scene.mot.speed_px"),
    ({"frames": 0}, "scene.mot.frames"),
    ({"num_targets": 2.5}, "scene.mot.num_targets"),
    ({"size_px": [10]}, "scene.mot.size_px"),
    ({"size_jitter": 1.5}, "scene.mot.size_jitter"),
    ({"bogus": 1}, "scene.mot.bogus"),
    ({"occluders": {"count": -1}}, "scene.mot.occluders.count"),
    ({"occluders": {"size_px": [[10, 5], [1, 2]]}}, "scene.mot.occluders.size_px"),
    ({"occluders": {"radius": 3}}, "scene.mot.occluders.radius"),
])
def test_scene_config_errors_name_the_key(node, key):
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        MOTSceneConfig.from_dict(node)


def test_unknown_preset():
    with pytest.raises(ConfigError, match="table4"):
        preset("nope")


# --------------------------------------------------------------------------------------------- detector
PERFECT = {"p_detect": 1.0, "jitter": 0.0, "fp_rate": 0.0, "p_duplicate": 0.0, "clutter": {"count": 0}}


def test_perfect_detector_returns_the_visible_gt_boxes():
    seqs = simulate(None, 2, 0)
    out, truth = detect_with_truth(seqs, PERFECT, 1)
    for seq, det, tr in zip(seqs, out, truth):
        gt = seq.gt
        keep = gt.visibility >= 0.3
        assert len(det.detections) == keep.sum() and (tr.kind == TRUE).all()
        assert (det.detections.id == -1).all()
        want = gt.select(keep)
        order = np.lexsort((tr.gt_id, det.detections.frame))
        np.testing.assert_array_equal(det.detections.frame[order], want.frame)
        np.testing.assert_array_equal(tr.gt_id[order], want.id)
        np.testing.assert_array_equal(det.detections.xywh[order], want.xywh)
        assert len(seq.detections) == 0  # the input is not modified
    partly = np.concatenate([(s.gt.visibility >= 0.3) & (s.gt.visibility < 1) for s in seqs])
    assert partly.sum() > 50  # partly hidden targets are detected too when p_detect = 1


def test_miss_rate_matches_p_detect():
    seqs = simulate(None, 10, 0)
    out, truth = detect_with_truth(seqs, {**PERFECT, "p_detect": 0.8}, 0)
    vis = np.concatenate([s.gt.visibility for s in seqs])
    keys = np.concatenate([s.gt.frame * 100_000 + s.gt.id + 10**9 * k for k, s in enumerate(seqs)])
    hit_keys = np.concatenate([o.detections.frame * 100_000 + t.gt_id + 10**9 * k
                               for k, (o, t) in enumerate(zip(out, truth))])
    hit = np.isin(keys, hit_keys)
    full = vis == 1
    n = full.sum()
    assert n > 3000
    assert abs(hit[full].mean() - 0.8) < 4 * np.sqrt(0.8 * 0.2 / n)
    p = detection_probability(vis, 0.8, 0.3)
    assert abs(hit.sum() - p.sum()) < 4 * np.sqrt((p * (1 - p)).sum())
    assert not hit[vis < 0.3].any()
    np.testing.assert_allclose(detection_probability(np.array([1.0, 0.5, 0.3, 0.29]), 0.9, 0.3),
                               [0.9, 0.81, 0.9 ** (1 / 0.3), 0.0])


def test_false_positive_count_per_frame_is_poisson_fp_rate():
    seqs = simulate({"frames": 400, "num_targets": 2}, 5, 0)
    out, truth = detect_with_truth(seqs, {"p_detect": 0.0, "fp_rate": 2.0, "clutter": {"count": 0}}, 3)
    counts = np.concatenate([np.bincount(o.detections.frame, minlength=401)[1:] for o in out])
    assert all((t.kind == FALSE_POSITIVE).all() and (t.gt_id == -1).all() for t in truth)
    assert abs(counts.mean() - 2.0) < 4 * np.sqrt(2.0 / len(counts))
    assert abs(counts.var() - 2.0) < 0.3
    wh = np.concatenate([o.detections.xywh[:, 2:] for o in out])
    assert 70 <= wh.min() and wh.max() <= 130  # median GT size 100 x U(0.7, 1.3)
    scores = np.concatenate([o.detections.score for o in out])
    assert abs(scores.mean() - 2 / 7) < 0.02 and (scores > 0.6).mean() > 0.03


def test_scores_in_unit_interval_and_lower_for_hidden_targets():
    seqs = simulate(None, 5, 0)
    out, truth = detect_with_truth(seqs, {"p_duplicate": 0.1}, 0)
    for seq, o, t in zip(seqs, out, truth):
        s = o.detections.score
        assert ((s >= 0) & (s <= 1)).all()
        assert set(np.unique(t.kind)) <= {TRUE, DUPLICATE, FALSE_POSITIVE, CLUTTER}
        assert (np.diff(o.detections.frame) >= 0).all()
    vis = np.concatenate([
        s.gt.visibility[np.searchsorted(s.gt.frame * 100_000 + s.gt.id,
                                        o.detections.frame[t.kind == TRUE] * 100_000 + t.gt_id[t.kind == TRUE])]
        for s, o, t in zip(seqs, out, truth)])
    sc = np.concatenate([o.detections.score[t.kind == TRUE] for o, t in zip(out, truth)])
    assert sc[vis < 0.6].mean() < sc[vis == 1].mean() - 0.15
    assert abs(sc[vis == 1].mean() - 0.95) < 0.02  # clip(0.45 + 0.5 + N(0, 0.1))


def test_detector_is_deterministic_and_batch_independent():
    seqs = simulate(SMALL, 3, 0)
    a, b, c = detect(seqs, None, 4), detect(seqs, None, 4), detect(seqs, None, 5)
    assert all(x.detections.equals(y.detections) for x, y in zip(a, b))
    assert not a[0].detections.equals(c[0].detections)
    assert detect(seqs[:2], None, 4)[1].detections.equals(a[1].detections)


def test_clutter_fires_at_a_fixed_spot():
    seqs = simulate({"frames": 300, "num_targets": 2}, 2, 0)
    cfg = {"p_detect": 0.0, "fp_rate": 0.0, "clutter": {"count": 1, "rate": 0.3}}
    out, truth = detect_with_truth(seqs, cfg, 0)
    for o, t in zip(out, truth):
        assert (t.kind == CLUTTER).all()
        f = o.detections.frame
        assert len(np.unique(f)) == len(f) and abs(len(f) / 300 - 0.3) < 4 * np.sqrt(0.21 / 300)
        c = _centres(o.detections)
        assert (np.abs(c - np.median(c, axis=0)) < 0.3 * 100).all()  # jitter 0.05 of ~100 px
    assert not np.allclose(_centres(out[0].detections).mean(0), _centres(out[1].detections).mean(0))


def test_duplicates_follow_their_target():
    seqs = simulate(SMALL, 1, 0)
    out, truth = detect_with_truth(seqs, {**PERFECT, "p_duplicate": 1.0}, 0)
    t, d = truth[0], out[0].detections
    assert (t.kind == TRUE).sum() == (t.kind == DUPLICATE).sum() > 0
    key = lambda m: np.sort(d.frame[m] * 100_000 + t.gt_id[m])
    np.testing.assert_array_equal(key(t.kind == TRUE), key(t.kind == DUPLICATE))


@pytest.mark.parametrize("node, key", [
    ({"p_detect": 1.5}, "task.detector.p_detect"),
    ({"min_visible": -0.1}, "task.detector.min_visible"),
    ({"fp_rate": -1}, "task.detector.fp_rate"),
    ({"fp_score_beta": [0, 1]}, "task.detector.fp_score_beta"),
    ({"clutter": {"rate": 2}}, "task.detector.clutter.rate"),
    ({"clutter": {"count": 1.5}}, "task.detector.clutter.count"),
    ({"clutter": {"where": 1}}, "task.detector.clutter.where"),
    ({"nope": 1}, "task.detector.nope"),
])
def test_detector_config_errors_name_the_key(node, key):
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        NoisyDetectorConfig.from_dict(node)
