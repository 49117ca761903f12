"""The quadrotor model, the wind and the action latency (envs/dynamics.py, envs/world.py; issue 14, items 1 and 3).

Frames as in ``envs.dynamics``: world x east, y north, z up; ``R_WB = Rz(yaw) Ry(pitch) Rx(roll)``.
"""
import hashlib
import math

import pytest
import torch
from torchrl.envs.utils import check_env_specs

from envs.config import ConfigError, sim_config
from envs.dynamics import (
    GRAVITY,
    attitude_update,
    body_z_axis,
    quadrotor_step,
    thrust_attitude,
    wind_gust_step,
)
from envs.uav_env import UAVTrackingEnv
from envs.world import World

G = GRAVITY
QUAD = dict(vel_gain=2.0, drag=0.0, attitude_tau=0.1, tilt_max=math.radians(40), thrust_max=2 * G, yaw_rate_max=1.0,
            a_max_xy=0.0, a_max_z=0.0)  # 0: no acceleration limit


def world(n=4, seed=0, **sections):
    w = World(sim_config({"num_envs": n, **sections}))
    w.seed(seed)
    w.reset()
    return w


# ------------------------------------------------------------------ tilt and thrust
@pytest.mark.parametrize("a", [0.5, 2.0, 5.0])
def test_the_tilt_for_an_acceleration_is_atan_a_over_g(a):
    zero = torch.zeros(1)
    # along the nose (east at yaw 0): pitch forward; north: roll left-side up (negative roll); thrust along z_B
    roll, pitch, thrust = thrust_attitude(torch.tensor([[a, 0.0, 0.0]]), zero, math.radians(60), 3 * G)
    assert pitch.item() == pytest.approx(math.atan(a / G), abs=1e-6) and roll.item() == pytest.approx(0, abs=1e-7)
    assert thrust.item() == pytest.approx(math.hypot(a, G), rel=1e-6)
    roll, pitch, _ = thrust_attitude(torch.tensor([[0.0, a, 0.0]]), zero, math.radians(60), 3 * G)
    assert roll.item() == pytest.approx(-math.atan(a / G), abs=1e-6) and pitch.item() == pytest.approx(0, abs=1e-7)
    # nose north (yaw = 90 deg): accelerating north is a pitch again
    north = torch.tensor([math.pi / 2])
    roll, pitch, _ = thrust_attitude(torch.tensor([[0.0, a, 0.0]]), north, math.radians(60), 3 * G)
    assert pitch.item() == pytest.approx(math.atan(a / G), abs=1e-6) and roll.item() == pytest.approx(0, abs=1e-6)
    # and the attitude found gives back the force asked for (Q3 inverts Q1), for a diagonal one too
    att = torch.stack([roll, pitch, torch.tensor([math.pi / 2])], -1)
    f = thrust_attitude(torch.tensor([[0.0, a, 0.0]]), torch.tensor([math.pi / 2]), math.radians(60), 3 * G)[2]
    assert torch.allclose(f.unsqueeze(-1) * body_z_axis(att), torch.tensor([[0.0, a, G]]), atol=1e-5)
    a_des = torch.tensor([[0.6 * a, -0.8 * a, 0.3]])
    r, p, t = thrust_attitude(a_des, torch.tensor([0.7]), math.radians(60), 3 * G)
    force = t.unsqueeze(-1) * body_z_axis(torch.stack([r, p, torch.tensor([0.7])], -1))
    assert torch.allclose(force, a_des + torch.tensor([0.0, 0.0, G]), atol=1e-5)


@pytest.mark.parametrize("drag", [0.0, 0.4])
def test_a_ramped_velocity_command_settles_at_the_tilt_of_its_acceleration(drag):
    """v_cmd = a t: in steady state the UAV accelerates at a, so tan(pitch) = (a + drag v) / g."""
    a, dt = 1.5, 0.02
    d = dict(dtype=torch.float64)
    v, att = torch.zeros(1, 3, **d), torch.zeros(1, 3, **d)
    params = dict(QUAD, drag=drag)
    vs = []
    for i in range(1, 301):  # 6 s: many closed-loop time constants, below the tilt limit
        v, att, _ = quadrotor_step(v, att, torch.tensor([[a * i * dt, 0.0, 0.0]], **d), torch.zeros(1, 2, **d),
                                   torch.zeros(1, **d), dt, **params)
        vs.append(v[0, 0].item())
    acc = (vs[-1] - vs[-2]) / dt
    assert vs[-1] > 8.0 and acc == pytest.approx(a, rel=1e-5)  # settled: accelerating at a
    # the thrust's horizontal share is the acceleration plus the drag (at the step's mean speed)
    want = math.atan((acc + drag * 0.5 * (vs[-1] + vs[-2])) / G)
    assert att[0, 1].item() == pytest.approx(want, abs=1e-6)
    assert att[0, 0].item() == 0.0 and v[0, 2].abs().item() < 1e-5
    if drag == 0:  # a linear loop on a ramp settles exactly: tan(pitch) = a / g
        assert acc == pytest.approx(a, rel=1e-6)
        assert att[0, 1].item() == pytest.approx(math.atan(a / G), abs=1e-7)


def test_the_thrust_limits_hold():
    zero = torch.zeros(3)
    a_des = torch.tensor([[0.0, 0.0, -3 * G], [0.0, 0.0, 5 * G], [30.0, 0.0, 0.0]])
    roll, pitch, thrust = thrust_attitude(a_des, zero, math.radians(80), 2 * G)
    assert thrust[0].item() == 0.0 and pitch[0].item() == 0.0 and roll[0].item() == 0.0  # no negative thrust: free fall
    assert thrust[1].item() == pytest.approx(2 * G)  # at most thrust_max_g g
    # hovering at 2 g: the horizontal share is what is left, sqrt(T^2 - g^2)
    assert thrust[2].item() == pytest.approx(2 * G, rel=1e-6)
    assert math.tan(pitch[2].item()) == pytest.approx(math.sqrt(3.0), rel=1e-5)


def test_the_tilt_limit_holds_in_the_simulator():
    tilt = 12.0
    w = world(64, uav={"model": "quadrotor", "tilt_max_deg": tilt, "attitude_tau": 0.05, "a_max_xy": 0.0},
              wind={"gust_std": 1.0, "gust_tau": 0.5})
    g = torch.Generator().manual_seed(0)
    worst = 0.0
    for i in range(80):
        sign = 1.0 if (i // 10) % 2 == 0 else -1.0  # full commands, reversed every second
        cmd = sign * torch.sign(torch.rand(64, 3, generator=g) - 0.5) * torch.tensor([3.0, 3.0, 1.5])
        w.step(cmd)
        roll, pitch = w.uav_att[:, 0], w.uav_att[:, 1]
        total = torch.rad2deg(torch.acos((roll.cos() * pitch.cos()).clamp(max=1.0)))
        assert roll.abs().max() <= math.radians(tilt) + 1e-6 and pitch.abs().max() <= math.radians(tilt) + 1e-6
        assert total.max().item() <= tilt + 1e-3
        worst = max(worst, total.max().item())
    assert worst > tilt - 0.05  # the limit is reached, not just never approached


# ------------------------------------------------------------------ attitude response
def test_the_attitude_follows_a_first_order_response():
    tau, dt = 0.25, 0.05
    target = torch.tensor([[0.2, -0.3, 0.0]])
    att = torch.zeros(1, 3)
    for n in range(1, 41):
        att = attitude_update(att, target, dt, tau, 1.0)
        assert torch.allclose(att, target * (1 - math.exp(-n * dt / tau)), atol=1e-6), n
    # inside the step: the same lag towards the attitude of the wanted force, at a fixed velocity error
    v, cmd = torch.zeros(1, 3), torch.tensor([[1.0, -0.5, 0.0]])
    roll_d, pitch_d, _ = thrust_attitude(2.0 * cmd, torch.zeros(1), math.radians(40), 2 * G)
    att = torch.zeros(1, 3)
    for n in range(1, 21):
        _, att, _ = quadrotor_step(v, att, cmd, torch.zeros(1, 2), torch.zeros(1), dt, **dict(QUAD, attitude_tau=tau))
        k = 1 - math.exp(-n * dt / tau)
        assert att[0, 0].item() == pytest.approx(roll_d.item() * k, abs=1e-6)
        assert att[0, 1].item() == pytest.approx(pitch_d.item() * k, abs=1e-6)


def test_the_yaw_turns_the_short_way_at_most_yaw_rate_max():
    att = torch.tensor([[0.0, 0.0, 3.0]])
    target = torch.tensor([[0.0, 0.0, -3.0]])  # 0.28 rad away through +pi
    out = attitude_update(att, target, 0.1, 0.0, 0.5)
    assert out[0, 2].item() == pytest.approx(3.05, abs=1e-6)  # +0.05 = yaw_rate_max dt
    for _ in range(5):
        out = attitude_update(out, target, 0.1, 0.0, 0.5)
    assert out[0, 2].item() == pytest.approx(-3.0, abs=1e-5)
    # in the simulator nothing turns the UAV: the held heading stays 0
    w = world(8, uav={"model": "quadrotor"}, wind={"mean": [2.0, -1.0], "gust_std": 0.5})
    for _ in range(20):
        w.step(torch.tensor([2.0, -1.0, 0.5]).expand(8, 3))
    assert torch.equal(w.uav_att[:, 2], torch.zeros(8))


# ------------------------------------------------------------------ latency
@pytest.mark.parametrize("model", ["point_mass", "quadrotor"])
@pytest.mark.parametrize("k", [1, 3])
def test_a_latency_of_k_steps_delays_an_impulse_by_k_steps(model, k):
    def trace(latency):
        env = UAVTrackingEnv({"num_envs": 2, "uav": {"model": model, "tau": 0.3, "action_latency": latency}}, seed=5)
        td = env.reset()
        vel, cmd = [td["uav", "velocity"].clone()], []
        for i in range(15):
            a = torch.tensor([[1.0, -0.5, 0.5], [-2.0, 0.0, -1.0]]) if i == 0 else torch.zeros(2, 3)
            td = env.step(td.set("action", a))["next"]
            vel.append(td["uav", "velocity"].clone())
            cmd.append(td["uav", "command"].clone())
        return torch.stack(vel), torch.stack(cmd)

    v0, c0 = trace(0)
    vk, ck = trace(k)
    assert v0[1].abs().sum() > 0  # the impulse moves the UAV
    assert torch.equal(vk[: k + 1], torch.zeros_like(vk[: k + 1]))  # hover until it arrives
    assert torch.equal(vk[k:], v0[: len(v0) - k])
    # ("uav", "command") is the command the step applied: the impulse, k steps late
    assert torch.equal(ck[:k], torch.zeros_like(ck[:k])) and torch.equal(ck[k:], c0[: len(c0) - k])


def test_the_fifo_restarts_with_hover_commands_at_a_reset():
    env = UAVTrackingEnv({"num_envs": 2, "uav": {"action_latency": 2}}, seed=0)
    td = env.reset()
    for _ in range(2):
        td = env.step(td.set("action", torch.ones(2, 3)))["next"]
    assert env.world.cmd_fifo.shape == (2, 2, 3) and (env.world.cmd_fifo == 1).all()
    env.reset(td.clone().set("_reset", torch.tensor([[True], [False]])))
    assert (env.world.cmd_fifo[0] == 0).all() and (env.world.cmd_fifo[1] == 1).all()


# ------------------------------------------------------------------ wind
def test_gust_statistics_match_the_ornstein_uhlenbeck_process():
    n, steps, dt, std, tau, mean = 512, 200, 0.1, 0.7, 0.5, (1.0, -2.0)
    w = World(sim_config({"num_envs": n, "dt": dt, "wind": {"mean": list(mean), "gust_std": std, "gust_tau": tau}}))
    w.seed(1)
    global_rng = torch.get_rng_state()
    w.reset()
    samples = [w.wind.clone()]
    for _ in range(steps):
        w.step(torch.zeros(n, 3))
        samples.append(w.wind.clone())
    assert torch.equal(torch.get_rng_state(), global_rng)  # drawn from the world's generator only
    x = torch.stack(samples).double()  # [steps + 1, n, 2]
    rho = math.exp(-dt / tau)
    m = (steps + 1) * n  # samples per axis, n independent stationary series
    # stationary start: the reset's draws alone already have the process's spread (chi-square, 2n - 1 dof)
    var0 = x[0].var(0, unbiased=True)
    assert torch.allclose(var0, torch.full((2,), std**2, dtype=torch.double), rtol=5 * math.sqrt(2 / (n - 1)))
    # mean and variance over the run; an AR(1) series of correlation rho has (1 + rho) / (1 - rho) times the
    # variance of the mean of independent samples, and (1 + rho^2) / (1 - rho^2) that of the variance
    se_mean = std * math.sqrt((1 + rho) / (1 - rho) / m)
    se_var = std**2 * math.sqrt(2 * (1 + rho**2) / (1 - rho**2) / m)
    for axis in range(2):
        s = x[..., axis]
        assert abs(s.mean().item() - mean[axis]) < 5 * se_mean
        assert abs(s.var().item() - std**2) < 5 * se_var
        d = s - mean[axis]
        r1 = ((d[1:] * d[:-1]).mean() / (d * d).mean()).item()
        assert abs(r1 - rho) < 5 * math.sqrt((1 - rho**2) / m), (r1, rho)


def test_the_gust_step_is_the_exact_discretisation():
    g = torch.tensor([1.0, -2.0])
    xi = torch.tensor([0.5, 0.0])
    out = wind_gust_step(g, 0.2, 0.8, 1.0, xi)
    e = math.exp(-0.2)
    assert torch.allclose(out, torch.tensor([e + 0.8 * math.sqrt(1 - e * e) * 0.5, -2 * e]))


def test_steady_wind_pushes_a_hovering_quadrotor_downwind_tilted_into_the_wind():
    wind, gain, drag = torch.tensor([2.0, -1.0]), 2.0, 0.5
    w = world(2, uav={"model": "quadrotor", "vel_gain": gain, "drag": drag}, wind={"mean": wind.tolist()})
    p0 = w.uav_pos.clone()
    for _ in range(100):
        w.step(torch.zeros(2, 3))
    drift = drag * wind / (gain + drag)  # the P loop's steady state under wind (module docstring)
    assert torch.allclose(w.uav_vel[:, :2], drift.expand(2, 2), atol=1e-5)
    assert w.uav_vel[:, 2].abs().max() < 1e-5
    moved = w.uav_pos[:, :2] - p0[:, :2]
    assert (moved[:, 0] > 0).all() and (moved[:, 1] < 0).all()  # downwind: east and south
    # the thrust leans into the wind (west, north): pitch back, roll negative (left side down)
    roll, pitch = w.uav_att[:, 0], w.uav_att[:, 1]
    assert (pitch < 0).all() and (roll < 0).all()
    tilt_force = torch.tensor([drag * (drift[0] - wind[0]), drag * (drift[1] - wind[1])])
    assert torch.allclose(pitch, torch.atan(tilt_force[0] / G).expand(2), atol=1e-4)


@pytest.mark.parametrize("tau", [0.0, 0.4])
def test_wind_on_the_point_mass_leaks_through_its_lag(tau):
    w = world(2, uav={"tau": tau, "drag": 0.5}, wind={"mean": [2.0, 0.0]})
    for _ in range(100):
        w.step(torch.tensor([1.0, 0.0, 0.0]).expand(2, 3))
    assert torch.allclose(w.uav_vel, torch.tensor([1.0 + tau * 0.5 * 2.0, 0.0, 0.0]).expand(2, 3), atol=1e-5)


# ------------------------------------------------------------------ the point mass by default
#: sha256 (first 16 hex digits) of seeded point-mass rollouts, recorded on the code before the quadrotor, the wind
#: and the latency existed (commit 4df078b): every output but the two new keys, then the final world state
PM_ROLLOUTS = [
    ({"num_envs": 8, "targets": {"num": 3, "motion": "mixed"}}, 7, 40, "b612e04d18862e6f"),
    ({"num_envs": 4, "max_steps": 15, "uav": {"tau": 0.3, "a_max_xy": 2.0, "a_max_z": 1.0},
      "targets": {"motion": "random_turns"},
      "occluders": {"num": 2, "height": [1.0, 2.0], "radius": [1.0, 2.0], "path_time": [2.0, 12.0], "lateral": 1.0}},
     3, 40, "5d141c5731cb50ee"),
]
_OLD_STATE = ("uav_pos", "uav_vel", "tgt_pos", "tgt_vel", "tgt_acc", "tgt_heading", "tgt_yaw_rate", "tgt_size",
              "tgt_model", "tgt_class", "tgt_id", "appearance", "scene_seed", "step_count", "occ_centre",
              "occ_height", "occ_radius")
_NEW_KEYS = (("uav", "attitude"), ("uav", "wind"))


def _pm_digest(cfg, seed, steps):
    env = UAVTrackingEnv(cfg, seed=seed)
    g = torch.Generator().manual_seed(123)
    h = hashlib.sha256()

    def feed(td):
        for k in sorted(td.keys(True, True), key=str):
            if k in _NEW_KEYS:
                assert torch.equal(td.get(k), torch.zeros_like(td.get(k))), k  # level, still air
            else:
                h.update(str(k).encode())
                h.update(td.get(k).contiguous().numpy().tobytes())

    td = env.reset()
    lim = env.action_spec.space.high
    for _ in range(steps):
        out = env.step(td.set("action", (torch.rand(lim.shape, generator=g) * 2 - 1) * lim))
        feed(out["next"])
        td = env.step_mdp(out)
        if out["next", "done"].any():
            td = env.reset(td.set("_reset", out["next", "done"]))
            feed(td)
    state = env.sim_state()
    for k in _OLD_STATE:
        h.update(k.encode())
        h.update(state[k].numpy().tobytes())
    h.update(state["generator"].numpy().tobytes())
    return h.hexdigest()[:16]


@pytest.mark.parametrize("i", range(len(PM_ROLLOUTS)))
def test_the_default_point_mass_is_unchanged(i):
    cfg, seed, steps, want = PM_ROLLOUTS[i]
    assert _pm_digest(cfg, seed, steps) == want


# ------------------------------------------------------------------ checkpoints and specs
def test_a_checkpoint_restores_attitude_gusts_and_the_fifo():
    cfg = {"num_envs": 3, "uav": {"model": "quadrotor", "action_latency": 2}, "wind": {"gust_std": 0.8, "mean": [1, 0]}}
    env = UAVTrackingEnv(cfg, seed=4)
    td = env.reset()
    g = torch.Generator().manual_seed(0)
    actions = [(torch.rand(3, 3, generator=g) * 2 - 1) for _ in range(12)]
    for a in actions[:7]:
        td = env.step(td.set("action", a))["next"]
    state = env.sim_state()
    assert {"uav_att", "wind_gust", "cmd_fifo"} <= set(state)

    def run():
        out, t = [], td.clone()
        for a in actions[7:]:
            t = env.step(t.set("action", a))["next"]
            uav = t["uav"]
            out.append(torch.cat([uav["attitude"], uav["wind"], uav["velocity"], uav["command"]], -1))
        return torch.stack(out), env.world.cmd_fifo.clone()

    first, fifo = run()
    assert first[:, :, 3:5].std(0).min() > 0  # gusts really vary
    fresh = UAVTrackingEnv(cfg, seed=99)
    fresh.reset()
    fresh.load_sim_state(state)
    env = fresh
    second, fifo2 = run()
    assert torch.equal(first, second) and torch.equal(fifo, fifo2)


def test_a_checkpoint_from_before_the_quadrotor_still_loads():
    env = UAVTrackingEnv({"num_envs": 2}, seed=0)
    env.reset()
    env.step(env.reset().set("action", torch.ones(2, 3)))
    old = {k: v for k, v in env.sim_state().items() if k not in ("uav_att", "wind_gust", "cmd_fifo")}
    other = UAVTrackingEnv({"num_envs": 2}, seed=1)
    other.reset()
    other.load_sim_state(old)
    assert torch.equal(other.world.uav_pos, env.world.uav_pos)
    assert torch.equal(other.world.uav_att, torch.zeros(2, 3)) and torch.equal(other.world.wind_gust, torch.zeros(2, 2))


def test_specs_with_the_quadrotor_wind_and_latency():
    env = UAVTrackingEnv({"num_envs": 4, "uav": {"model": "quadrotor", "action_latency": 1},
                          "wind": {"mean": [1.0, 0.5], "gust_std": 0.3}}, seed=0)
    check_env_specs(env)
    td = env.rollout(5)
    assert td["next", "uav", "attitude"].shape == (4, 5, 3) and td["next", "uav", "wind"].shape == (4, 5, 2)


# ------------------------------------------------------------------ bad keys
@pytest.mark.parametrize("node,message", [
    ({"uav": {"action_latency": -1}}, "env.uav.action_latency: expected an integer >= 0, got -1"),
    ({"uav": {"action_latency": 1.5}}, "env.uav.action_latency: expected an integer >= 0, got 1.5"),
    ({"uav": {"model": "helicopter"}}, "env.uav.model: expected one of point_mass | quadrotor, got 'helicopter'"),
    ({"uav": {"tilt_max_deg": 90}}, "env.uav.tilt_max_deg: expected a tilt limit in (0, 90) degrees, got 90"),
    ({"uav": {"tilt_max_deg": 0}}, "env.uav.tilt_max_deg: expected a tilt limit in (0, 90) degrees, got 0"),
    ({"uav": {"drag": -0.1}}, "env.uav.drag: expected a linear drag coefficient >= 0 (1/s), got -0.1"),
    ({"uav": {"attitude_tau": -0.1}}, "env.uav.attitude_tau: expected an attitude time constant >= 0 (s), got -0.1"),
    ({"uav": {"thrust_max_g": 0.9}},
     "env.uav.thrust_max_g: expected a thrust-to-weight ratio >= 1 (the UAV must hover), got 0.9"),
    ({"uav": {"vel_gain": 0}}, "env.uav.vel_gain: expected a positive velocity-loop gain (1/s), got 0"),
    ({"uav": {"yaw_rate_max": 0}}, "env.uav.yaw_rate_max: expected a positive yaw rate limit (rad/s), got 0"),
    ({"wind": {"gust_std": -1}}, "env.wind.gust_std: expected a gust standard deviation >= 0 (m/s), got -1"),
    ({"wind": {"gust_tau": 0}}, "env.wind.gust_tau: expected a positive gust correlation time (s), got 0"),
    ({"wind": {"mean": [1.0]}}, "env.wind.mean: expected an [east, north] pair (m/s), got (1.0,)"),
    ({"wind": {"speed": 3}}, "env.wind.speed: unknown key; expected one of ['gust_std', 'gust_tau', 'mean']"),
])
def test_bad_keys_are_rejected_naming_the_key(node, message):
    with pytest.raises(ConfigError) as err:
        sim_config(node)
    assert str(err.value) == message


def test_the_app_config_rejects_them_too(compose):
    from tracking_rl.experiment.validate import validate

    with pytest.raises(ConfigError, match=r"^env\.uav\.action_latency: expected an integer >= 0, got -1$"):
        validate(compose("env.uav.action_latency=-1"))
    with pytest.raises(ConfigError, match=r"^env\.wind\.gust_tau: expected a positive gust correlation time"):
        validate(compose("env.wind.gust_tau=0"))
    cfg = compose("env.uav.model=quadrotor", "env.wind.mean=[1,2]", "env.uav.action_latency=2")
    validate(cfg)
    assert cfg.env.wind.mean == [1, 2] and cfg.env.uav.model == "quadrotor"
