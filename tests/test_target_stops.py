"""Stops of random_turns targets (``targets.stop_prob``, ``targets.stop_mean_s``; ``envs/world.py``'s docstring): the
long-run stopped fraction and the mean stop length, the exact zero velocity of a stopped target and the velocity it
resumes, the random stream kept when stops are off, the config errors and a checkpoint round trip."""
import json
import math

import pytest
import torch
from omegaconf import OmegaConf

from envs.config import ConfigError, sim_config
from envs.uav_env import UAVTrackingEnv
from envs.world import World
from tracking_rl.experiment.checkpoint import upgrade_config
from tracking_rl.experiment.training import resume_conflicts
from tracking_rl.experiment.validate import validate

DT = 0.1
#: scene=manoeuvring's targets (conf/scene/manoeuvring.yaml) without the stops
MANOEUVRING = {"motion": "random_turns", "speed": [1.0, 2.5], "turn_prob": 0.1, "turn_rate_max": 1.0}


def world(num_envs, seed=0, **targets):
    w = World(sim_config({"num_envs": num_envs, "dt": DT, "max_steps": 10_000, "targets": targets}))
    w.seed(seed)
    w.reset()
    return w


STATE = {"pos": "tgt_pos", "vel": "tgt_vel", "acc": "tgt_acc", "heading": "tgt_heading", "yaw_rate": "tgt_yaw_rate",
         "stopped": "tgt_stopped", "cruise": "tgt_cruise"}


def run(w, steps, keys=tuple(STATE)):
    """Step ``w`` with hover commands; the targets' state (``keys`` of ``STATE``) after every step, stacked."""
    out = {k: [] for k in keys}
    cmd = torch.zeros(w.n, 3)
    for _ in range(steps):
        w.step(cmd)
        for k in keys:
            out[k].append(getattr(w, STATE[k]).clone())
    return {k: torch.stack(v) for k, v in out.items()}


def stationary(stop_prob, stop_mean_s):
    p_go = DT / stop_mean_s
    return stop_prob / (stop_prob + p_go), p_go


# ------------------------------------------------------------------ statistics
def _stop_lengths(stopped: torch.Tensor, starts_before: int) -> torch.Tensor:
    """Lengths (steps) of the runs of ``True`` in ``stopped`` ``[N, chains]`` that start at a step in
    ``[1, starts_before)`` (seen to start; selected by their start, so not biased towards short runs), each
    seen to end before step ``N - 1``."""
    x = stopped.T.to(torch.int8)  # [chains, N]
    c, n = x.shape
    y = torch.cat([torch.zeros(c, 1, dtype=torch.int8), x, torch.zeros(c, 1, dtype=torch.int8)], 1).flatten()
    d = y[1:] - y[:-1]
    first = (d == 1).nonzero().flatten() + 1  # index in y of a run's first True
    last = (d == -1).nonzero().flatten()      # index in y of a run's last True
    col_first, col_last = first % (n + 2) - 1, last % (n + 2) - 1
    keep = (col_first >= 1) & (col_first < starts_before)
    assert (col_last[keep] <= n - 2).all()  # the window is long enough that they all end in it
    return (last - first + 1)[keep]


@pytest.mark.parametrize("stop_prob,stop_mean_s,seed", [(0.05, 0.5, 1), (0.02, 1.5, 2)])  # the second: the scene's
def test_stopped_fraction_and_stop_lengths_follow_the_chain(stop_prob, stop_mean_s, seed):
    """4096 target chains over 600 steps: the long-run fraction of stopped target-steps is the stationary
    ``p_stop / (p_stop + p_go)``, and stops last ``n`` steps with ``P(n) = (1 - p_go)^(n - 1) p_go``, mean
    ``stop_mean_s``."""
    burn, steps = 100, 600
    w = world(2048, seed=seed, num=2, **MANOEUVRING, stop_prob=stop_prob, stop_mean_s=stop_mean_s)
    assert not w.tgt_stopped.any()  # moving at reset
    stopped = run(w, steps, keys=("stopped",))["stopped"].flatten(1)  # [steps, chains]
    pi, p_go = stationary(stop_prob, stop_mean_s)

    # the fraction, after a burn-in (the chain forgets its start as lam^n, lam^100 < 1e-3); two-state chain with
    # eigenvalue lam = 1 - p_stop - p_go: the time average's variance is the iid one times (1 + lam) / (1 - lam)
    lam = 1 - stop_prob - p_go
    window = stopped[burn:].double()
    se = math.sqrt(pi * (1 - pi) * (1 + lam) / (1 - lam) / window.numel())
    frac = window.mean().item()
    assert abs(frac - pi) < 4 * se, (frac, pi, se)
    assert 4 * se < 0.05 * pi  # the check is sharp: within 5% of pi

    # the lengths of the stops starting in the first 300 steps (P(a stop > 300 steps) < 1e-8 here)
    lengths = _stop_lengths(stopped, starts_before=300).double()
    assert lengths.numel() > 5000 and lengths.min() == 1
    mean_s = lengths.mean().item() * DT
    se = math.sqrt(1 - p_go) / p_go / math.sqrt(lengths.numel()) * DT  # a geometric law's sd / sqrt(n)
    assert abs(mean_s - stop_mean_s) < 4 * se, (mean_s, stop_mean_s, se)
    p1 = (lengths == 1).double().mean().item()  # and the law itself: P(one step) = p_go
    assert abs(p1 - p_go) < 4 * math.sqrt(p_go * (1 - p_go) / lengths.numel()), (p1, p_go)


def test_only_random_turns_targets_stop():
    w = world(256, seed=3, num=4, motion="mixed", stop_prob=0.2, stop_mean_s=0.3)
    tr = run(w, 100)
    model = w.tgt_model.expand_as(tr["stopped"])
    assert tr["stopped"][model == 3].any()
    assert not tr["stopped"][model != 3].any()


# ------------------------------------------------------------------ the motion, exactly
def test_a_stopped_target_stands_still_and_resumes_its_velocity():
    """Step ``n`` decides first: a target stopped after step ``n`` stood still for the whole step (velocity and
    acceleration exactly zero, same position and heading as before it). At the stop step it saves the velocity it had
    before that step; at the restart step ``m`` (stopped before, moving after) it takes that velocity back and the
    step proceeds as any moving random_turns step: its velocity after step ``m`` is the saved one turned by
    ``yaw_rate dt`` (the yaw rate of step ``m``), and it moves by that velocity times ``dt``."""
    w = world(128, seed=4, num=2, **MANOEUVRING, stop_prob=0.1, stop_mean_s=0.3)
    before = {"pos": w.tgt_pos.clone(), "vel": w.tgt_vel.clone(), "heading": w.tgt_heading.clone(),
              "stopped": w.tgt_stopped.clone()}
    tr = run(w, 200)
    prev = {k: torch.cat([before[k].unsqueeze(0), tr[k][:-1]]) for k in before}
    stopped, was = tr["stopped"], prev["stopped"]
    z = torch.zeros(2)

    assert stopped.any() and (was & ~stopped).sum() > 500  # many stops and restarts
    # stopped: zero velocity and acceleration, bit for bit; no motion, same heading
    assert torch.equal(tr["vel"][stopped], z.expand(int(stopped.sum()), 2))
    assert torch.equal(tr["acc"][stopped], z.expand(int(stopped.sum()), 2))
    assert torch.equal(tr["pos"][stopped], prev["pos"][stopped])
    assert torch.equal(tr["heading"][stopped], prev["heading"][stopped])
    # the stop step saves the velocity of before it
    start = stopped & ~was
    assert torch.equal(tr["cruise"][start], prev["vel"][start])

    # the restart: the velocity saved at the stop (tracked here, independent of the world's tgt_cruise)
    saved = torch.full_like(before["vel"], float("nan"))
    restarts = 0
    for n in range(stopped.shape[0]):
        go = was[n] & ~stopped[n]
        if go.any():
            v0 = saved[go]
            ang = tr["yaw_rate"][n][go] * DT
            c, s = torch.cos(ang), torch.sin(ang)
            turned = torch.stack([c * v0[:, 0] - s * v0[:, 1], s * v0[:, 0] + c * v0[:, 1]], -1)
            assert torch.allclose(tr["vel"][n][go], turned, atol=1e-6, rtol=0)
            assert torch.allclose(tr["pos"][n][go], prev["pos"][n][go] + turned * DT, atol=1e-5, rtol=0)
            assert torch.allclose(tr["vel"][n][go].norm(dim=-1), v0.norm(dim=-1), atol=1e-5, rtol=0)  # same speed
            restarts += int(go.sum())
        new = stopped[n] & ~was[n]
        saved[new] = prev["vel"][n][new]
    assert restarts > 500


def test_reset_starts_every_target_moving():
    w = world(64, seed=5, num=2, **MANOEUVRING, stop_prob=0.5, stop_mean_s=10.0)
    run(w, 20)
    assert w.tgt_stopped.sum() > 20
    mask = torch.arange(64) % 2 == 0
    kept = w.tgt_stopped[~mask].clone()
    w.reset(mask)
    assert not w.tgt_stopped[mask].any() and torch.equal(w.tgt_cruise[mask], torch.zeros(32, 2, 2))
    assert torch.equal(w.tgt_stopped[~mask], kept)
    assert (w.tgt_vel[mask].norm(dim=-1) >= 1.0 - 1e-5).all()  # speed drawn in [1.0, 2.5]


# ------------------------------------------------------------------ the random stream
def _draws_per_step(w, steps):
    """The generator state after ``steps`` steps of ``w``, and that of a bare generator making, from the same start,
    the turns' two ``[B, T]`` draws per step."""
    ref = torch.Generator()
    ref.set_state(w.generator.get_state())
    b, t = w.tgt_stopped.shape
    run(w, steps)
    for _ in range(steps):
        torch.rand(b, t, generator=ref)
        torch.rand(b, t, generator=ref)
    return w.generator.get_state(), ref


def test_stops_off_draw_nothing_and_keep_the_trajectory():
    trajectories, states = [], []
    for extra in ({}, {"stop_prob": 0.0}, {"stop_prob": 0.0, "stop_mean_s": 0.5}):
        w = world(32, seed=6, num=3, **MANOEUVRING, **extra)
        state, ref = _draws_per_step(w, 60)
        assert torch.equal(state, ref.get_state())  # exactly the turns' draws, nothing for stops
        tr = run(w, 60)
        assert not tr["stopped"].any()
        trajectories.append(torch.cat([tr["pos"], tr["vel"]], -1))
        states.append(w.generator.get_state())
    for tr, st in zip(trajectories[1:], states[1:]):
        assert torch.equal(tr, trajectories[0]) and torch.equal(st, states[0])


def test_stops_on_draw_one_uniform_per_target_after_the_turns():
    w = world(16, seed=7, num=2, **MANOEUVRING, stop_prob=0.3, stop_mean_s=0.4)
    ref = torch.Generator()
    ref.set_state(w.generator.get_state())
    run(w, 1)
    torch.rand(16, 2, generator=ref), torch.rand(16, 2, generator=ref)  # turns: redraw?, the new rate
    u = torch.rand(16, 2, generator=ref)
    assert torch.equal(w.generator.get_state(), ref.get_state())
    assert torch.equal(w.tgt_stopped, u < 0.3)  # all moving before: stopped iff u < stop_prob


# ------------------------------------------------------------------ config
@pytest.mark.parametrize("targets,key", [
    ({"stop_prob": 1.5}, "env.targets.stop_prob"),
    ({"stop_prob": -0.1}, "env.targets.stop_prob"),
    ({"stop_prob": float("nan")}, "env.targets.stop_prob"),
    ({"stop_prob": 0.1, "stop_mean_s": 0.05}, "env.targets.stop_mean_s"),
    ({"stop_mean_s": 0.0}, "env.targets.stop_mean_s"),
])
def test_bad_values_name_the_key(targets, key):
    with pytest.raises(ConfigError, match=rf"^{key}: expected"):
        UAVTrackingEnv({"dt": DT, "targets": {"motion": "random_turns", **targets}})


def test_stop_mean_s_of_one_step_is_allowed():
    w = world(512, seed=8, **MANOEUVRING, stop_prob=0.5, stop_mean_s=DT)  # p_go = 1: every stop lasts one step
    stopped = run(w, 50)["stopped"].flatten(1)
    assert stopped.any() and not (stopped[1:] & stopped[:-1]).any()


def test_the_scene_keys_through_hydra(compose):
    cfg = compose("preset=hard")
    assert cfg.scene.targets.stop_prob == 0.02 and cfg.scene.targets.stop_mean_s == 1.5
    assert compose().scene.targets.stop_prob == 0.0  # other scenes: no stops
    for over, key in (("scene.targets.stop_prob=1.5", "stop_prob"), ("scene.targets.stop_mean_s=0.01", "stop_mean_s")):
        with pytest.raises(ConfigError) as err:
            validate(compose("scene=manoeuvring", over))
        assert str(err.value).startswith(f"scene.targets.{key}: expected"), str(err.value)


# ------------------------------------------------------------------ checkpoints
def _rollout(env, td, actions):
    out = []
    for a in actions:
        td = env.step(td.set("action", a))["next"]
        out.append(torch.cat([td["targets", "position"], td["targets", "velocity"]], -1).clone())
    return td, torch.stack(out)


def test_checkpoint_round_trip_continues_identically():
    cfg = {"num_envs": 32, "dt": DT, "targets": {"num": 2, **MANOEUVRING, "stop_prob": 0.1, "stop_mean_s": 1.0}}
    env = UAVTrackingEnv(cfg, seed=9)
    g = torch.Generator().manual_seed(0)
    lim = env.action_spec.space.high
    actions = [(torch.rand(lim.shape, generator=g) * 2 - 1) * lim for _ in range(60)]
    td, _ = _rollout(env, env.reset(), actions[:30])
    state = env.sim_state()
    assert {"tgt_stopped", "tgt_cruise"} <= set(state) and state["tgt_stopped"].any()
    _, after = _rollout(env, td.clone(), actions[30:])

    other = UAVTrackingEnv(cfg, seed=123)
    other.reset()
    other.load_sim_state(state)
    assert torch.equal(other.world.tgt_stopped, state["tgt_stopped"])
    _, again = _rollout(other, td.clone(), actions[30:])
    assert torch.equal(again, after)


def test_a_checkpoint_from_before_stops_loads_with_every_target_moving():
    cfg = {"num_envs": 16, "dt": DT, "targets": {**MANOEUVRING, "stop_prob": 0.5, "stop_mean_s": 10.0}}
    env = UAVTrackingEnv(cfg, seed=10)
    td = env.reset()
    old = {k: v for k, v in env.sim_state().items() if k not in ("tgt_stopped", "tgt_cruise")}
    for _ in range(10):
        td = env.step(td.set("action", torch.zeros(16, 3)))["next"]
    assert env.world.tgt_stopped.any()
    env.load_sim_state(old)
    assert not env.world.tgt_stopped.any() and not env.world.tgt_cruise.any()
    assert torch.equal(env.world.tgt_pos, old["tgt_pos"])


def _before_stops(cfg: dict) -> dict:
    old = json.loads(json.dumps(cfg))
    for key in ("stop_prob", "stop_mean_s"):
        old["scene"]["targets"].pop(key)
    return old


def test_a_run_saved_before_stops_upgrades_to_targets_that_never_stop(compose):
    today = OmegaConf.to_container(compose(), resolve=True)
    assert upgrade_config(_before_stops(today)) == today  # the default scene: no stops, as before
    hard = OmegaConf.to_container(compose("preset=hard"), resolve=True)
    old = upgrade_config(_before_stops(hard))
    assert old["scene"]["targets"]["stop_prob"] == 0.0 and old["scene"]["targets"]["stop_mean_s"] == 2.0
    # an older preset=hard run ran without stops: resuming it under today's preset=hard names the keys
    assert resume_conflicts(old, hard) == ["scene.targets.stop_mean_s: 2.0 -> 1.5",
                                           "scene.targets.stop_prob: 0.0 -> 0.02"]
    mot = OmegaConf.to_container(compose("task=mot"), resolve=True)
    assert "targets" not in mot["scene"] and upgrade_config(json.loads(json.dumps(mot))) == mot  # no targets added
