"""env.randomize: per-episode draws of the attitude lag, the wind, the perception latency and the dropout rates in the
training env only, reproducible from the seed, off by default with the outputs of a config without it."""
import json
import math

import pytest
import torch
from tensordict import TensorDict
from torchrl.envs.utils import step_mdp

from tests.test_train import TINY, run_app
from tracking_rl.core.config import ConfigError
from tracking_rl.experiment.training import train
from tracking_rl.experiment.validate import validate
from tracking_rl.tasks import make_task
from tracking_rl.transforms.sensing import DetectionDelayTransform

RANGES = {
    "attitude_tau": (0.05, 0.3), "wind_speed": (0.5, 3.0), "gust_std": (0.1, 1.0), "latency": (0, 3),
    "dropout.p_enter": (0.01, 0.1), "dropout.p_exit": (0.2, 0.6), "dropout.miss_bad": (0.5, 1.0),
}
RANDOMIZE = [f"env.randomize.{k}=[{lo},{hi}]" for k, (lo, hi) in RANGES.items()]
NULL = [f"env.randomize.{k}=null" for k in RANGES]
# preset=realistic's fixed values (conf/preset/realistic.yaml)
FIXED = {"attitude_tau": 0.2, "wind_mean": (1.5, 1.0), "gust_std": 0.7, "latency": 1}


def params(env, td) -> dict:
    """The per-env parameters an env runs: the world's and the sensing stages'."""
    w = env.base_env.world
    return {"attitude_tau": w.attitude_tau.clone(), "wind_mean": w.wind_mean.clone(), "gust_std": w.gust_std.clone(),
            "latency": td.get(("sensing", "latency")).squeeze(-1).clone(),
            "dropout": td.get(("sensing", "dropout")).clone()}


def training_env(compose, n=64, seed=3, *extra):
    task = make_task(compose("preset=realistic", "algo=ddpg", *RANDOMIZE, *extra))
    return task.make_env(num_envs=n, seed=seed, training=True)


def inside(x: torch.Tensor, key: str) -> bool:
    lo, hi = RANGES[key]
    return bool(((x >= lo - 1e-6) & (x <= hi + 1e-6)).all())


def test_each_env_draws_its_parameters_within_the_ranges_and_a_partial_reset_redraws_only_its_envs(compose):
    env = training_env(compose)
    p = params(env, env.reset())
    speed = p["wind_mean"].norm(dim=-1)
    for key, x in (("attitude_tau", p["attitude_tau"]), ("wind_speed", speed), ("gust_std", p["gust_std"]),
                   ("latency", p["latency"].float())):
        assert inside(x, key) and x.unique().numel() > 1, key
    assert p["latency"].dtype == torch.long and set(p["latency"].tolist()) == {0, 1, 2, 3}
    heading = torch.atan2(p["wind_mean"][:, 1], p["wind_mean"][:, 0])
    assert heading.max() - heading.min() > math.pi  # directions all round
    for i, key in enumerate(("dropout.p_enter", "dropout.p_exit", "dropout.miss_bad")):
        assert inside(p["dropout"][:, i], key) and p["dropout"][:, i].unique().numel() == 64, key

    td = step_mdp(env.rand_step(env.reset()))
    before = params(env, td)
    changed = torch.zeros(64, dtype=torch.bool)
    for _ in range(8):  # env 0 alone, again and again: its integer latency changes at some point
        mask = torch.zeros(64, 1, dtype=torch.bool)
        mask[0] = True
        td.set("_reset", mask)
        td = env.reset(td)
        after = params(env, td)
        for key in before:
            same = before[key] == after[key]
            same = same.reshape(64, -1).all(-1)
            assert same[1:].all(), f"{key}: an env that did not reset redrew"
            if key != "latency":
                assert not same[0], f"{key}: env 0 did not redraw"
        changed |= before["latency"] != after["latency"]
        td = step_mdp(env.rand_step(td))
    assert changed[0]


def test_each_env_reads_the_frame_its_own_latency_old():
    stage = DetectionDelayTransform(0, latency_range=(0, 3))
    stage.generator = torch.Generator().manual_seed(0)
    n, prev, seen = 32, None, []
    for t in range(1, 8):  # frame t carries boxes of value t; the reset frame is t = 1
        td = TensorDict({"detections": {"valid": torch.ones(n, 1, dtype=torch.bool),
                                        "boxes": torch.full((n, 1, 4), float(t))}}, batch_size=[n])
        prev = stage.compute(td, prev)
        seen.append((prev["detections", "boxes"][:, 0, 0].clone(), prev["detections", "valid"][:, 0].clone()))
    k = prev["sensing", "latency"].squeeze(-1)
    assert set(k.tolist()) == {0, 1, 2, 3} and prev["sensing", "delay", "detections", "boxes"].shape[1] == 3
    for t, (boxes, valid) in enumerate(seen, 1):
        source = t - k  # the frame each env sees now; before the reset frame: nothing seen yet
        assert torch.equal(boxes, torch.where(source >= 1, source.float(), torch.zeros(n)))
        assert torch.equal(valid, source >= 1)


def test_the_same_seed_gives_the_same_draws(compose):
    a, b, c = (params(e, e.reset()) for e in (training_env(compose, 64, 7), training_env(compose, 64, 7),
                                             training_env(compose, 64, 8)))
    for key in a:
        assert torch.equal(a[key], b[key]), key
        assert not torch.equal(a[key], c[key]), key


def test_off_runs_the_preset_values_in_every_env_and_draws_nothing_more(compose, tmp_path):
    cfg = compose("preset=realistic", "algo=ddpg")
    plain = make_task(cfg).make_env(num_envs=16, seed=3)
    train_env = make_task(cfg).make_env(num_envs=16, seed=3, training=True)
    w = train_env.base_env.world
    td = train_env.reset()
    plain.reset()
    assert torch.equal(w.attitude_tau, torch.full((16,), FIXED["attitude_tau"]))
    assert torch.equal(w.wind_mean, torch.tensor(FIXED["wind_mean"]).repeat(16, 1))
    assert torch.equal(w.gust_std, torch.full((16,), FIXED["gust_std"]))
    assert "latency" not in td["sensing"].keys() and "dropout" not in td["sensing"].keys()
    assert td["sensing", "delay", "detections", "valid"].shape[1] == FIXED["latency"]
    # the training env without ranges is the evaluation env, draw for draw
    torch.manual_seed(0)
    r1 = train_env.rollout(40, break_when_any_done=False)
    torch.manual_seed(0)
    r2 = plain.rollout(40, break_when_any_done=False)
    assert (r1 == r2).all()
    # a run with env.randomize at its default is one with every range null
    a, b = tmp_path / "a", tmp_path / "b"
    train(compose("algo=dddqn", *TINY), a)
    train(compose("algo=dddqn", *TINY, *NULL), b)
    for name in ("eval.json", "metrics.csv"):
        assert (a / name).read_text() == (b / name).read_text(), name


def test_every_evaluation_runs_the_preset_fixed_values(compose, tmp_path):
    cfg = compose("preset=realistic", "algo=ddpg", *TINY, *RANDOMIZE)
    run = tmp_path / "run"
    own = train(cfg, run)
    task = make_task(cfg)
    _, traces = task.evaluate(lambda td: td.set("action", torch.zeros(*td.batch_size, 3)), episodes=8)
    w = traces["env"].base_env.world
    assert torch.equal(w.attitude_tau, torch.full((8,), FIXED["attitude_tau"]))
    assert torch.equal(w.wind_mean, torch.tensor(FIXED["wind_mean"]).repeat(8, 1))
    assert "latency" not in traces["rollout"]["sensing"].keys()
    ckpt = run / "checkpoints" / "final.pt"
    run_app("tracking_rl.evaluate", f"checkpoint={ckpt}", f"hydra.run.dir={tmp_path / 'e1'}")
    run_app("tracking_rl.evaluate", f"checkpoint={ckpt}", *NULL, f"hydra.run.dir={tmp_path / 'e2'}")
    e1, e2 = (json.loads((tmp_path / d / "eval.json").read_text()) for d in ("e1", "e2"))
    assert e1 == e2 == {k: v for k, v in own.items() if k not in ("train_frames", "selected_frames")}


@pytest.mark.parametrize("override, key", [
    ("env.randomize.attitude_tau=[0.3,0.1]", "env.randomize.attitude_tau"),
    ("env.randomize.attitude_tau=[-0.1,0.1]", "env.randomize.attitude_tau"),
    ("env.randomize.wind_speed=[-1,2]", "env.randomize.wind_speed"),
    ("env.randomize.gust_std=[1]", "env.randomize.gust_std"),
    ("env.randomize.dropout.miss_bad=[0.5,1.5]", "env.randomize.dropout.miss_bad"),
    ("env.randomize.dropout.p_enter=[-0.1,0.5]", "env.randomize.dropout.p_enter"),
    ("env.randomize.dropout.p_exit=[0,0.5]", "env.randomize.dropout.p_exit"),
    ("env.randomize.latency=[-1,2]", "env.randomize.latency"),
    ("env.randomize.latency=[0.5,2]", "env.randomize.latency"),
    ("env.randomize.latency=[3,1]", "env.randomize.latency"),
])
def test_bad_ranges_are_one_line_errors_naming_the_key(compose, override, key):
    with pytest.raises(ConfigError) as err:
        validate(compose("preset=realistic", override))
    msg = str(err.value)
    assert msg.startswith(f"{key}: expected ") and "\n" not in msg


def test_a_range_with_nothing_to_randomise_is_an_error(compose):
    with pytest.raises(ConfigError, match=r"^env.randomize.attitude_tau: expected null with env.uav.model=point_mass"):
        validate(compose("env.randomize.attitude_tau=[0.1,0.2]"))  # preset=ideal: the point mass has no attitude
    with pytest.raises(ConfigError, match=r"^env.randomize.latency: expected null: task=gym"):
        validate(compose("task=gym", "algo=dqn", "env.randomize.latency=[0,2]"))
