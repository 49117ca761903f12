"""``evaluate checkpoint=...`` with a group option: every key the option sets reaches the evaluated config, which is
the config recorded in the evaluation's ``.hydra/config.yaml``; the agent's own sections cannot change."""
import json
import os
import sys
from pathlib import Path

import pytest

from tests import apps  # python -m commands from a fork server of pre-imported libraries (tests/apps.py)
import yaml

from tests.test_train import ROOT, TINY, run_app

#: the training run's own eval.json has these beside what an evaluation writes
TRAIN_ONLY = ("train_frames", "selected_frames")
#: top-level keys that are also group names: spelled out on a command line they would select an option
GROUP_NAMES = ("preset", "tuned")


def spelled_out(option: str) -> list[str]:
    """The ``_global_`` option file ``conf/<option>.yaml`` as a command line without it: ``key=value`` for every
    value it sets, ``group=option`` for each group its defaults list overrides, a config it includes first (its
    labels that share a group's name, its ``hydra`` and ``defaults`` left out)."""
    group = option.split("/")[0]
    data = yaml.safe_load((ROOT / "conf" / f"{option}.yaml").read_text())
    words = []
    for entry in data.get("defaults", []):
        if isinstance(entry, str) and entry != "_self_":
            words += spelled_out(f"{group}/{entry}")
        elif isinstance(entry, dict):
            (target, value), = entry.items()
            sub = target.removeprefix("override").strip().lstrip("/")
            if not sub.startswith("hydra"):
                words.append(f"{sub}={value}")

    def flat(node, prefix):
        for key, value in node.items():
            full = f"{prefix}.{key}" if prefix else str(key)
            if isinstance(value, dict) and value:
                yield from flat(value, full)
            else:
                yield full, value

    def literal(value):
        if isinstance(value, list):
            return "[" + ",".join(literal(v) for v in value) + "]"
        if value is None:
            return "null"
        if isinstance(value, bool):
            return str(value).lower()
        return repr(value) if isinstance(value, str) else str(value)

    skip = ("hydra", "defaults", *GROUP_NAMES)
    return words + [f"{key}={literal(value)}" for key, value in flat(data, "") if key.split(".")[0] not in skip]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """A tiny TD3 run on each of preset=ideal and preset=realistic."""
    root = tmp_path_factory.mktemp("runs")
    for preset in ("ideal", "realistic"):
        run_app("tracking_rl.train", "algo=td3", f"preset={preset}", *TINY, f"hydra.run.dir={root / preset}")
    return root


def evaluate(run: Path, out: Path, *overrides: str, check=True):
    """The evaluate app on ``run``'s final.pt; ``check=False``: as a user runs it (no HYDRA_FULL_ERROR), its
    process returned for the message."""
    args = [f"checkpoint={run / 'checkpoints' / 'final.pt'}", *overrides, f"hydra.run.dir={out}"]
    if check:
        return run_app("tracking_rl.evaluate", *args)
    env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
    return apps.run([sys.executable, "-m", "tracking_rl.evaluate", *args], cwd=ROOT, env=env,
                          capture_output=True, text=True)


def own_result(run: Path) -> dict:
    return {k: v for k, v in json.loads((run / "eval.json").read_text()).items() if k not in TRAIN_ONLY}


@pytest.mark.parametrize("trained,option", [("realistic", "preset=hard"), ("ideal", "experiment=ibvs_laws"),
                                            ("realistic", "ablate=wind")])
def test_a_global_group_option_evaluates_as_its_keys_spelled_out(runs, tmp_path, trained, option):
    """The group option and its keys give the same eval.json, unlike the checkpoint's own settings (the option
    was ignored before); ``ablate=wind`` on a realistic checkpoint is checked against the merged config's preset
    (it was refused as if on preset=ideal)."""
    group, name = option.split("=")
    evaluate(runs / trained, tmp_path / "group", option)
    evaluate(runs / trained, tmp_path / "keys", *spelled_out(f"{group}/{name}"))
    by_group = json.loads((tmp_path / "group" / "eval.json").read_text())
    assert by_group == json.loads((tmp_path / "keys" / "eval.json").read_text())
    assert by_group != own_result(runs / trained)
    recorded = yaml.safe_load((tmp_path / "group" / ".hydra" / "config.yaml").read_text())
    settings = yaml.safe_load((ROOT / "conf" / group / f"{name}.yaml").read_text())
    if group == "preset":  # hard's own keys, those of realistic it includes, and its scene
        assert recorded["preset"] == "hard" and recorded["env"]["uav"]["model"] == "quadrotor"
        assert recorded["env"]["wind"]["mean"] == settings["env"]["wind"]["mean"]
        assert recorded["env"]["uav"]["action_latency"] == 1 and recorded["sensing"]["latency"] == 1
        assert recorded["scene"] == trained_scene(runs, "manoeuvring")
    elif group == "ablate":
        assert recorded["ablation"] == "wind" and recorded["env"]["wind"]["gust_std"] == 0.0
        assert recorded["preset"] == "realistic" and recorded["env"]["uav"]["model"] == "quadrotor"
    else:
        assert recorded["eval"]["episodes"] == settings["eval"]["episodes"] == by_group["episodes"]
    # the agent stays the checkpoint's: the tuned TD3 settings of the preset do not replace the trained ones
    trained_cfg = yaml.safe_load((runs / trained / ".hydra" / "config.yaml").read_text())
    assert recorded["algo"] == trained_cfg["algo"] and recorded.get("tuned") == trained_cfg.get("tuned")


def trained_scene(runs, scene: str) -> dict:
    """``scene=<scene>`` as a composed config holds it (the scene node of a composition that selects it)."""
    from tracking_rl.tasks.gymnasium import compose_config
    from omegaconf import OmegaConf

    return OmegaConf.to_container(compose_config([f"scene={scene}"]).scene, resolve=True)


def test_an_option_that_changes_the_observation_names_the_keys(runs, tmp_path):
    """preset=realistic gives the agent the attitude, the found flag and the altitude: an agent trained without them
    cannot take them (one line naming the keys); with the keys set back it evaluates on the realistic dynamics."""
    proc = evaluate(runs / "ideal", tmp_path / "e", "preset=realistic", check=False)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1, proc.stderr
    assert ("this evaluation changes task.state_altitude (False -> True), task.state_attitude (False -> True), "
            "task.state_found (False -> True)") in lines[0]
    off = ("task.state_attitude=false", "task.state_found=false", "task.state_altitude=false")
    evaluate(runs / "ideal", tmp_path / "ok", "preset=realistic", *off)
    recorded = yaml.safe_load((tmp_path / "ok" / ".hydra" / "config.yaml").read_text())
    assert recorded["env"]["uav"]["model"] == "quadrotor" and recorded["task"]["state_attitude"] is False
    assert recorded["task"]["state_found"] is False and recorded["task"]["state_altitude"] is False


def test_the_algorithm_cannot_change_at_evaluation(runs, tmp_path):
    proc = evaluate(runs / "ideal", tmp_path / "e", "algo=dddqn", check=False)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and len(lines[0]) < 400, proc.stderr
    assert "algo: " in lines[0] and "was trained with algo=td3; algo cannot change at evaluation" in lines[0]
    assert not (tmp_path / "e" / ".hydra").exists()  # refused before the run directory is claimed
    proc = evaluate(runs / "ideal", tmp_path / "e", "algo.actor_lr=0.5", check=False)
    assert proc.returncode == 2 and "algo.actor_lr: " in proc.stderr and "cannot change at evaluation" in proc.stderr


def test_an_evaluated_directory_suggests_what_works(runs, tmp_path):
    out = tmp_path / "e"
    evaluate(runs / "ideal", out, "eval.episodes=1")
    proc = evaluate(runs / "ideal", out, "eval.episodes=1", check=False)
    assert proc.returncode == 2 and "already holds a run (eval.json)" in proc.stderr
    assert "resume=true" not in proc.stderr and "overwrite=true replaces it" in proc.stderr
    evaluate(runs / "ideal", out, "eval.episodes=2", "overwrite=true")  # what it suggests works
    assert json.loads((out / "eval.json").read_text())["episodes"] == 2


def test_a_policy_sweep_names_its_jobs_by_the_policy(tmp_path):
    """``evaluate -m experiment=tune_pid``: the trial directories say what runs (pid), not the default algo (td3)."""
    run_app("tracking_rl.evaluate", "-m", "experiment=tune_pid", "hydra.sweeper.n_trials=1", "eval.episodes=2",
            "env.max_steps=20", f"hydra.sweep.dir={tmp_path}")
    assert [p.name for p in tmp_path.iterdir() if p.is_dir()] == ["0_ibvs_pid_seed0"]
    assert (tmp_path / "0_ibvs_pid_seed0" / "eval.json").is_file()
