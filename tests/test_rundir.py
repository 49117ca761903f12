"""Run directories: one writer at a time, no silent overwriting, atomic files, resume checks, one-line errors."""
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from tests import apps  # python -m commands from a fork server of pre-imported libraries (tests/apps.py)
import torch

from tracking_rl.core import atomic
from tracking_rl.core.rundir import RunDirError, RunDirInUse, RunLock, remove_stale_temporaries
from tracking_rl.experiment.training import train

from test_train import TINY  # the end-to-end tests' tiny budget (tests/ is on sys.path under pytest)

ROOT = Path(__file__).resolve().parents[1]


def app(*args, **kw):
    env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
    return apps.run([sys.executable, "-m", *args], cwd=ROOT, env=env, capture_output=True, text=True, **kw)


def snapshot(directory: Path) -> dict:
    return {str(p.relative_to(directory)): p.read_bytes() for p in sorted(directory.rglob("*"))
            if p.is_file() and p.suffix != ".log" and p.name != ".lock"}


# ---------------------------------------------------------------------------------------------- the lock
def test_a_second_process_is_refused_naming_the_directory_and_the_holder(tmp_path):
    holder = subprocess.Popen([sys.executable, "-c", textwrap.dedent(f"""
        import sys, time
        from tracking_rl.core.rundir import RunLock
        lock = RunLock({str(tmp_path)!r}).acquire()
        print("held", flush=True)
        time.sleep(60)
    """)], cwd=ROOT, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(RunDirInUse, match=rf"{tmp_path} is in use by process {holder.pid} "):
            RunLock(tmp_path).acquire()
    finally:
        holder.kill()
        holder.wait()
    # the kernel dropped the lock with its process: the pid left in the file is a stale lock, taken over
    assert (tmp_path / ".lock").read_text() == str(holder.pid)


def test_a_stale_lock_is_taken_over_with_a_warning(tmp_path, caplog):
    dead = subprocess.Popen([sys.executable, "-c", f"from tracking_rl.core.rundir import RunLock; RunLock({str(tmp_path)!r}).acquire(); "
                             "import os, signal; os.kill(os.getpid(), signal.SIGKILL)"], cwd=ROOT)
    dead.wait()
    assert (tmp_path / ".lock").read_text() == str(dead.pid)
    with caplog.at_level("WARNING", logger="tracking_rl.core.rundir"):
        lock = RunLock(tmp_path).acquire()
    assert f"taking over the stale lock of process {dead.pid}" in caplog.text
    assert (tmp_path / ".lock").read_text() == str(os.getpid())
    lock.release()
    assert (tmp_path / ".lock").read_text() == ""  # a clean exit leaves no pid behind
    caplog.clear()
    with caplog.at_level("WARNING", logger="tracking_rl.core.rundir"):
        RunLock(tmp_path).acquire().release()
    assert "stale" not in caplog.text


def test_two_trainings_into_one_directory_the_second_stops_and_the_first_keeps_its_results(tmp_path):
    longer = [o for o in TINY if not o.startswith(("collector.total_frames", "eval.every", "checkpointing"))] + [
        "collector.total_frames=4000", "eval.every_frames=2000", "checkpointing.every_frames=2000"]
    shared, alone = tmp_path / "shared", tmp_path / "alone"
    first = apps.Popen([sys.executable, "-m", "tracking_rl.train", "algo=dddqn", *longer, f"hydra.run.dir={shared}"],
                             cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while not (shared / ".hydra" / "config.yaml").is_file() and time.time() < deadline and first.poll() is None:
        time.sleep(0.05)
    assert first.poll() is None, "the first run must still be running when the second starts"
    t0 = time.perf_counter()
    second = app("tracking_rl.train", "algo=dddqn", *longer, "seed=1", f"hydra.run.dir={shared}")
    seconds = time.perf_counter() - t0
    assert first.poll() is None, "the second run must have been refused while the first still ran"
    assert second.returncode == 2
    assert f"error: run directory {shared} is in use by process {first.pid} " in second.stderr
    assert "Traceback" not in second.stderr
    # the refused process writes nothing into the directory it does not hold: not its error into the run's log
    assert "is in use by process" not in (shared / "train.log").read_text()
    print(f"second process refused after {seconds:.1f} s (interpreter start included)")
    assert first.wait(timeout=600) == 0, first.stderr[-3000:]
    # the first run's results are its own: byte-identical to the same config run alone
    assert app("tracking_rl.train", "algo=dddqn", *longer, f"hydra.run.dir={alone}").returncode == 0
    assert (shared / "eval.json").read_text() == (alone / "eval.json").read_text()
    assert (shared / "metrics.csv").read_text() == (alone / "metrics.csv").read_text()
    assert "seed: 0" in (shared / ".hydra" / "config.yaml").read_text()


# ---------------------------------------------------------------------------------------------- no overwriting
def test_a_finished_run_is_not_overwritten_without_resume_or_overwrite(compose, tmp_path):
    train(compose("algo=dqn", *TINY), tmp_path)
    before = snapshot(tmp_path)
    assert {"eval.json", "metrics.csv", "checkpoints/last.pt", "checkpoints/best.pt", "checkpoints/final.pt"} <= set(before)
    with pytest.raises(RunDirError, match=rf"run directory {tmp_path} already holds a run \(.*eval.json\); continue it "
                                          r"with resume=true, or write to a new directory \(hydra.run.dir=...\); overwrite=true"):
        train(compose("algo=dqn", *TINY, "seed=3"), tmp_path)
    assert snapshot(tmp_path) == before
    (tmp_path / "notes.txt").write_text("mine")
    train(compose("algo=dqn", *TINY, "seed=3", "overwrite=true"), tmp_path)
    after = json.loads((tmp_path / "eval.json").read_text())
    assert after != json.loads(before["eval.json"]) and not (tmp_path / "notes.txt").exists()


def test_the_app_refuses_with_one_line_and_exit_status_2(tmp_path):
    run = tmp_path / "run"
    assert app("tracking_rl.train", "algo=dqn", *TINY, f"hydra.run.dir={run}").returncode == 0
    before = snapshot(run)
    again = app("tracking_rl.train", "algo=dqn", *TINY, f"hydra.run.dir={run}")
    assert again.returncode == 2 and "Traceback" not in again.stderr
    lines = [line for line in again.stderr.splitlines() if line.strip()]
    assert lines == [f"error: run directory {run} already holds a run (.hydra/config.yaml, checkpoints, metrics.csv, "
                     "timing.json, eval.json); continue it with resume=true, or write to a new directory (hydra.run.dir=...); "
                     "overwrite=true replaces it"]
    assert snapshot(run) == before
    ev = app("tracking_rl.evaluate", f"checkpoint={run}/checkpoints/final.pt", "eval.episodes=2", f"hydra.run.dir={run}")
    assert ev.returncode == 2 and f"error: run directory {run} already holds a run" in ev.stderr
    assert snapshot(run) == before


# ---------------------------------------------------------------------------------------------- resume
def test_resume_without_a_checkpoint_is_an_error(compose, tmp_path):
    with pytest.raises(RunDirError, match=rf"resume=true: {tmp_path} has no checkpoint to resume \(expected "
                                          rf"{tmp_path}/checkpoints/last.pt\); drop resume=true"):
        train(compose("algo=dqn", *TINY, "resume=true"), tmp_path)
    assert not (tmp_path / ".hydra").exists() and not (tmp_path / "metrics.csv").exists()


@pytest.mark.parametrize("change, named", [
    (["algo=td3"], "algo: 'dqn' -> 'td3'"),
    (["env.num_envs=8", "collector.frames_per_batch=80"], "env.num_envs: 4 -> 8"),
    (["algo.gamma=0.9"], "algo.gamma: 0.99 -> 0.9"),
])
def test_resume_with_another_config_names_every_key_that_cannot_change(compose, tmp_path, change, named):
    train(compose("algo=dqn", *TINY), tmp_path)
    before = snapshot(tmp_path)
    with pytest.raises(RunDirError, match="resume=true: the config differs from the one") as err:
        train(compose("algo=dqn", *TINY, *change, "resume=true"), tmp_path)
    assert named in str(err.value)
    assert "only resume, overwrite, progress, logger, report, collector.total_frames may change" in str(err.value)
    assert snapshot(tmp_path) == before  # .hydra/config.yaml included: a refused resume records nothing


def test_resume_may_extend_the_budget(compose, tmp_path):
    train(compose("algo=dqn", *TINY), tmp_path)
    longer = [o for o in TINY if not o.startswith("collector.total_frames")]
    results = train(compose("algo=dqn", *longer, "collector.total_frames=480", "resume=true"), tmp_path)
    assert results["train_frames"] == 480
    with pytest.raises(RunDirError, match="collector.total_frames: expected at least the 480 frames"):
        train(compose("algo=dqn", *longer, "collector.total_frames=400", "resume=true"), tmp_path)


# ---------------------------------------------------------------------------------------------- gymnasium
@pytest.mark.parametrize("env_id, algo", [("Pendulum-v1", "td3"), ("CartPole-v1", "dddqn")])
def test_gymnasium_tasks_finish_at_the_default_number_of_copies(compose, tmp_path, env_id, algo):
    cfg = compose("task=gym", f"task.env_id={env_id}", f"algo={algo}", "collector.total_frames=800",
                  "collector.init_random_frames=200", "collector.learning_starts=200", "eval.every_frames=400",
                  "checkpointing.every_frames=400", "eval.episodes=2", "eval.train_episodes=2", "progress=false")
    assert cfg.env.num_envs == 8
    results = train(cfg, tmp_path)
    assert json.loads((tmp_path / "eval.json").read_text()) == results and results["train_frames"] == 800
    assert torch.load(tmp_path / "checkpoints" / "final.pt", weights_only=False)["config"]["task"]["env_id"] == env_id
    assert torch.load(tmp_path / "checkpoints" / "last.pt", weights_only=False)["train"]["frames"] == 800


# ---------------------------------------------------------------------------------------------- atomic files


@pytest.mark.parametrize("kind", ["torch", "json"])
def test_a_writer_killed_mid_write_leaves_the_old_or_the_new_file(tmp_path, kind):
    path = tmp_path / ("best.pt" if kind == "torch" else "eval.json")
    seen = set()
    for k in range(6):
        proc = apps.Popen([sys.executable, "-m", "tests.atomic_writer", kind, str(path)], cwd=ROOT,
                          stdout=subprocess.PIPE, text=True)
        assert proc.stdout.readline().strip() == "go"
        time.sleep(0.15 + 0.07 * k)  # a different moment of the write cycle each time
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        if not path.exists():
            continue
        if kind == "torch":
            payload = torch.load(path, weights_only=True)
            assert torch.equal(payload["x"], torch.full((300_000,), float(payload["i"])))
        else:
            payload = json.loads(path.read_text())
            assert payload["x"] == [payload["i"]] * 200_000
        seen.add(payload["i"])
    assert seen, "the writer never finished a file: the test killed it too early to mean anything"
    left = sorted(p.name for p in tmp_path.glob(".*.tmp"))
    assert sorted(p.name for p in remove_stale_temporaries(tmp_path)) == left
    assert not list(tmp_path.glob(".*.tmp"))  # what the killed writers left is cleared when a run opens the directory


def test_read_json_names_the_file_and_line_of_a_truncated_document(tmp_path):
    path = tmp_path / "eval.json"
    path.write_text('{\n  "mean_return": 1.0,\n  "lost_')
    with pytest.raises(ValueError, match=rf"report: {path} line 3 column 3: not valid JSON"):
        atomic.read_json(path, who="report")


def test_report_on_a_truncated_eval_json_is_one_line(tmp_path):
    (tmp_path / "job0").mkdir()
    (tmp_path / "job0" / "eval.json").write_text('{"mean_return": 1.0, "lost')
    proc = app("tracking_rl.report", f"report.dir={tmp_path}", f"hydra.run.dir={tmp_path / 'rep'}")
    assert proc.returncode == 2
    assert proc.stderr.strip() == (f"error: report: {tmp_path}/job0/eval.json line 1 column 22: not valid JSON "
                                   "(Unterminated string starting at); expected the complete file its writer produces")


def test_bench_rejects_zero_threads():
    proc = app("tracking_rl.bench", "--threads", "0", "--quick")
    assert proc.returncode == 2 and "--threads: expected a positive number of torch threads, got 0" in proc.stderr


def test_every_file_the_package_writes_goes_through_the_atomic_helper():
    """A static guard: no ``write_text`` / ``write_bytes`` / ``savefig`` / ``torch.save`` / ``open(..., "w")`` in the
    package outside ``tracking_rl/core/atomic.py``, except on the temporary path that ``atomic.writing`` yields (``tmp``)."""
    import ast

    offenders = []
    for path in sorted([*(ROOT / "tracking_rl").rglob("*.py"), *(ROOT / "envs").rglob("*.py")]):
        if path.name == "atomic.py":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if not isinstance(node, ast.Call):
                continue
            func = node.func
            name = func.attr if isinstance(func, ast.Attribute) else func.id if isinstance(func, ast.Name) else ""
            receiver = func.value if isinstance(func, ast.Attribute) else None
            on_tmp = (isinstance(receiver, ast.Name) and receiver.id == "tmp") or (
                node.args and isinstance(node.args[0], ast.Name) and node.args[0].id == "tmp")
            mode = next((a.value for a in node.args[1:2] if isinstance(a, ast.Constant)), None) if name == "open" else None
            mode = mode or next((k.value.value for k in node.keywords if k.arg == "mode" and isinstance(k.value, ast.Constant)), None)
            writes = name in ("write_text", "write_bytes", "savefig") or (
                name == "save" and isinstance(receiver, ast.Name) and receiver.id == "torch") or (
                name == "open" and isinstance(mode, str) and any(c in mode for c in "wax"))
            through_helper = isinstance(receiver, ast.Name) and receiver.id == "atomic"
            if writes and not on_tmp and not through_helper:
                offenders.append(f"{path.relative_to(ROOT)}:{node.lineno}: {ast.unparse(node)[:80]}")
    assert offenders == []
