"""End-to-end runs of the training and evaluation apps on tiny configs."""
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests import apps  # python -m commands from a fork server of pre-imported libraries (tests/apps.py)

from tracking_rl.experiment.training import train

ROOT = Path(__file__).resolve().parents[1]
TINY = [
    "env.num_envs=4", "env.max_steps=30", "collector.total_frames=400", "collector.frames_per_batch=40",
    "collector.init_random_frames=80", "collector.learning_starts=80", "optim.updates_per_batch=2",
    "optim.batch_size=32", "eval.episodes=3", "eval.train_episodes=2", "eval.every_frames=200",
    "checkpointing.every_frames=200", "log.every_batches=2", "progress=false",
]
IBVS_KEYS = ("mean_return", "episodes", "lost_rate", "convergence_time_median_s", "final_error_median")


def run_app(module, *overrides, check=True, **kw):
    env = dict(os.environ, HYDRA_FULL_ERROR="1")
    proc = apps.run([sys.executable, "-m", module, *overrides], cwd=ROOT, env=env, capture_output=True, text=True, **kw)
    if check and proc.returncode != 0:
        raise AssertionError(f"{module} failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-5000:]}")
    return proc


@pytest.mark.parametrize("algo", ["dqn", "ddqn", "dddqn", "ddpg", "td3", "per_ddpg", "ppo", "ddpg algo.noise.kind=ou",
                                  "dddqn perception=classical camera=small scene=crowd",
                                  "td3 task.residual=ibvs preset=realistic", "dddqn task.residual=ibvs"])
def test_every_algorithm_trains_and_writes_the_run_files(compose, tmp_path, algo):
    cfg = compose(*f"algo={algo}".split(), *TINY)
    results = train(cfg, tmp_path)
    saved = json.loads((tmp_path / "eval.json").read_text())
    assert saved == results
    for key in IBVS_KEYS:
        assert isinstance(saved[key], (int, float))
    assert saved["episodes"] == 3 and saved["train_frames"] == 400
    assert 0.0 <= saved["lost_rate"] <= 1.0 and 0.0 <= saved["convergence_time_median_s"] <= 3.0  # 30 steps of 0.1 s
    import csv

    with (tmp_path / "metrics.csv").open() as f:
        rows = list(csv.DictReader(f))
    # a row every 2 batches of 40 frames, and one at each periodic evaluation (every 200 frames)
    assert [int(r["frames"]) for r in rows] == [80, 160, 200, 240, 320, 400]
    assert [r["eval_mean_return"] != "" for r in rows] == [False, False, True, False, False, True]
    for name in ("last.pt", "best.pt", "final.pt"):
        assert (tmp_path / "checkpoints" / name).is_file()
    # the final policy is the one that validated best (periodic validations at 200 and 400 frames)
    val = {int(r["frames"]): float(r["eval_mean_return"]) for r in rows if r["eval_mean_return"]}
    assert saved["selected_frames"] == max(val, key=lambda f: (val[f], -f))
    for png in ("errors.png", "returns.png"):
        assert (tmp_path / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_tensorboard_logger_through_torchrl(compose, tmp_path):
    train(compose("algo=dqn", "logger=tensorboard", *TINY), tmp_path)
    events = list(tmp_path.rglob("events.out.tfevents.*"))
    assert events and events[0].stat().st_size > 0
    assert (tmp_path / "metrics.csv").is_file()  # the CSV is always written


def test_select_last_evaluates_the_final_policy(compose, tmp_path):
    res = train(compose("algo=ddpg", "eval.select=last", *TINY), tmp_path)
    assert res["selected_frames"] == 400
    with pytest.raises(ValueError, match="eval.select"):
        train(compose("algo=ddpg", "eval.select=median", *TINY), tmp_path / "bad")


def test_same_config_and_seed_give_identical_eval_json(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    run_app("tracking_rl.train", "algo=dddqn", *TINY, f"hydra.run.dir={a}")
    run_app("tracking_rl.train", "algo=dddqn", *TINY, f"hydra.run.dir={b}")
    assert (a / "eval.json").read_text() == (b / "eval.json").read_text()
    assert (a / ".hydra" / "config.yaml").is_file()
    c = tmp_path / "c"
    run_app("tracking_rl.train", "algo=dddqn", *TINY, "seed=1", f"hydra.run.dir={c}")
    assert (a / "eval.json").read_text() != (c / "eval.json").read_text()


def assert_resumes_after_sigkill(tmp_path: Path, *args: str) -> None:
    """``train ARGS`` SIGKILLed once its first checkpoint is written and continued with ``resume=true`` ends with the
    ``eval.json`` and ``metrics.csv`` of the same run uninterrupted."""
    full, killed = tmp_path / "full", tmp_path / "killed"
    run_app("tracking_rl.train", *args, f"hydra.run.dir={full}")
    proc = apps.Popen([sys.executable, "-m", "tracking_rl.train", *args, f"hydra.run.dir={killed}"],
                            cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    ckpt = killed / "checkpoints" / "last.pt"
    deadline = time.time() + 300
    while not ckpt.is_file() and time.time() < deadline and proc.poll() is None:
        time.sleep(0.02)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert ckpt.is_file() and not (killed / "eval.json").exists(), "the run must die mid-way for this test to mean anything"
    run_app("tracking_rl.train", *args, f"hydra.run.dir={killed}", "resume=true")
    assert (full / "eval.json").read_text() == (killed / "eval.json").read_text()
    assert (full / "metrics.csv").read_text() == (killed / "metrics.csv").read_text()


def test_a_run_killed_with_sigkill_resumes_to_the_same_result(tmp_path):
    """The off-policy family's whole state resumes: TD3 (its delayed actor) with prioritized replay (the priorities),
    running observation statistics (algo.normalize_obs), 3-step returns (the n-step merge at the batch's end) and a
    noise scale per env (each env's draw and the RNG behind it), in one run: each has no other resume test."""
    longer = [o for o in TINY if not o.startswith("collector.total_frames")] + ["collector.total_frames=1200"]
    assert_resumes_after_sigkill(tmp_path, "algo=td3", "buffer=prioritized", "algo.normalize_obs=true",
                                 "algo.n_step=3", "algo.noise.scale_range=[0.05,0.5]", *longer)


def test_evaluate_app_on_held_out_seeds(tmp_path):
    run_dir = tmp_path / "run"
    run_app("tracking_rl.train", "algo=td3", *TINY, f"hydra.run.dir={run_dir}")
    out = tmp_path / "eval"
    run_app("tracking_rl.evaluate", f"checkpoint={run_dir / 'checkpoints' / 'final.pt'}", "eval.episodes=5", "eval.seed=777",
            f"hydra.run.dir={out}")
    res = json.loads((out / "eval.json").read_text())
    assert res["episodes"] == 5 and all(k in res for k in IBVS_KEYS)
    # final.pt, evaluated with the run's own settings, reproduces the run's eval.json
    out2 = tmp_path / "eval2"
    run_app("tracking_rl.evaluate", f"checkpoint={run_dir / 'checkpoints' / 'final.pt'}", f"hydra.run.dir={out2}")
    own = json.loads((run_dir / "eval.json").read_text())
    again = json.loads((out2 / "eval.json").read_text())
    assert again == {k: v for k, v in own.items() if k not in ("train_frames", "selected_frames")}
    # the full-state last.pt loads too
    out3 = tmp_path / "eval3"
    run_app("tracking_rl.evaluate", f"checkpoint={run_dir / 'checkpoints' / 'last.pt'}", "eval.episodes=2", f"hydra.run.dir={out3}")
    assert json.loads((out3 / "eval.json").read_text())["episodes"] == 2


@pytest.mark.parametrize(
    "args,needle",
    [
        (["algo=sac"], "algo"),
        (["env.num_envs=-3"], "env.num_envs: expected a positive integer, got -3"),
        (["env.uav.z_min=50"], "env.uav.z_min/z_max"),
        (["perception.backend=lidar"], "perception.backend: expected one of"),
    ],
)
def test_bad_input_names_the_key(args, needle, tmp_path):
    proc = run_app("tracking_rl.train", *TINY, *args, f"hydra.run.dir={tmp_path}", check=False)
    assert proc.returncode != 0
    assert needle in proc.stderr + proc.stdout


def test_missing_checkpoint_names_the_path(tmp_path):
    missing = tmp_path / "nope.pt"
    proc = run_app("tracking_rl.evaluate", f"checkpoint={missing}", f"hydra.run.dir={tmp_path}", check=False)
    assert proc.returncode != 0 and f"checkpoint: no file at {missing}" in proc.stderr
    bad = tmp_path / "bad.pt"
    bad.write_text("not a checkpoint")
    proc = run_app("tracking_rl.evaluate", f"checkpoint={bad}", f"hydra.run.dir={tmp_path}", check=False)
    assert proc.returncode != 0 and f"checkpoint: {bad} is not a readable torch checkpoint" in proc.stderr


def test_a_sweep_continued_with_resume_runs_only_what_it_lacks(tmp_path):
    """`-m ... hydra.sweep.dir=D resume=true`: a finished job is left as it is, a job killed after its last
    checkpoint is finished, a job that never started starts; each ends as an uninterrupted sweep's would."""
    sweep = ["-m", *TINY, "algo=dqn", "seed=0,1,2", f"hydra.sweep.dir={tmp_path}"]
    run_app("tracking_rl.train", *sweep)
    jobs = sorted(p for p in tmp_path.iterdir() if p.is_dir())
    assert [p.name for p in jobs] == ["0_ibvs_dqn_seed0", "1_ibvs_dqn_seed1", "2_ibvs_dqn_seed2"]
    before = [(p / "eval.json").read_text() for p in jobs]
    assert len(set(before)) == 3
    finished_at = (jobs[0] / "eval.json").stat().st_mtime_ns
    (jobs[1] / "eval.json").unlink()          # killed after its last checkpoint, before the evaluation
    shutil.rmtree(jobs[2])                    # never started

    proc = run_app("tracking_rl.train", *sweep, "resume=true")
    logs = proc.stdout + proc.stderr
    assert f"{jobs[0]} finished its 400 frames and holds eval.json; nothing to do" in logs
    assert f"{jobs[2]} holds no run yet (a job of the sweep that never started); starting it" in logs
    assert [(p / "eval.json").read_text() for p in jobs] == before
    assert (jobs[0] / "eval.json").stat().st_mtime_ns == finished_at  # not rewritten

    # a single run stays strict: resume=true where there is nothing to resume is an error
    single = run_app("tracking_rl.train", *TINY, "algo=dqn", f"hydra.run.dir={tmp_path / 'none'}", "resume=true",
                     check=False)
    assert single.returncode != 0 and "has no checkpoint to resume" in single.stderr
