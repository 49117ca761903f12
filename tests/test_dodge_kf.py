"""``policy=dodge_kf`` (tracking_rl/agents/dodge_kf.py): the dodge law on the Kalman estimate and the disc map only."""
import json
import os
import sys
from pathlib import Path

import pytest
import torch
from tensordict import TensorDictBase

from tests import apps
from tests.test_train import run_app
from tracking_rl.agents import classical
from tracking_rl.agents.dodge_kf import IN_KEYS, DodgeKFPolicy
from tracking_rl.agents.scripted import ScriptedPolicy
from tracking_rl.core.config import ConfigError
from tracking_rl.experiment.policies import classical_policy
from tracking_rl.experiment.validate import validate
from tracking_rl.tasks import make_task

ROOT = Path(__file__).resolve().parents[1]
#: the occlusion task of the t_occ agent; a privileged critic's ("privileged", "state") in the chain, to poison too
TASK = ["experiment=occlusion_td3", "policy=dodge_kf", "algo.privileged_critic=true"]
#: the simulator's truth the policy must not read: whole groups, and single keys of the groups it reads from
TRUTH_GROUPS = ("targets", "truth", "privileged", "scene")
TRUTH_KEYS = (("occlusion", "hidden"), ("uav", "wind"), ("uav", "attitude"), ("uav", "command"))


def poison(td: TensorDictBase) -> TensorDictBase:
    """A copy of ``td`` with every ground-truth entry spoiled: floats NaN, booleans flipped, integers -1."""
    td = td.clone()
    keys = [k for k in td.keys(True, True) if isinstance(k, tuple) and (k[0] in TRUTH_GROUPS or k in TRUTH_KEYS)]
    assert ("targets", "position") in keys and ("targets", "velocity") in keys and ("privileged", "state") in keys
    for key in keys:
        value = td.get(key)
        if value.dtype == torch.bool:
            td.set(key, ~value)
        elif value.is_floating_point():
            td.set(key, torch.full_like(value, float("nan")))
        else:
            td.set(key, torch.full_like(value, -1))
    return td


@pytest.fixture(scope="module")
def setup():
    from tracking_rl.tasks.gymnasium import compose_config

    cfg = compose_config(TASK)
    validate(cfg)
    task = make_task(cfg, action_adapter=classical.action_adapter)
    return cfg, task, classical_policy(cfg, task)


def closed_loop(task, policy, steps=60, envs=16, seed=3):
    env = task.make_env(num_envs=envs, seed=seed)
    with torch.no_grad():
        td = env.rollout(steps, policy, break_when_any_done=False)
    env.close()
    return td


def test_actions_are_unchanged_when_the_ground_truth_is_nan(setup):
    """Closed loop, step for step: the policy fed a copy whose truth is NaN acts exactly as on the real one."""
    _, task, policy = setup

    def blind(td):
        td.set("action", policy(poison(td)).get("action"))
        return td

    seen, blinded = closed_loop(task, policy), closed_loop(task, blind)
    assert torch.isfinite(seen["action"]).all()
    assert torch.equal(seen["action"], blinded["action"])
    assert torch.equal(seen["next", "uav", "position"], blinded["next", "uav", "position"])  # the same flights
    # and on each state of the rollout again, open loop
    states = seen.exclude("next", "action")
    again = policy(poison(states).reshape(-1)).get("action").reshape(seen["action"].shape)
    assert torch.equal(again, seen["action"])
    # not vacuous: the estimate is not the truth, and the offset acts (a follower on the estimate acts otherwise)
    truth = seen["targets", "position"][..., 0, :]
    assert (seen["estimate", "position"] - truth).abs().max() > 1e-3
    follower = DodgeKFPolicy(policy.module.v_max, gain=policy.module.gain, margin=policy.module.margin,
                             lookahead=policy.module.lookahead, max_offset=0.0)
    plain = follower(*(states.get(k) for k in IN_KEYS))
    differs = (plain - seen["action"]).abs().amax(-1) > 1e-3
    assert differs.float().mean() > 0.05


def test_on_the_true_state_it_is_the_scripted_dodge_law(setup):
    """With the estimate replaced by the truth, dodge_kf's action is the privileged dodge's (same gains)."""
    cfg, task, policy = setup
    td = closed_loop(task, policy, steps=40).exclude("next").reshape(-1)
    m = policy.module
    dodge = ScriptedPolicy(m.v_max, dodge=True, gain=m.gain, margin=m.margin, lookahead=m.lookahead,
                           max_offset=m.max_offset)
    pos, vel = td["targets", "position"], td["targets", "velocity"]
    expected = dodge(pos, vel, td["uav", "position"], td["occluders", "centre"], td["occluders", "height"],
                     td["occluders", "radius"])
    ready = torch.ones_like(td["estimate", "ready"])
    got = m(pos[:, 0], vel[:, 0], ready, td["uav", "position"], td["occluders", "centre"], td["occluders", "height"],
            td["occluders", "radius"])
    assert torch.allclose(got, expected, atol=1e-6)
    # no estimate yet (no detection): hover
    assert (m(pos[:, 0], vel[:, 0], ~ready, td["uav", "position"], td["occluders", "centre"],
              td["occluders", "height"], td["occluders", "radius"]) == 0).all()


def test_it_dodges_the_discs_better_than_following_the_estimate(compose):
    """On the validation episodes of the occlusion scene, the default gains see more than the offset-free law."""
    seen = {}
    for name, extra in (("dodge_kf", []), ("follow_kf", ["controller.dodge_kf.max_offset=0"])):
        cfg = compose(*TASK[:2], "eval.seed=${eval.val_seed}", *extra)
        validate(cfg)
        task = make_task(cfg, action_adapter=classical.action_adapter)
        seen[name], _ = task.evaluate(classical_policy(cfg, task))
    assert seen["dodge_kf"]["visible_fraction"] > seen["follow_kf"]["visible_fraction"] + 0.03
    assert seen["dodge_kf"]["occlusion_events"] < seen["follow_kf"]["occlusion_events"]
    assert seen["dodge_kf"]["lost_rate"] == 0.0


@pytest.mark.parametrize("override,message", [
    ("controller.dodge_kf.gain=0", "controller.dodge_kf.gain: expected a value > 0, got 0.0"),
    ("controller.dodge_kf.gain=-1", "controller.dodge_kf.gain: expected a value > 0, got -1.0"),
    ("controller.dodge_kf.margin=-0.5", "controller.dodge_kf.margin: expected a value >= 0, got -0.5"),
    ("controller.dodge_kf.lookahead=-1", "controller.dodge_kf.lookahead: expected a value >= 0, got -1.0"),
    ("controller.dodge_kf.max_offset=-0.1", "controller.dodge_kf.max_offset: expected a value >= 0, got -0.1"),
    ("+controller.dodge_kf.nosuch=1",
     "controller.dodge_kf.nosuch: unknown key; expected one of gain, lookahead, margin, max_offset"),
    ("task=ibvs", "task: expected a task with the Kalman estimate of the target (task=occlusion) for "
                  "policy=dodge_kf, got 'ibvs'"),
    ("task=gym", "task: expected a task with the IBVS state (task=ibvs | occlusion) for policy=dodge_kf, got 'gym'"),
])
def test_bad_values_are_rejected_naming_the_key(compose, override, message):
    extra = ["algo=dqn"] if override == "task=gym" else []
    with pytest.raises(ConfigError) as err:
        validate(compose("experiment=occlusion_td3", "policy=dodge_kf", override, *extra))
    assert str(err.value) == message


def test_a_bad_gain_reaches_the_app_as_one_line(tmp_path):
    """As a user runs it (no HYDRA_FULL_ERROR): one line naming the key, exit status 2; a wrong type: Hydra's error."""
    env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}

    def evaluate(override):
        return apps.run([sys.executable, "-m", "tracking_rl.evaluate", "policy=dodge_kf", "experiment=occlusion_td3",
                         override, f"hydra.run.dir={tmp_path}"], cwd=ROOT, env=env, capture_output=True, text=True)

    proc = evaluate("controller.dodge_kf.gain=-2")
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert proc.stderr.strip().splitlines()[-1] == "error: controller.dodge_kf.gain: expected a value > 0, got -2.0"
    proc = evaluate("controller.dodge_kf.gain=abc")
    assert proc.returncode != 0 and "full_key: controller.dodge_kf.gain" in proc.stderr + proc.stdout
    assert not (tmp_path / "eval.json").exists()


def test_the_evaluate_app_writes_its_eval_json(tmp_path):
    run_app("tracking_rl.evaluate", "policy=dodge_kf", "experiment=occlusion_td3", "eval.episodes=3",
            "env.max_steps=30", f"hydra.run.dir={tmp_path}")
    saved = json.loads((tmp_path / "eval.json").read_text())
    assert saved["episodes"] == 3 and 0.0 <= saved["visible_fraction"] <= 1.0 and saved["mean_episode_steps"] == 30


def test_the_tuning_study_runs_on_the_validation_episodes(compose, tmp_path):
    cfg = compose("experiment=tune_dodge_kf")
    assert cfg.policy == "dodge_kf" and cfg.task.name == "occlusion" and cfg.scene.occluders.num > 0
    assert cfg.eval.seed == cfg.eval.val_seed and cfg.objective == "mean_return"
    run_app("tracking_rl.evaluate", "-m", "experiment=tune_dodge_kf", "hydra.sweeper.n_trials=1", "eval.episodes=2",
            "env.max_steps=20", f"hydra.sweep.dir={tmp_path / 'sweep'}",
            f"hydra.sweeper.storage=sqlite:///{tmp_path / 'study.db'}")
    assert [p.name for p in (tmp_path / "sweep").iterdir() if p.is_dir()] == ["0_occlusion_dodge_kf_seed0"]
    saved = json.loads((tmp_path / "sweep" / "0_occlusion_dodge_kf_seed0" / "eval.json").read_text())
    assert saved["episodes"] == 2 and (tmp_path / "study.db").is_file()


def test_a_checkpoint_saved_before_the_dodge_kf_keys_gets_the_schema_values(compose):
    """A run trained before ``controller.dodge_kf`` existed still evaluates (validate reads the gains whatever
    ``policy`` is): ``upgrade_config`` adds the section with the schema's values."""
    from omegaconf import OmegaConf

    from tracking_rl.experiment.checkpoint import upgrade_config

    today = OmegaConf.to_container(compose("experiment=occlusion_td3"), resolve=True)
    old = json.loads(json.dumps(today))
    del old["controller"]["dodge_kf"]
    assert upgrade_config(old) == today
    validate(OmegaConf.create(upgrade_config(old)), typed=False)
