"""Per-target miss bursts of the noisy oracle detector (``scene.mot.burst``, tracking_rl/mot/detections.py): a
two-state Gilbert-Elliott chain per target, checked against its stationary law by brute force.

The statistical checks allow ``SIGMAS`` standard deviations of the estimate, derived from the sample size and the
chain's lag-1 state correlation ``lambda = 1 - p - r`` (a chain of ``T`` frames holds about
``T (1 - lambda) / (1 + lambda)`` independent frames' worth of its bad share); the draws are seeded, so a check
either always passes or always fails.
"""
import dataclasses

import numpy as np
import pytest
from omegaconf import OmegaConf

from envs.config import ConfigError
from envs.mot_scene import simulate
from tracking_rl.data.sequence import Sequence
from tracking_rl.data.tracks import Tracks
from tracking_rl.experiment.validate import validate
from tracking_rl.mot.detections import (
    DUPLICATE,
    TRUE,
    BurstConfig,
    NoisyDetectorConfig,
    burst_states,
    chain_states,
    detect_sequence,
    detect_with_truth,
)
from tracking_rl.mot.sources import eval_sequences

#: standard deviations a statistical check allows
SIGMAS = 5.0
#: (miss_rate, mean_length): scene=uav_mot's; long rare bursts; short frequent ones (p < 1 - r); and p > 1 - r,
#: where the coupling flips the state (runs shorter than independent draws would give)
CASES = [(0.1, 8.0), (0.05, 12.0), (0.3, 3.0), (0.3, 1.2)]
#: the detector without its other noise (every visible target detected with p_detect = 1)
QUIET = {"jitter": 0.0, "fp_rate": 0.0, "p_duplicate": 0.0, "clutter": {"count": 0}}


def _burst(miss_rate, mean_length) -> BurstConfig:
    return BurstConfig.from_dict({"miss_rate": miss_rate, "mean_length": mean_length})


def _grid(burst, chains, frames, seed=0) -> np.ndarray:
    """``[chains, frames]`` bad-state indicators: one stationary chain per row."""
    start = np.zeros((chains, frames), dtype=bool)
    start[:, 0] = True
    u = np.random.default_rng(seed).random(chains * frames)
    return chain_states(u, start.reshape(-1), burst).reshape(chains, frames)


def _runs(bad: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each bad run of each row: (row, first column, length), vectorised over the flattened rows."""
    rows, frames = bad.shape
    flat = np.concatenate([bad, np.zeros((rows, 1), dtype=bool)], axis=1).reshape(-1)  # a good column between rows
    prev = np.concatenate([[False], flat[:-1]])
    nxt = np.concatenate([flat[1:], [False]])
    starts = np.flatnonzero(flat & ~prev)
    ends = np.flatnonzero(flat & ~nxt)
    return starts // (frames + 1), starts % (frames + 1), ends - starts + 1


def _sequence(ids_frames: list[tuple[int, np.ndarray]], visibility: float = 1.0) -> Sequence:
    """A sequence whose ground truth is ``id`` on the given frames, boxes 20 x 20 px on a 1000 px grid."""
    frame = np.concatenate([f for _, f in ids_frames])
    ids = np.concatenate([np.full(len(f), i) for i, f in ids_frames])
    xy = np.stack([(ids % 40) * 25.0, (ids // 40) * 25.0], axis=1)
    xywh = np.concatenate([xy, np.full((len(ids), 2), 20.0)], axis=1)
    vis = np.full(len(ids), visibility, dtype=np.float64)
    gt = Tracks(frame=frame, id=ids, xywh=xywh, score=np.ones(len(ids)), category=np.ones(len(ids), dtype=np.int64),
                visibility=vis)
    empty = Tracks(frame=np.zeros(0, dtype=np.int64), id=np.zeros(0, dtype=np.int64), xywh=np.zeros((0, 4)))
    return Sequence(name="bursts", width=1000, height=1000, num_frames=int(frame.max()), gt=gt, detections=empty)


def _loop_states(u: np.ndarray, start: np.ndarray, burst: BurstConfig) -> np.ndarray:
    """The chain of :func:`chain_states`, one frame after the other (the reference)."""
    out = np.zeros(len(u), dtype=bool)
    for i in range(len(u)):
        if start[i]:
            out[i] = u[i] < burst.miss_rate
        else:
            out[i] = u[i] < (1.0 - burst.exit_prob if out[i - 1] else burst.enter_prob)
    return out


# --------------------------------------------------------------------------------------------- the chain
@pytest.mark.parametrize("miss_rate, mean_length", CASES + [(0.5, 1.0), (0.6, 1.5), (0.2, 1.25)])
def test_the_vectorised_chain_is_the_frame_by_frame_chain(miss_rate, mean_length):
    """Same uniforms, same states: the coupling (set / keep / flip) is exactly the sequential chain, for
    p < 1 - r, p > 1 - r and p = 1 - r (0.2, 1.25: independent frames), with chains of random lengths."""
    burst = _burst(miss_rate, mean_length)
    rng = np.random.default_rng(3)
    u = rng.random(5000)
    start = rng.random(5000) < 0.02
    start[0] = True
    np.testing.assert_array_equal(chain_states(u, start, burst), _loop_states(u, start, burst))


def test_the_transition_probabilities_follow_from_the_stationary_law():
    burst = _burst(0.1, 8.0)
    r, p = burst.exit_prob, burst.enter_prob
    assert r == pytest.approx(1 / 8) and p == pytest.approx(0.1 / 0.9 / 8)
    assert p / (p + r) == pytest.approx(0.1)  # pi_bad of the chain: the miss_rate asked for
    # mean_length = 1, miss_rate = 0.5: p = 1, r = 1, the state alternates from its stationary first draw
    bad = _grid(_burst(0.5, 1.0), 200, 10)
    assert (bad[:, 1:] != bad[:, :-1]).all() and 60 < bad[:, 0].sum() < 140


@pytest.mark.parametrize("miss_rate, mean_length", CASES)
def test_bad_share_and_mean_bad_run_match_the_stationary_values(miss_rate, mean_length):
    burst = _burst(miss_rate, mean_length)
    chains, frames = 4000, 400
    bad = _grid(burst, chains, frames)
    r, lam = burst.exit_prob, 1.0 - burst.enter_prob - burst.exit_prob
    # bad share: miss_rate at every frame (the first included), sd from the effective sample size
    sd = np.sqrt(miss_rate * (1 - miss_rate) * (1 + lam) / ((1 - lam) * chains * frames))
    assert abs(bad.mean() - miss_rate) < SIGMAS * sd, (bad.mean(), miss_rate, sd)
    sd0 = np.sqrt(miss_rate * (1 - miss_rate) / chains)  # the first frames: independent stationary draws
    assert abs(bad[:, 0].mean() - miss_rate) < SIGMAS * sd0
    # bad runs that start after a good frame in the first half: geometric, mean 1 / r, sd sqrt(1 - r) / r per run;
    # the second half leaves room to see them end ((1 - r)^200 < 1e-7 for these cases: none is cut off)
    row, col, length = _runs(bad)
    pick = (col >= 1) & (col < frames // 2)
    assert (col[pick] + length[pick] < frames).all()
    n = int(pick.sum())
    assert n > 1000
    sd = np.sqrt(1 - r) / r / np.sqrt(n)
    assert abs(length[pick].mean() - mean_length) < SIGMAS * sd, (length[pick].mean(), mean_length, sd)
    # and the runs are geometric: P(L = 1) = r
    assert abs((length[pick] == 1).mean() - r) < SIGMAS * np.sqrt(r * (1 - r) / n)


def test_the_chain_advances_over_the_frames_a_target_is_absent():
    """A target seen on frames 1 and 1 + g only: its two states agree with probability
    pi_bad^2 + pi_good^2 + 2 pi_bad pi_good lambda^g, the g-step chain's (a chain that skipped the absent frames
    would agree as after one step, whatever g)."""
    burst = _burst(0.5, 10.0)
    lam = 1.0 - burst.enter_prob - burst.exit_prob  # 0.8
    n = 20_000
    ids = np.repeat(np.arange(1, n + 1), 2)
    for gap in (1, 20):
        frame = np.tile([1, 1 + gap], n)
        bad = burst_states(frame, ids, burst, np.random.default_rng(gap)).reshape(n, 2)
        same = (bad[:, 0] == bad[:, 1]).mean()
        want = 0.5 + 0.5 * lam**gap
        assert abs(same - want) < SIGMAS * np.sqrt(want * (1 - want) / n), (gap, same, want)
        assert abs(bad.mean() - 0.5) < SIGMAS * np.sqrt(0.25 / n)


def test_rows_share_their_target_s_chain_in_any_order():
    """burst_states maps each (frame, id) row to its place in its id's chain: the rows' order does not matter."""
    burst = _burst(0.3, 3.0)
    frame = np.tile(np.arange(1, 51), 30)
    ids = np.repeat(np.arange(7, 37), 50)
    bad = burst_states(frame, ids, burst, np.random.default_rng(0))
    perm = np.random.default_rng(1).permutation(len(ids))
    np.testing.assert_array_equal(burst_states(frame[perm], ids[perm], burst, np.random.default_rng(0)), bad[perm])
    assert burst_states(np.zeros(0), np.zeros(0), burst, np.random.default_rng(0)).shape == (0,)


# --------------------------------------------------------------------------------------------- the detector
@pytest.mark.parametrize("miss_rate, mean_length", [(0.1, 8.0), (0.3, 3.0)])
def test_total_miss_rate_is_one_minus_good_share_times_p_v(miss_rate, mean_length):
    """Fully visible targets are missed with probability 1 - (1 - miss_rate) p_detect, half-visible ones
    1 - (1 - miss_rate) p_detect^2; sd from the misses' correlation in time, g^2 m (1 - m) lambda^k at lag k."""
    p_detect, targets, frames = 0.9, 400, 250
    burst = _burst(miss_rate, mean_length)
    lam = 1.0 - burst.enter_prob - burst.exit_prob
    frame = np.arange(1, frames + 1)
    for vis, g in ((1.0, p_detect), (0.5, p_detect**2)):
        seq = _sequence([(i, frame) for i in range(1, targets + 1)], vis)
        out, truth = detect_with_truth([seq], {**QUIET, "p_detect": p_detect}, 0, burst)
        assert (truth[0].kind == TRUE).all()
        missed = 1 - len(truth[0].kind) / len(seq.gt)
        want = 1 - (1 - miss_rate) * g
        var = want * (1 - want) + 2 * g**2 * miss_rate * (1 - miss_rate) * lam / (1 - lam)
        assert abs(missed - want) < SIGMAS * np.sqrt(var / (targets * frames)), (vis, missed, want)


def test_bursts_miss_a_target_on_consecutive_frames():
    """With p_detect = 1 every miss is a bad frame: a target's misses come in runs of mean_length frames on
    average (the runs inside its frames; unlike independent misses at the same rate, whose mean run is
    1 / (1 - miss_rate))."""
    seq = _sequence([(i, np.arange(1, 401)) for i in range(1, 301)])
    out, truth = detect_with_truth([seq], {**QUIET, "p_detect": 1.0}, 4, {"miss_rate": 0.1, "mean_length": 8.0})
    hit = np.zeros((300, 400), dtype=bool)
    hit[truth[0].gt_id - 1, out[0].detections.frame - 1] = True
    row, col, length = _runs(~hit)
    pick = (col >= 1) & (col < 200)
    assert abs(length[pick].mean() - 8.0) < SIGMAS * np.sqrt(1 - 1 / 8) * 8 / np.sqrt(pick.sum())
    lam = 1 - 0.1 / 0.9 / 8 - 1 / 8
    assert abs((~hit).mean() - 0.1) < SIGMAS * np.sqrt(0.1 * 0.9 * (1 + lam) / ((1 - lam) * hit.size))


def test_off_gives_exactly_the_detections_without_bursts_and_draws_nothing():
    """miss_rate = 0 (whatever mean_length): the same rows as no burst at all, and the generator left where it
    was; the schema's default is off."""
    assert not BurstConfig().on and not BurstConfig.from_dict(None).on
    seqs = simulate(None, 3, 5)
    cfg = {"p_duplicate": 0.3}
    ref, ref_truth = detect_with_truth(seqs, cfg, 7)
    for burst in ({"miss_rate": 0.0}, {"miss_rate": 0.0, "mean_length": 1.0}, BurstConfig()):
        out, truth = detect_with_truth(seqs, cfg, 7, burst)
        for a, b, ta, tb in zip(out, ref, truth, ref_truth):
            for field in ("frame", "id", "xywh", "score"):
                np.testing.assert_array_equal(getattr(a.detections, field), getattr(b.detections, field))
            np.testing.assert_array_equal(ta.gt_id, tb.gt_id)
            np.testing.assert_array_equal(ta.kind, tb.kind)
    detector = NoisyDetectorConfig.from_dict(cfg)
    rngs = [np.random.default_rng([7, 0]) for _ in range(3)]
    detect_sequence(seqs[0], detector, rngs[0])
    detect_sequence(seqs[0], detector, rngs[1], BurstConfig())
    detect_sequence(seqs[0], detector, rngs[2], _burst(0.1, 8.0))
    assert rngs[0].bit_generator.state == rngs[1].bit_generator.state  # off: no draw
    assert rngs[0].bit_generator.state != rngs[2].bit_generator.state  # on: the bursts' draws come last


def test_on_only_removes_true_detections_and_their_duplicates():
    """The bursts' draws come last: with them on, every other row is the one drawn without them (same box,
    score, kind, target), and the rows that go are true detections and their duplicates, all of a target on a
    frame together."""
    seqs = simulate(None, 4, 2)
    cfg = {"p_duplicate": 0.3}
    off, off_truth = detect_with_truth(seqs, cfg, 11)
    on, on_truth = detect_with_truth(seqs, cfg, 11, {"miss_rate": 0.3, "mean_length": 5.0})
    removed = 0
    for a, b, ta, tb in zip(on, off, on_truth, off_truth):
        def rows(d, t):
            return {(int(f), *map(float, box), float(s), int(k), int(g))
                    for f, box, s, k, g in zip(d.detections.frame, d.detections.xywh, d.detections.score, t.kind,
                                               t.gt_id)}
        kept, every = rows(a, ta), rows(b, tb)
        assert kept <= every
        gone = every - kept
        assert {k for *_, k, _ in gone} <= {TRUE, DUPLICATE}
        gone_targets = {(f, g) for f, *_, g in gone}
        assert not any((f, g) in gone_targets for f, *_, g in kept)  # a target-frame goes whole
        removed += len(gone)
    assert removed > 100


def test_same_seed_same_detections_with_bursts_on():
    seqs = simulate(None, 2, 0)
    burst = {"miss_rate": 0.2, "mean_length": 4.0}
    a = detect_with_truth(seqs, None, 3, burst)[0]
    b = detect_with_truth(seqs, None, 3, burst)[0]
    c = detect_with_truth(seqs, None, 4, burst)[0]
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x.detections.xywh, y.detections.xywh)
    assert any(len(x.detections) != len(z.detections) or not np.array_equal(x.detections.xywh, z.detections.xywh)
               for x, z in zip(a, c))


# --------------------------------------------------------------------------------------------- config
@pytest.mark.parametrize("node, key, expected", [
    ({"miss_rate": -0.1}, "miss_rate", "a stationary share of bad frames in [0, 1)"),
    ({"miss_rate": 1.0}, "miss_rate", "a stationary share of bad frames in [0, 1)"),
    ({"miss_rate": float("nan")}, "miss_rate", "a stationary share of bad frames in [0, 1)"),
    ({"mean_length": 0.5}, "mean_length", "a mean bad-run length >= 1 (frames)"),
    ({"miss_rate": 0.9, "mean_length": 2.0}, "mean_length",
     "a mean bad-run length >= miss_rate / (1 - miss_rate) = 9 frames with miss_rate=0.9"),
    ({"miss_rate": "high"}, "miss_rate", "a number"),
    ({"miss_rate": True}, "miss_rate", "a number"),
    ({"length": 3}, "length", None),
])
def test_bad_values_are_one_line_errors_naming_the_key(node, key, expected):
    with pytest.raises(ConfigError) as err:
        BurstConfig.from_dict(node)
    message = str(err.value)
    assert message.startswith(f"scene.mot.burst.{key}: ") and "\n" not in message, message
    if expected:
        assert message.startswith(f"scene.mot.burst.{key}: expected {expected}"), message


def test_the_shortest_burst_a_miss_rate_allows_is_accepted():
    burst = _burst(0.9, 9.0)  # p = 0.9 / (0.1 * 9) = 1: exactly at the bound
    assert burst.enter_prob == pytest.approx(1.0)
    assert dataclasses.asdict(burst) == {"miss_rate": 0.9, "mean_length": 9.0}


@pytest.mark.parametrize("overrides, message", [
    (["scene.mot.burst.mean_length=0.5"], "scene.mot.burst.mean_length: expected a mean bad-run length >= 1"),
    (["scene.mot.burst.miss_rate=1"], "scene.mot.burst.miss_rate: expected a stationary share"),
    (["scene.mot.burst.miss_rate=0.5", "scene.mot.burst.mean_length=0.99"], "scene.mot.burst.mean_length: "),
    (["+scene.mot.burst.nope=1"], "scene.mot.burst.nope: unknown key"),
])
def test_the_app_rejects_bad_bursts_at_start_up(compose, overrides, message):
    with pytest.raises(ConfigError, match="^" + message.replace(".", r"\.").replace("(", r"\(")):
        validate(compose("task=mot", "scene=uav_mot", *overrides))


# --------------------------------------------------------------------------------------------- scene=uav_mot
def test_scene_uav_mot_is_table4_with_the_bursts_on(compose):
    """scene=uav_mot: table4's scene with 10 % bad frames in runs of 8 (and a moving camera, tests/test_mot_ego.py);
    with its camera held still (the same ground truth) its detections are table4's less some true ones (and their
    duplicates). table4 and mot_crowd keep the bursts off."""
    still = [f"scene.mot.ego.{key}=0" for key in ("translation_std", "rotation_std", "scale_std")]
    uav, table4 = compose("task=mot", "scene=uav_mot"), compose("task=mot")
    validate(uav)
    assert uav.scene.name == "uav_mot" and dict(uav.scene.mot.burst) == {"miss_rate": 0.1, "mean_length": 8.0}
    scene = {name: OmegaConf.to_container(cfg.scene.mot) for name, cfg in (("uav_mot", uav), ("table4", table4))}
    assert scene["uav_mot"].pop("burst") != scene["table4"].pop("burst")
    assert scene["uav_mot"].pop("ego") != scene["table4"].pop("ego") and scene["uav_mot"] == scene["table4"]
    uav = compose("task=mot", "scene=uav_mot", *still)
    for scene in ("table4", "mot_crowd"):
        assert compose("task=mot", f"scene={scene}").scene.mot.burst.miss_rate == 0.0
    a, b = eval_sequences(uav, 3, 100_000), eval_sequences(table4, 3, 100_000)
    lost, total = 0, 0
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x.gt.xywh, y.gt.xywh)
        kept = {(int(f), *map(float, box)) for f, box in zip(x.detections.frame, x.detections.xywh)}
        every = {(int(f), *map(float, box)) for f, box in zip(y.detections.frame, y.detections.xywh)}
        assert kept <= every
        lost, total = lost + len(every - kept), total + len(every)
    assert 0.04 < lost / total < 0.16  # about 10 % of the true detections (most rows), none of the false ones
