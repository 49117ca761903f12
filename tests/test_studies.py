"""The tune_* studies continue across sweeps (tracking_rl.experiment.studies.ResumeStudy): n_trials counts the
whole study, a trial a killed sweep left running runs again, a finished study runs nothing, another budget is
refused, and two sweeps never write one study; the Optuna sweeper's best trial is its trials' best."""
from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import optuna
import pytest

from tests import apps  # python -m commands from a fork server of pre-imported libraries (tests/apps.py)
import yaml
from optuna.trial import TrialState

from tracking_rl.core.rundir import RunLock

TINY = ["collector.total_frames=800", "collector.frames_per_batch=400", "collector.learning_starts=400",
        "collector.init_random_frames=400", "eval.episodes=2", "eval.train_episodes=2", "eval.every_frames=800",
        "env.max_steps=20"]
STUDY = "tune_td3_ideal"


def _sweep(cwd: Path, trials: int, *extra: str) -> subprocess.CompletedProcess:
    return apps.run([sys.executable, "-m", "tracking_rl.train", "-m", "experiment=tune_td3", *TINY, *extra,
                           f"hydra.sweeper.n_trials={trials}", "progress=false"],
                          cwd=cwd, capture_output=True, text=True, timeout=900)


def _study(cwd: Path) -> optuna.Study:
    return optuna.load_study(study_name=STUDY, storage=f"sqlite:///{cwd}/outputs/studies/{STUDY}.db")


def _states(cwd: Path) -> list[str]:
    return [t.state.name for t in _study(cwd).get_trials(deepcopy=False)]


def test_a_study_continues_where_a_killed_sweep_stopped(tmp_path):
    proc = _sweep(tmp_path, 2)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert _states(tmp_path) == ["COMPLETE", "COMPLETE"]
    # the Optuna sweeper's results: its best trial is the best of the trials' own eval.json
    first = next((tmp_path / "outputs" / "sweeps").iterdir())
    evals = sorted(first.rglob("eval.json"))
    best = yaml.safe_load((first / "optimization_results.yaml").read_text())
    assert len(evals) == 2 and abs(best["best_value"] - max(json.loads(p.read_text())["mean_return"] for p in evals)) < 1e-6
    _study(tmp_path).ask()  # what a sweep killed mid-trial leaves: a trial RUNNING for ever
    proc = _sweep(tmp_path, 3)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "2 of 3 trials done, 1 to run" in proc.stdout + proc.stderr
    assert _states(tmp_path) == ["COMPLETE", "COMPLETE", "FAIL", "COMPLETE"]  # the killed one marked, one run
    sweeps = sorted((tmp_path / "outputs" / "sweeps").iterdir())
    assert len(sweeps) == 2 and [p.name for p in sweeps[1].iterdir() if p.is_dir()] == ["0_ibvs_td3_seed0"]
    # the continued sampler does not start its random suggestions over: no setting is tried twice
    done = [t for t in _study(tmp_path).get_trials() if t.state == TrialState.COMPLETE]
    assert len({tuple(sorted(t.params.items())) for t in done}) == len(done) == 3

    proc = _sweep(tmp_path, 4)  # the killed trial is not spent budget on a later launch either
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "3 of 4 trials done, 1 to run" in proc.stdout + proc.stderr
    proc = _sweep(tmp_path, 4)  # finished: nothing runs, the results are written again
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "4 of 4 trials done, 0 to run" in proc.stdout + proc.stderr
    assert len(_states(tmp_path)) == 5
    done = [t for t in _study(tmp_path).get_trials() if t.state == TrialState.COMPLETE]
    assert len({tuple(sorted(t.params.items())) for t in done}) == len(done) == 4
    last = sorted((tmp_path / "outputs" / "sweeps").iterdir())[-1]
    best = _study(tmp_path).best_trial
    assert f"best_value: {best.value}" in (last / "optimization_results.yaml").read_text()

    proc = _sweep(tmp_path, 5, "collector.frames_per_batch=800")  # another budget: not the same study
    assert proc.returncode == 2
    assert "error: hydra.sweeper.study_name: study 'tune_td3_ideal'" in proc.stderr
    assert len(_states(tmp_path)) == 5


def test_two_sweeps_never_write_one_study(tmp_path):
    studies = tmp_path / "outputs" / "studies"
    with RunLock(studies, name=f"{STUDY}.db.lock"):
        proc = _sweep(tmp_path, 1)
    assert proc.returncode == 2
    assert "error: hydra.sweeper.storage: study 'tune_td3_ideal'" in proc.stderr
    assert "is being run by another sweep" in proc.stderr
    assert not (studies / f"{STUDY}.db").exists() or not _states(tmp_path)


@pytest.mark.filterwarnings("ignore::optuna.exceptions.ExperimentalWarning")  # create_trial / add_trial
def test_export_writes_the_best_trial_as_a_tuned_config(tmp_path, capsys):
    from omegaconf import OmegaConf
    from optuna.distributions import CategoricalDistribution, UniformDistribution

    from tracking_rl.experiment.studies import main

    storage = f"sqlite:///{tmp_path}/s.db"
    study = optuna.create_study(study_name="tune_x_ideal", storage=storage, direction="maximize")
    study.set_user_attr("overrides", ["experiment=tune_x"])
    dists = {"algo.gamma": CategoricalDistribution([0.9, 0.99]), "buffer.alpha": UniformDistribution(0.3, 0.9)}
    for value, gamma, alpha in [(1.0, 0.9, 0.4), (3.5, 0.99, 0.7), (2.0, 0.9, 0.5)]:
        study.add_trial(optuna.trial.create_trial(params={"algo.gamma": gamma, "buffer.alpha": alpha},
                                                  distributions=dists, value=value))
    out = tmp_path / "x_ideal.yaml"
    assert main([storage, "--out", str(out)]) == 0
    cfg = OmegaConf.load(out)
    assert cfg.tuned == "tune_x_ideal/trial_1" and cfg.algo.gamma == 0.99 and cfg.buffer.alpha == 0.7
    assert out.read_text().startswith("# @package _global_\n") and "experiment=tune_x" in out.read_text()

    before = out.read_text()
    assert main([storage, "--out", str(out)]) == 2  # never replaced
    assert "--out:" in capsys.readouterr().err and out.read_text() == before
    assert main([storage, "--study", "nope"]) == 2
    assert "--study: expected one of the studies" in capsys.readouterr().err
    assert main([f"sqlite:///{tmp_path}/missing.db"]) == 2
    assert "expected an existing study database" in capsys.readouterr().err


def test_shipped_tuned_configs_are_their_studies_best_trials(capsys, monkeypatch):
    """Each conf/tuned/ibvs_<algo>_<buffer>_<preset>.yaml is, byte for byte, what exporting its committed study
    (outputs/studies/tune_<algo>_<preset>.db) prints today."""
    from tracking_rl.experiment.studies import main

    root = Path(__file__).resolve().parents[1]
    monkeypatch.chdir(root)  # the files name their storage relative to the repository, as the tune_* configs do
    shipped = sorted(Path("conf/tuned").glob("ibvs_*.yaml"))
    assert shipped, "no tuned config shipped"
    for path in shipped:
        name = re.fullmatch(r"ibvs_(\w+)_(uniform|prioritized)_(\w+)", path.stem)
        assert name, f"{path.name}: expected ibvs_<algo>_<buffer>_<preset>.yaml"
        db = Path("outputs/studies") / f"tune_{name[1]}_{name[3]}.db"
        assert db.is_file(), f"{path.name}: its study {db} is not committed"
        assert main([f"sqlite:///{db}"]) == 0
        assert capsys.readouterr().out == path.read_text(), path.name


def test_tuned_settings_are_the_tasks_own(compose):
    """conf/tuned/ is keyed by the task too: the IBVS task's tuned DDPG reaches algo=ddpg on task=ibvs only, and each
    of the three aliases (conf/tuned/README.md) composes exactly the IBVS file it names."""
    assert compose("algo=ddpg").tuned is not None
    assert compose("task=occlusion", "algo=ddpg").tuned is None and compose("task=gym", "algo=ddpg").tuned is None
    for task, algo in (("mot", "dddqn"), ("occlusion", "td3"), ("gym", "td3")):
        alias = compose(f"task={task}", f"algo={algo}")
        assert alias.tuned is not None and alias == compose(f"task={task}", f"algo={algo}", f"tuned=ibvs_{algo}_uniform_ideal")
