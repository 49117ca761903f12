"""``sensing.*``: burst dropouts (a Gilbert-Elliott channel) and perception latency between detector and state."""
import pytest
import torch
from tensordict import TensorDict

from tracking_rl.tasks import make_env
from tracking_rl.transforms.sensing import AttitudeEstimateTransform, BurstDropoutTransform, DetectionDelayTransform


def _detections(n, d=4, seed=0):
    g = torch.Generator().manual_seed(seed)
    valid = torch.rand(n, d, generator=g) < 0.8
    boxes = torch.rand(n, d, 4, generator=g) * 100 * valid.unsqueeze(-1)
    return TensorDict({"detections": {"boxes": boxes, "obj_prob": torch.rand(n, d, generator=g) * valid,
                                      "labels": torch.ones(n, d, dtype=torch.long) * valid, "valid": valid}}, [n])


def _run_channel(p_enter, p_exit, miss_bad, n=256, steps=400):
    stage = BurstDropoutTransform(p_enter, p_exit, miss_bad)
    stage.generator = torch.Generator().manual_seed(1)
    prev, bad, lost = None, [], []
    for t in range(steps):
        td = _detections(n, seed=t)
        before = td["detections", "valid"].clone()
        td = stage.compute(td, prev)
        bad.append(td["sensing", "bad"].squeeze(-1))
        emptied = ~td["detections", "valid"].any(-1) & before.any(-1)
        lost.append(emptied)
        # a lost frame is emptied in every field; a kept one is untouched
        gone = ~td["detections", "valid"].any(-1)
        assert (td["detections", "boxes"][gone] == 0).all() and (td["detections", "obj_prob"][gone] == 0).all()
        prev = td
    return torch.stack(bad, 1), torch.stack(lost, 1), torch.stack([_detections(n, seed=t)["detections", "valid"].any(-1)
                                                                   for t in range(steps)], 1)


def test_burst_channel_matches_its_stationary_law_and_burst_length():
    p_enter, p_exit = 0.05, 0.25
    bad, lost, had = _run_channel(p_enter, p_exit, miss_bad=1.0)
    pi_bad = p_enter / (p_enter + p_exit)
    # effective sample size of a two-state chain with lag-1 correlation rho = 1 - p_enter - p_exit
    rho = 1 - p_enter - p_exit
    n_eff = bad.numel() * (1 - rho) / (1 + rho)
    assert abs(bad.float().mean().item() - pi_bad) < 5 * (pi_bad * (1 - pi_bad) / n_eff) ** 0.5
    # complete bad spells (bounded by good frames on both sides): geometric with mean 1 / p_exit
    lengths = []
    for row in bad.tolist():
        run, started = 0, False
        for b in row:
            if b:
                run += 1
            else:
                if started and run:
                    lengths.append(run)
                run, started = 0, True
    lengths = torch.tensor(lengths, dtype=torch.float)
    sd = ((1 - p_exit) / p_exit**2) ** 0.5
    assert abs(lengths.mean().item() - 1 / p_exit) < 5 * sd / len(lengths) ** 0.5
    # miss_bad = 1: every bad frame that had detections loses them, no good frame does
    assert torch.equal(lost, bad & had)


def test_burst_channel_miss_probability_in_the_bad_state():
    bad, lost, had = _run_channel(0.2, 0.2, miss_bad=0.3)
    frames = bad & had
    rate = lost[frames].float().mean().item()
    assert abs(rate - 0.3) < 5 * (0.3 * 0.7 / frames.sum().item()) ** 0.5
    assert not lost[~bad].any()


def test_channel_off_keeps_everything():
    bad, lost, _ = _run_channel(0.0, 0.5, 1.0, n=8, steps=20)
    assert not bad.any() and not lost.any()


@pytest.mark.parametrize("k", [1, 3])
def test_latency_delays_the_detections_by_exactly_k_frames(compose, k):
    """Same seed and the same (zero) actions: the delayed chain's detections at step t are the undelayed chain's at
    step t - k, and empty before that; the IBVS state follows them."""
    zero = lambda td: td.set("action", torch.zeros(*td.batch_size, 3))  # noqa: E731
    runs = {}
    for latency in (0, k):
        env = make_env(compose(f"sensing.latency={latency}"), num_envs=3)
        env.set_seed(7)
        runs[latency] = env.rollout(12, zero, break_when_any_done=False)
    now, late = runs[0], runs[k]
    for key in ("boxes", "valid", "obj_prob", "fused_boxes"):
        a, b = now["detections", key], late["detections", key]  # the root: frame 0 is the reset frame
        assert torch.equal(b[:, k:], a[:, :-k]), key
        assert not late["detections", "valid"][:, :k].any()
    assert torch.equal(late["ibvs", "error"][:, k + 1:], now["ibvs", "error"][:, 1:-k])  # rates need a frame before
    assert torch.equal(late["truth", "boxes"], now["truth", "boxes"])  # the world itself is not delayed
    assert torch.equal(late["sensing", "attitude"][:, k:], now["sensing", "attitude"][:, :-k])  # with its frame


def test_the_default_chain_only_reports_the_true_attitude(compose):
    env = make_env(compose(), num_envs=2)
    stages = [t for t in env.transform if isinstance(t, (AttitudeEstimateTransform, BurstDropoutTransform,
                                                        DetectionDelayTransform))]
    assert [type(t) for t in stages] == [AttitudeEstimateTransform]
    td = env.rollout(5, break_when_any_done=False)
    assert torch.equal(td["sensing", "attitude"], td["uav", "attitude"])


def test_attitude_estimate_has_a_bias_per_episode_and_white_noise(compose):
    """Quadrotor with gusts (so the attitude moves): estimate - truth = a constant per episode (std bias_deg over
    envs) plus independent noise (std noise_deg)."""
    cfg = compose("env.uav.model=quadrotor", "env.wind.gust_std=1.0", "sensing.attitude_noise_deg=0.5",
                  "sensing.attitude_bias_deg=2.0")
    env = make_env(cfg, num_envs=256)
    td = env.rollout(40, break_when_any_done=False)
    whole = ~td["next", "done"].squeeze(-1).any(1)  # envs whose episode ran through the window (one bias each)
    assert whole.sum() > 200
    err = torch.rad2deg(td["sensing", "attitude"] - td["uav", "attitude"])[whole]  # [E, T, 3]
    assert td["uav", "attitude"][..., :2].abs().max() > 0.01  # the airframe does tilt
    bias = err.mean(1)
    noise = err - bias.unsqueeze(1)
    n = bias.numel()
    assert abs(bias.std().item() - 2.0) < 5 * 2.0 / (2 * n) ** 0.5 + 0.5 / 40**0.5
    assert abs(noise.std().item() * (40 / 39) ** 0.5 - 0.5) < 0.02
    lag1 = (noise[:, 1:] * noise[:, :-1]).mean() / noise.var()
    assert abs(lag1.item() + 1 / 39) < 0.02  # white: uncorrelated from frame to frame (up to the mean removed)


def test_delay_stage_rejects_a_zero_latency():
    with pytest.raises(ValueError, match="sensing.latency"):
        DetectionDelayTransform(0)
