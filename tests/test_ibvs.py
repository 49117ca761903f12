import pytest
import torch
from torchrl.envs import Compose, TransformedEnv

from envs.uav_env import UAVTrackingEnv
from tracking_rl.core.schema import IBVSReward
from tracking_rl.transforms.fuse import FuseTransform
from tracking_rl.transforms.ibvs_reward import IBVSRewardTransform, ibvs_reward, target_lost
from tracking_rl.transforms.ibvs_state import IBVSStateTransform, backward_rate, ibvs_errors, select_target
from tracking_rl.transforms.oracle_detect import OracleDetectTransform

from tests.test_oracle_detect import IDEAL


def test_errors_are_normalised_by_half_the_image():
    boxes = torch.tensor([[310.0, 230.0, 330.0, 250.0], [0.0, 0.0, 2.0, 2.0], [638.0, 478.0, 640.0, 480.0]])
    e = ibvs_errors(boxes, 640, 480, desired_area=400.0)
    assert torch.allclose(e[0], torch.tensor([0.0, 0.0, 0.0]))
    assert torch.allclose(e[1, :2], torch.tensor([-319 / 320, -239 / 240]))
    assert torch.allclose(e[2, :2], torch.tensor([319 / 320, 239 / 240]))
    assert e[1, 2].item() == pytest.approx(2 / 20 - 1)


def _chain(n=1, **kw):
    base = UAVTrackingEnv({"num_envs": n, "targets": {"speed": [0.0, 0.0]}}, seed=0)
    reward = IBVSRewardTransform(640, 480, 3.0, **vars(IBVSReward()), lost_reward=-100.0)
    env = TransformedEnv(base, Compose(OracleDetectTransform(640, 480, **IDEAL), FuseTransform("box", 0.5, 0.2),
                                       IBVSStateTransform(640, 480, base.cfg.dt, **kw), reward))
    return base, env


@pytest.mark.parametrize("z", [6.0, 9.0, 15.0, 25.0])
def test_area_error_is_the_relative_altitude_error(z):
    base, env = _chain()
    w = base.world
    env.reset()
    w.tgt_pos.zero_(); w.tgt_heading.zero_(); w.tgt_size[:] = torch.tensor([4.0, 2.0])
    # desired area = the target's box area seen from z_d = 10 m straight above: 128 x 64 px at f = 320 px
    z_d = 10.0
    env.transform[2].desired_area = (4.0 * 320 / z_d) * (2.0 * 320 / z_d)
    w.uav_pos[:] = torch.tensor([0.0, 0.0, z])
    td = env.transform(base._observe())
    assert td["ibvs", "error"][0, 2].item() == pytest.approx(z_d / z - 1, abs=1e-5)
    assert td["ibvs", "error"][0, :2].abs().max().item() < 1e-5


def test_rates_are_backward_differences_and_missing_detections_hold():
    base, env = _chain()
    td = env.reset()
    e0 = td["ibvs", "error"].clone()
    assert torch.equal(td["ibvs", "rate"], torch.zeros(1, 3))
    nxt = env.step(td.set("action", torch.tensor([[1.0, 0.0, 0.0]])))["next"]
    assert torch.allclose(nxt["ibvs", "rate"], backward_rate(nxt["ibvs", "error"], e0, 0.1))
    assert torch.allclose(nxt["observation"], torch.cat([nxt["ibvs", "error"], nxt["ibvs", "rate"]], -1))
    # no valid detection: the error holds and the rate is zero
    prev = nxt.clone()
    td2 = prev.clone()
    td2.set(("detections", "valid"), torch.zeros_like(td2["detections", "valid"]))
    out = env.transform[2].compute(td2, prev)
    assert torch.equal(out["ibvs", "error"], prev["ibvs", "error"]) and torch.equal(out["ibvs", "rate"], torch.zeros(1, 3))
    assert not out["ibvs", "found"].any()


def test_select_target_picks_the_most_confident_detection_of_the_class():
    conf = torch.tensor([[0.3, 0.9, 0.95, 0.1]])
    labels = torch.tensor([[0, 0, 1, 0]])
    valid = torch.tensor([[True, True, True, False]])
    idx, found = select_target(conf, labels, valid, target_class=0)
    assert idx.item() == 1 and found.item()


def test_reward_is_eq_9():
    e_prev = torch.tensor([[0.3, 0.4, 0.2]])   # ||e_xy|| = 0.5
    e = torch.tensor([[0.0, 0.3, -0.1]])       # ||e_xy|| = 0.3, |e_a| = 0.1: both shrink
    rate = (e - e_prev) / 0.1
    a = torch.tensor([[0.6, 0.8]])            # ||a|| = 1
    w = (1.0, 0.1, 0.5, 0.05, 0.05)
    r = ibvs_reward(e, e_prev, rate, a, *w)
    rate_xy = rate[0, :2].norm().item()
    want = 1 - 1.0 * 0.3 + 0.1 * rate_xy - 0.5 * 0.1 + 0.05 * abs(rate[0, 2].item()) - 0.05 * 1.0
    assert r.item() == pytest.approx(want)
    # the error growing flips the signs of the rate terms
    r_back = ibvs_reward(e_prev, e, -rate, a, *w)
    want_back = 1 - 0.5 - 0.1 * rate_xy - 0.5 * 0.2 - 0.05 * abs(rate[0, 2].item()) - 0.05
    assert r_back.item() == pytest.approx(want_back)


def test_losing_the_target_gives_minus_100_and_terminates():
    assert target_lost(torch.tensor([[-1.0, 10.0], [10.0, 10.0], [640.0, 5.0], [float("nan"), 1.0]]), 640, 480).tolist() == [True, False, True, True]
    base, env = _chain()
    td = env.reset()
    for _ in range(base.cfg.max_steps):
        td = env.step(td.set("action", torch.tensor([[3.0, 0.0, 0.0]])))
        nxt = td["next"]
        if nxt["done"].any():
            break
        td = nxt
    assert nxt["terminated"].item() and nxt["reward"].item() == -100.0
    assert not target_lost(nxt["truth", "centre"][:, 0], 640, 480).logical_not().item()



@pytest.mark.parametrize("preset,latency", [("ideal", 0), ("ideal", 2), ("realistic", 1)])
def test_state_command_appends_the_applied_command_over_the_action_bounds(compose, preset, latency):
    """task.state_command: the observation ends with the command the step applied (the one issued k steps earlier
    under env.uav.action_latency = k), in the agent's [-1, 1] units; zero after a reset and before the first
    applied command."""
    from tracking_rl.tasks import make_env

    cfg = compose("task=ibvs", f"preset={preset}", "task.state_command=true", f"env.uav.action_latency={latency}")
    env = make_env(cfg, num_envs=2, seed=0)
    first = 8 if preset == "realistic" else 6  # eq. 8, then roll and pitch on realistic (task.state_attitude)
    last = first + 3  # then on realistic the found flag and the altitude (task.state_found, task.state_altitude)
    td = env.reset()
    assert td["observation"].shape == (2, last + (2 if preset == "realistic" else 0))
    assert torch.equal(td["observation"][:, first:last], torch.zeros(2, 3))
    issued = [torch.tensor([[0.5, -0.25, 0.1], [-1.0, 1.0, -0.5]]) * (k + 1) / 4 for k in range(4)]
    for k, action in enumerate(issued):
        td = env.step(td.set("action", action))["next"]
        head = [td["ibvs", "error"], td["ibvs", "rate"]] + ([td["sensing", "attitude"][:, :2]] if first == 8 else [])
        assert torch.equal(td["observation"][:, :first], torch.cat(head, -1))
        expected = issued[k - latency] if k >= latency else torch.zeros(2, 3)
        torch.testing.assert_close(td["observation"][:, first:last], expected, rtol=0, atol=1e-6)


def test_state_command_lengthens_the_occlusion_state_by_three(compose):
    from tracking_rl.tasks import make_env

    obs = {}
    for on in (False, True):
        env = make_env(compose("task=occlusion", "scene=occluders", f"task.state_command={on}"), num_envs=1, seed=0)
        obs[on] = env.reset()["observation"]
        assert env.observation_spec["observation"].shape == obs[on].shape
    assert obs[True].shape[-1] == obs[False].shape[-1] + 3 and obs[False].shape[-1] > 6
    assert torch.equal(obs[True][:, :6], obs[False][:, :6]) and torch.equal(obs[True][:, 6:9], torch.zeros(1, 3))
    torch.testing.assert_close(obs[True][:, 9:], obs[False][:, 6:])
