"""The occlusion task: Kalman estimate, t_occ / t_exit / depth features, hidden penalty, metrics, configs."""
import json
import math

import pytest
import torch
from tensordict import TensorDict
from torchrl.envs.utils import check_env_specs

from envs.config import ConfigError
from tests.test_train import TINY, run_app
from tracking_rl.geometry.shadow import is_occluded
from tracking_rl.tasks.metrics import occlusion_intervals, visible_fraction
from tracking_rl.tasks import make_env
from tracking_rl.experiment.training import train
from tracking_rl.transforms.occlusion_state import FEATURES, urgency

CLEAN = ["perception.miss_prob=0", "perception.box_jitter=0", "perception.false_positives=0"]
TASK = ["task=occlusion", "scene=occluders", "algo=td3"]


def hover_rollout(env, steps):
    zero = lambda td: td.set("action", torch.zeros(*env.batch_size, 3))  # noqa: E731  (normalised: no motion)
    return env.rollout(steps, zero, break_when_any_done=False)


def test_chain_specs_and_feature_switches(compose):
    sizes = {}
    for feats in ("[estimate,t_occ,t_exit,depth]", "[t_occ]", "[]", "[depth,estimate]"):
        env = make_env(compose(*TASK, f"task.features={feats}"), num_envs=3)
        check_env_specs(env)
        names = [f for f in FEATURES if f in feats]
        sizes[feats] = env.observation_spec["observation"].shape[-1]
        assert sizes[feats] == 6 + sum(FEATURES[f] for f in names)
    assert sizes["[depth,estimate]"] == 6 + 3 + 1  # a fixed layout, whatever the order written
    with pytest.raises(ValueError, match="task.features"):
        make_env(compose(*TASK, "task.features=[t_occ,visibility]"), num_envs=2)


def test_kalman_estimate_follows_the_target_and_coasts_through_occlusion(compose):
    env = make_env(compose(*TASK, *CLEAN, "scene.targets.motion=constant_velocity"), num_envs=64, seed=1)
    td = hover_rollout(env, 120)["next"]
    truth = td["targets", "position"][:, :, 0]
    est = td["estimate", "position"]
    ready = td["estimate", "ready"].squeeze(-1)
    found = td["ibvs", "found"].squeeze(-1)
    in_view = td["truth", "in_view"][..., 0] > 0.99
    err = (est - truth).norm(dim=-1)
    settled = ready & found & in_view
    settled[:, :20] = False
    assert settled.sum() > 2000 and err[settled].quantile(0.95) < 0.15
    vel_err = (td["estimate", "velocity"] - td["targets", "velocity"][:, :, 0]).norm(dim=-1)
    assert vel_err[settled].median() < 0.1
    coasting = ready & ~found & in_view
    coasting[:, :20] = False
    assert coasting.sum() > 50  # the discs do hide the target
    assert err[coasting].quantile(0.95) < 0.6  # a constant-velocity prediction keeps it close while hidden


def test_t_occ_feature_predicts_the_first_occlusion_of_the_rollout(compose):
    """The state's t_occ (from the Kalman estimate and the UAV) against the occlusion that then happens."""
    env = make_env(compose(*TASK, *CLEAN, "scene.targets.motion=constant_velocity"), num_envs=128, seed=2)
    td = hover_rollout(env, 150)["next"]
    dt, horizon = 0.1, 5.0
    centre = td["targets", "position"][:, :, 0]
    occ = is_occluded(centre, td["uav", "position"], td["occluders", "centre"], td["occluders", "height"],
                      td["occluders", "radius"])  # [E, S]: the target's centre behind a disc
    s = occ.shape[1]
    done = td["done"].squeeze(-1)
    alive = (done.long().cumsum(-1) - done.long()) == 0  # up to the first end (a lost target resets the env)
    end = alive.sum(-1, keepdim=True)  # steps before the reset
    idx = torch.arange(s).expand_as(occ)
    nxt = torch.where(occ & alive, idx, torch.full_like(idx, 10 * s)).flip(-1).cummin(-1).values.flip(-1)
    t_true = (nxt - idx).float() * dt  # time to the next occluded step of the same episode
    t_pred = td["occlusion", "t_occ"].squeeze(-1)
    ok = td["ibvs", "found"].squeeze(-1) & ~occ & alive & (td["truth", "in_view"][..., 0] > 0.99)
    ok[:, :20] = False
    soon = ok & (t_true < horizon - 0.5)
    assert soon.sum() > 300
    # within a step and a little estimation error of the true first entry
    assert ((t_pred[soon] - t_true[soon]).abs() < 0.1 + 0.1 * t_true[soon]).float().mean() > 0.95
    never = ok & (t_true > horizon + 1.0) & (idx + int((horizon + 1.0) / dt) < end)
    assert never.sum() > 100 and (t_pred[never] >= horizon - 1e-4).float().mean() > 0.95
    feat = td["observation"][..., 6 + 3]  # estimate (3) comes first, then the t_occ urgency
    assert torch.allclose(feat, urgency(t_pred, horizon) * td["estimate", "ready"].squeeze(-1), atol=1e-6)


def test_hidden_penalty_is_the_only_reward_difference(compose):
    ibvs = make_env(compose("task=ibvs", "scene=occluders", "algo=td3"), num_envs=32, seed=4)
    occl = make_env(compose(*TASK), num_envs=32, seed=4)
    a, b = hover_rollout(ibvs, 100)["next"], hover_rollout(occl, 100)["next"]
    assert torch.equal(a["truth", "visible"], b["truth", "visible"])  # the same world, step for step
    hidden = b["occlusion", "hidden"].squeeze(-1)
    lost = b["ibvs", "lost"].squeeze(-1)
    alive = ~(b["done"].squeeze(-1).cumsum(-1) - b["done"].squeeze(-1).long()).bool()
    diff = (b["reward"] - a["reward"]).squeeze(-1)
    expected = -2.0 * (hidden & ~lost).float()  # task.hidden_penalty
    assert hidden[alive].sum() > 100
    assert torch.allclose(diff[alive], expected[alive], atol=1e-5)
    assert torch.equal(hidden, b["truth", "visible"][..., 0] < 0.5)


def test_edge_cases_no_occluders_and_a_static_target(compose):
    env = make_env(compose("task=occlusion", "scene=moving", "algo=td3"), num_envs=8, seed=0)
    check_env_specs(env)
    td = hover_rollout(env, 30)["next"]
    assert (td["occlusion", "t_occ"] == 5.0).all() and (td["observation"][..., 9:12] == 0).all()
    env = make_env(compose(*TASK, *CLEAN, "scene.targets.motion=static"), num_envs=32, seed=0)
    td = hover_rollout(env, 40)["next"]
    assert td["estimate", "velocity"][:, 10:].norm(dim=-1).max() < 0.05
    assert (td["occlusion", "t_occ"][:, 10:] == 5.0).all()  # hovering over a static target: never occluded


def test_visibility_metrics_on_hand_made_episodes():
    vis = torch.tensor([[1, 1, 0, 0, 1, 1], [1, 0, 1, 0, 1, 0]], dtype=torch.bool)
    alive = torch.tensor([[1, 1, 1, 1, 1, 1], [1, 1, 1, 1, 0, 0]], dtype=torch.bool)
    assert torch.allclose(visible_fraction(vis, alive), torch.tensor([4 / 6, 2 / 6]))  # lost frames count as unseen
    occ = torch.tensor([[1, 0, 1, 1, 0, 1], [0, 1, 1, 0, 1, 1]], dtype=torch.bool)
    events, frames = occlusion_intervals(occ, alive)
    assert events.tolist() == [3, 1] and frames.tolist() == [4, 2]
    assert occlusion_intervals(torch.zeros(1, 0, dtype=torch.bool), torch.zeros(1, 0, dtype=torch.bool))[0].tolist() == [0]


@pytest.mark.parametrize("algo", ["dddqn", "td3"])
def test_both_loss_families_train_on_the_occlusion_task(compose, tmp_path, algo):
    results = train(compose("task=occlusion", "scene=occluders", f"algo={algo}", *TINY), tmp_path)
    for key in ("visible_fraction", "occlusion_events", "mean_occlusion_s", "lost_rate", "convergence_time_median_s"):
        assert isinstance(results[key], float) and math.isfinite(results[key])
    assert 0.0 <= results["visible_fraction"] <= 1.0 and results["occlusion_events"] >= 0.0
    assert json.loads((tmp_path / "eval.json").read_text()) == results


def test_ablation_experiment_sweeps_and_writes_its_table(tmp_path):
    run_app("tracking_rl.train", "-m", "experiment=occlusion_ablation", "hydra.sweeper.params.seed=0", *TINY,
            f"hydra.sweep.dir={tmp_path}")
    import csv

    with (tmp_path / "report.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert sorted(r["task.features"] for r in rows) == ["[estimate, t_exit, depth]", "[estimate, t_occ, t_exit, depth]"]
    for r in rows:
        assert r["runs"] == "1" and 0.0 <= float(r["visible_fraction_mean"]) <= 1.0
    assert "visible_fraction" in (tmp_path / "report.md").read_text()
    assert (tmp_path / "report.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_reward_transform_rejects_bad_settings():
    from tracking_rl.transforms.occlusion_reward import OcclusionRewardTransform

    with pytest.raises(ValueError, match="task.hidden_penalty"):
        OcclusionRewardTransform(penalty=-1.0)
    with pytest.raises(ValueError, match="task.visible_threshold"):
        OcclusionRewardTransform(visible_threshold=0.0)
    t = OcclusionRewardTransform(penalty=2.0, visible_threshold=0.5)
    td = TensorDict({"truth": {"visible": torch.tensor([[0.2], [0.9]])}}, batch_size=[2])
    assert t.forward(td)["occlusion", "hidden"].squeeze(-1).tolist() == [True, False]


def test_kalman_config_errors_name_the_key(compose):
    with pytest.raises(ValueError, match="model"):
        make_env(compose(*TASK, "task.kalman.model=jerk"), num_envs=2)
    with pytest.raises(ConfigError, match="task.kalman"):
        make_env(compose(*TASK, "+task.kalman.gain=2"), num_envs=2)


def test_scripted_dodger_sees_more_than_the_naive_follower(compose):
    from tracking_rl.agents.scripted import action_adapter, scripted_policy
    from tracking_rl.tasks import make_task

    cfg = compose("experiment=occlusion_td3", "eval.episodes=40")
    task = make_task(cfg, action_adapter=action_adapter)
    follow, _ = task.evaluate(scripted_policy("follow", cfg))
    dodge, _ = task.evaluate(scripted_policy("dodge", cfg))
    assert follow["occlusion_events"] > 0.5 and follow["visible_fraction"] < 0.92  # the scene hides the target
    assert follow["mean_error"] < 0.06 and follow["lost_rate"] == 0.0  # ... from a follower that stays on it
    assert dodge["visible_fraction"] > follow["visible_fraction"] + 0.04
    assert dodge["occlusion_events"] < follow["occlusion_events"]
    # the scripted policy brings its own action adapter: the config's algo does not matter
    dqn_cfg = compose("experiment=occlusion_td3", "algo=dddqn", "eval.episodes=40")
    again, _ = make_task(dqn_cfg, action_adapter=action_adapter).evaluate(scripted_policy("follow", dqn_cfg))
    assert again == follow
    with pytest.raises(ValueError, match="policy: expected one of"):
        scripted_policy("hover", cfg)


def test_evaluate_app_runs_a_scripted_reference(tmp_path):
    run_app("tracking_rl.evaluate", "policy=follow", "experiment=occlusion_td3", "eval.episodes=4",
            f"hydra.run.dir={tmp_path}")
    saved = json.loads((tmp_path / "eval.json").read_text())
    assert saved["episodes"] == 4 and 0.0 <= saved["visible_fraction"] <= 1.0


@pytest.mark.parametrize("model", ["cv", "ca"])
def test_thesis_formula_variant_runs_in_the_chain_and_differs_from_the_exact_one(compose, model):
    over = [*TASK, *CLEAN, "scene.targets.motion=constant_velocity", f"task.kalman.model={model}"]
    exact = hover_rollout(make_env(compose(*over), num_envs=32, seed=5), 80)["next"]
    thesis = hover_rollout(make_env(compose(*over, "task.t_occ_formula=thesis"), num_envs=32, seed=5), 80)["next"]
    te, tt = exact["occlusion", "t_occ"], thesis["occlusion", "t_occ"]
    assert torch.equal(exact["estimate", "mean"], thesis["estimate", "mean"])  # same world, same filter
    assert ((te - tt).abs() > 0.05).float().mean() > 0.2  # the variants disagree often ...
    # ... and the thesis's blind spot: a finite time where the target will not be occluded within the horizon
    never = te >= 5.0
    frac = (tt[never] < 5.0 - 0.5).float().mean()
    assert never.sum() > 100 and frac > 0.05, frac
    with pytest.raises(ValueError, match="task.t_occ_formula"):
        make_env(compose(*TASK, "task.t_occ_formula=guess"), num_envs=2)
