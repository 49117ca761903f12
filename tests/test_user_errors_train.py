"""The train app on a user's mistakes and interruptions (issue 25): bad seeds, a logger without its package,
Ctrl-C, run directories that cannot be written, a run that failed before its first checkpoint, failed sweep
jobs. Each case runs the real app (a subprocess) or the real library on real files, at TINY's budget."""
import contextlib
import errno
import importlib.util
import json
import os
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests import apps  # python -m commands from a fork server of pre-imported libraries (tests/apps.py)
from omegaconf import DictConfig

from tracking_rl.core.config import ConfigError
from tracking_rl.core import rundir
from tracking_rl.core.rundir import RunDirError
from tracking_rl.experiment.training import train
from tracking_rl.experiment.validate import validate

from test_train import TINY  # the end-to-end tests' tiny budget (tests/ is on sys.path under pytest)

ROOT = Path(__file__).resolve().parents[1]


def app(*args, **kw):
    """``python -m <args>`` as a user runs it: without HYDRA_FULL_ERROR (conftest sets it for the tests)."""
    env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
    return apps.run([sys.executable, "-m", *args], cwd=ROOT, env=env, capture_output=True, text=True, **kw)


def popen(*args, **kw):
    env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
    return apps.Popen([sys.executable, "-m", *args], cwd=ROOT, env=env, text=True, **kw)


def lines(text: str) -> list[str]:
    return [line for line in text.splitlines() if line.strip()]


def wait_for(path: Path, proc, timeout=300):
    deadline = time.time() + timeout
    while not path.exists() and time.time() < deadline and proc.poll() is None:
        time.sleep(0.02)
    assert path.exists(), f"{path} never appeared (the run ended with {proc.poll()})"


# ---------------------------------------------------------------------------------------------- item 3: seeds
def _seed_keys(node: DictConfig, prefix: str = "") -> list[str]:
    out = []
    for key in node.keys():
        child = node._get_node(key)
        if isinstance(child, DictConfig):
            if not child._is_none():
                out += _seed_keys(child, f"{prefix}{key}.")
        elif "seed" in str(key):
            out.append(f"{prefix}{key}")
    return out


def test_every_seed_key_of_the_config_is_checked_naming_it(compose):
    keys = _seed_keys(compose(*TINY))
    assert {"seed", "eval.seed", "eval.val_seed"} <= set(keys), keys
    for key in keys:
        for bad in (-1, 2**63):
            with pytest.raises(ConfigError) as err:
                validate(compose(*TINY, f"{key}={bad}"))
            assert str(err.value) == f"{key}: expected an integer in [0, 2**63 - 1] (a seed), got {bad}"
    validate(compose(*TINY, "seed=0", "eval.seed=0", f"eval.val_seed={2**63 - 1}"))  # the bounds themselves


def test_a_negative_eval_seed_stops_the_app_at_start_up_and_leaves_no_run(tmp_path):
    proc = app("tracking_rl.train", *TINY, "eval.seed=-1", f"hydra.run.dir={tmp_path}")
    assert proc.returncode == 2
    assert lines(proc.stderr) == ["error: eval.seed: expected an integer in [0, 2**63 - 1] (a seed), got -1"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["train.log"]  # not claimed: no lock, .hydra, checkpoints


def test_a_run_killed_before_its_first_checkpoint_is_started_again_by_the_same_command(compose, tmp_path):
    """A run that stopped before it wrote checkpoints/last.pt (nothing to resume, no result) leaves a directory
    that the same command takes again: its leftovers are deleted and the run starts from the beginning."""
    once = [o for o in TINY if not o.startswith("checkpointing")] + ["checkpointing.every_frames=400"]  # last.pt at the end
    command = ["tracking_rl.train", "algo=dqn", *once, f"hydra.run.dir={tmp_path}"]
    proc = popen(*command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wait_for(tmp_path / "metrics.csv", proc)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert (tmp_path / ".hydra" / "config.yaml").is_file() and not (tmp_path / "checkpoints" / "last.pt").exists()
    # resume=true there says how to go on, and changes nothing
    with pytest.raises(RunDirError, match=r"stopped before its first checkpoint: drop resume=true to start it again"):
        train(compose("algo=dqn", *once, "resume=true"), tmp_path)
    assert (tmp_path / ".hydra" / "config.yaml").is_file()

    again = app(*command)
    assert again.returncode == 0, again.stderr[-3000:]
    assert "before its first checkpoint" in (tmp_path / "train.log").read_text()
    result = json.loads((tmp_path / "eval.json").read_text())
    assert result["train_frames"] == 400 and result["episodes"] == 3
    import csv

    with (tmp_path / "metrics.csv").open() as f:  # the rows of one whole run, none left from the killed one
        assert [int(r["frames"]) for r in csv.DictReader(f)] == [80, 160, 200, 240, 320, 400]


# ---------------------------------------------------------------------------------------------- item 4: loggers
@pytest.mark.parametrize("backend", ["wandb", "mlflow"])
def test_a_logger_without_its_package_is_one_line_before_the_directory_is_claimed(tmp_path, backend):
    if importlib.util.find_spec(backend) is not None:
        pytest.skip(f"{backend} is installed here: the test needs it absent")
    run = tmp_path / "run"
    proc = app("tracking_rl.train", *TINY, f"logger={backend}", f"hydra.run.dir={run}")
    assert proc.returncode == 2
    assert lines(proc.stderr) == [
        f"error: logger.backend: expected a logger whose package is installed, got {backend!r}: the {backend} "
        f"package is not installed here (pip install {backend}), or choose another logger (logger=csv | none | "
        "tensorboard)"]
    assert not (run / ".lock").exists() and not (run / ".hydra").exists()  # not claimed: the fixed command may use it


# ---------------------------------------------------------------------------------------------- item 5: Ctrl-C
def test_ctrl_c_ends_with_one_line_status_130_and_the_printed_command_finishes_the_run(tmp_path):
    longer = [o for o in TINY if not o.startswith("collector.total_frames")] + ["collector.total_frames=1200"]
    proc = popen("tracking_rl.train", "algo=dqn", *longer, f"hydra.run.dir={tmp_path}",
                 stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    last = tmp_path / "checkpoints" / "last.pt"
    wait_for(last, proc)
    proc.send_signal(signal.SIGINT)
    stderr = proc.communicate(timeout=120)[1]
    assert proc.returncode == 130
    assert not (tmp_path / "eval.json").exists(), "the run must stop mid-way for this test to mean anything"
    [line] = lines(stderr)
    assert line.startswith(f"interrupted: the last checkpoint is {last}; continue with: python -m tracking_rl.train ")
    assert line in (tmp_path / "train.log").read_text()
    argv = shlex.split(line.split("continue with: ", 1)[1])
    assert argv[:3] == ["python", "-m", "tracking_rl.train"] and argv[-2:] == [f"hydra.run.dir={tmp_path}", "resume=true"]
    resumed = app(*argv[2:])
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    assert json.loads((tmp_path / "eval.json").read_text())["train_frames"] == 1200


# ---------------------------------------------------------------------------------------------- item 6: run dirs
@contextlib.contextmanager
def tmpfs(path: Path, size: str):
    """A small tmpfs at ``path`` (root with CAP_SYS_ADMIN); the test is skipped where none can be mounted."""
    path.mkdir(parents=True)
    if os.geteuid() != 0:
        pytest.skip("mounting a tmpfs (a read-only or a full file system) needs root")
    made = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path)], capture_output=True, text=True)
    if made.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here ({made.stderr.strip()}): the container lacks CAP_SYS_ADMIN")
    try:
        yield path
    finally:
        subprocess.run(["umount", "-l", str(path)], check=True)


def fill(directory: Path) -> None:
    """Write into ``directory`` until its file system is full (a real ENOSPC)."""
    with open(directory / "filler", "wb", buffering=0) as f:
        try:
            while True:
                f.write(b"\0" * 65536)
        except OSError as err:
            assert err.errno == errno.ENOSPC


def test_the_error_line_of_real_os_errors(tmp_path):
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    with pytest.raises(OSError) as err:
        os.makedirs(a_file / "run" / "deeper")
    assert err.value.errno == errno.ENOTDIR
    assert rundir.describe_os_error(err.value) == f"{a_file / 'run'}: {a_file} is a file, not a directory"  # the first mkdir
    with pytest.raises(OSError) as err:  # the path itself is a file
        os.makedirs(a_file)
    assert rundir.describe_os_error(err.value) == f"{a_file}: a file, not a directory"

    locked = tmp_path / "locked"
    locked.mkdir(mode=0o555)
    if os.geteuid() == 0:  # root passes permission checks: the operation runs as nobody in a child process
        read, write = os.pipe()
        pid = os.fork()
        if pid == 0:  # pragma: no cover - the child
            try:
                os.setuid(65534)
                os.mkdir(locked / "run")
            except OSError as child_err:
                os.write(write, rundir.describe_os_error(child_err).encode())
            os._exit(0)
        os.close(write)
        os.waitpid(pid, 0)
        line = os.read(read, 4096).decode()
        os.close(read)
    else:
        with pytest.raises(OSError) as err:
            os.mkdir(locked / "run")
        line = rundir.describe_os_error(err.value)
    assert line == f"{locked / 'run'}: permission denied"


def test_the_error_line_of_a_read_only_and_of_a_full_file_system(tmp_path):
    with tmpfs(tmp_path / "mnt", "256k") as mnt:
        fill(mnt)
        with pytest.raises(OSError) as err:
            with open(mnt / "more", "wb") as f:
                f.write(b"\0" * 65536)
        assert err.value.errno == errno.ENOSPC
        assert err.value.filename is None  # a failed write names no file: the caller says where it wrote
        assert rundir.describe_os_error(err.value, mnt / "more") == f"{mnt / 'more'}: no space left on tmpfs mounted at {mnt}"
        subprocess.run(["mount", "-o", "remount,ro", str(mnt)], check=True)
        with pytest.raises(OSError) as err:
            os.mkdir(mnt / "run")
        assert err.value.errno == errno.EROFS
        assert rundir.describe_os_error(err.value) == f"{mnt / 'run'}: read-only file system (tmpfs mounted at {mnt})"
        with pytest.raises(RunDirError) as err:
            rundir.check_writable(mnt / "run", "hydra.run.dir")
        assert str(err.value) == (f"hydra.run.dir: {mnt / 'run'}: read-only file system (tmpfs mounted at {mnt}); "
                                  "expected a directory this process can create and write")
        assert sorted(p.name for p in mnt.iterdir()) == ["filler", "more"]


def test_a_run_dir_under_a_file_is_one_line_and_creates_nothing(tmp_path):
    a_file = tmp_path / "a_file"
    a_file.write_text("mine")
    proc = app("tracking_rl.train", *TINY, f"hydra.run.dir={a_file}/run")
    assert proc.returncode == 2
    assert lines(proc.stderr) == [f"error: hydra.run.dir: {a_file}/run: {a_file} is a file, not a directory; "
                                  "expected a directory this process can create and write"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file"] and a_file.read_text() == "mine"


def test_a_read_only_or_full_file_system_is_one_line_and_a_run_stopped_by_a_full_disk_is_taken_again(tmp_path):
    with tmpfs(tmp_path / "mnt", "2m") as mnt:
        # the disk fills during the run: the first full checkpoint (last.pt, the replay buffer, 16 MB) does not fit
        command = ["tracking_rl.train", "algo=dqn", *TINY, f"hydra.run.dir={mnt}/run"]
        proc = app(*command)
        assert proc.returncode == 2
        assert lines(proc.stderr) == [f"error: hydra.run.dir: {mnt}/run/checkpoints/last.pt: no space left on tmpfs "
                                      f"mounted at {mnt}; free some space, then run the same command again (with resume=true "
                                      "once the run has a checkpoint)"]
        assert not list(mnt.rglob("*.tmp")) and not (mnt / "run" / "checkpoints" / "last.pt").exists()
        subprocess.run(["mount", "-o", "remount,size=64m", str(mnt)], check=True)
        again = app(*command)
        assert again.returncode == 0, again.stderr[-3000:]
        assert json.loads((mnt / "run" / "eval.json").read_text())["train_frames"] == 400

        fill(mnt)  # full before the run starts
        proc = app(*command[:-1], f"hydra.run.dir={mnt}/full")
        assert lines(proc.stderr) == [f"error: hydra.run.dir: {mnt}/full: no space left on tmpfs mounted at {mnt}; "
                                      "expected a directory this process can create and write"]
        subprocess.run(["mount", "-o", "remount,ro", str(mnt)], check=True)
        proc = app(*command[:-1], f"hydra.run.dir={mnt}/ro")
        assert proc.returncode == 2
        assert lines(proc.stderr) == [f"error: hydra.run.dir: {mnt}/ro: read-only file system (tmpfs mounted at {mnt}); "
                                      "expected a directory this process can create and write"]
        assert sorted(p.name for p in mnt.iterdir()) == ["filler", "run"]


# ---------------------------------------------------------------------------------------------- item 10: sweeps
def test_a_failed_sweep_job_writes_its_error_line_into_its_log(tmp_path):
    proc = app("tracking_rl.train", "-m", *TINY, "env.num_envs=-3", f"hydra.sweep.dir={tmp_path}")
    assert proc.returncode != 0
    [log] = list(tmp_path.glob("*/train.log"))
    assert "env.num_envs: expected a positive integer, got -3" in log.read_text()


# ---------------------------------------------------------------------------------- item 12: errors before torch
@pytest.mark.parametrize("bad", ["env.num_envs=0", "seed=-1", "+algo.nosuch=1", "eval.select=nosuch",
                                 "tuned=nosuch"])  # an optional group: Hydra itself passes over a missing option
def test_a_config_error_stops_train_before_torch_is_imported(tmp_path, bad):
    """validate's first stage (check_config) runs before the app imports torch and TorchRL: Python's import log
    (``-X importtime``) of the refused run names no torch module."""
    env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
    proc = subprocess.run([sys.executable, "-X", "importtime", "-m", "tracking_rl.train", *TINY, bad,
                           f"hydra.run.dir={tmp_path / 'run'}"], cwd=ROOT, env=env, capture_output=True, text=True)
    assert proc.returncode == 2
    errors = [line for line in lines(proc.stderr) if not line.startswith("import time:")]
    assert len(errors) == 1 and errors[0].startswith("error: "), errors
    assert bad.split("=")[0].lstrip("+") in errors[0]
    imported = {line.split("|")[-1].strip() for line in lines(proc.stderr) if line.startswith("import time:")}
    assert "tracking_rl.experiment.validate" in imported  # the log is the app's
    assert not {m for m in imported if m == "torch" or m.startswith("torch.")}, "torch was imported before the error"
