"""Hydra multirun: the basic launcher (and report on its sweep), joblib and submitit (local), on tiny configs; the
Optuna sweeper's runs are tests/test_studies.py's."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import yaml

from tests import apps  # python -m commands from a fork server of pre-imported libraries (tests/apps.py)
from tests.test_train import ROOT, TINY, run_app


def _evals(sweep: Path):
    return sorted(sweep.rglob("eval.json"))


def test_basic_multirun_over_algorithms_and_seeds_and_its_report(tmp_path):
    """The basic sweeper runs the product of two keys, one job directory each, four different runs; report pools
    each algorithm's seeds (one sweep for both: the report needs a sweep over seeds)."""
    run_app("tracking_rl.train", "-m", "algo=dqn,ddqn", "seed=0,1", *TINY, f"hydra.sweep.dir={tmp_path}")
    evals = _evals(tmp_path)
    assert len(evals) == 4
    names = sorted(p.parent.name for p in evals)
    assert names == ["0_ibvs_dqn_seed0", "1_ibvs_dqn_seed1", "2_ibvs_ddqn_seed0", "3_ibvs_ddqn_seed1"]
    curves = {(p.parent / "metrics.csv").read_text() for p in evals}
    assert len(curves) == 4  # four different runs, not four copies

    run_app("tracking_rl.report", f"report.dir={tmp_path}", f"hydra.run.dir={tmp_path / 'report_log'}")
    import csv

    with (tmp_path / "report.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert [(r["algo.name"], r["runs"]) for r in rows] == [("ddqn", "2"), ("dqn", "2")]
    for r in rows:
        name = r["algo.name"]
        vals = [json.loads(p.read_text())["mean_return"] for p in tmp_path.glob(f"*_{name}_seed*/eval.json")]
        assert abs(float(r["mean_return_mean"]) - sum(vals) / 2) < 1e-6
    assert "± " in (tmp_path / "report.md").read_text()
    assert (tmp_path / "report.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_buffer_and_gamma_sweep_with_the_joblib_launcher(tmp_path):
    run_app("tracking_rl.train", "-m", "hydra/launcher=parallel", "algo=dddqn", "algo.gamma=0.9,0.99",
            "buffer=uniform,prioritized", *TINY, f"hydra.sweep.dir={tmp_path}")
    evals = _evals(tmp_path)
    assert len(evals) == 4
    cfgs = [yaml.safe_load((p.parent / ".hydra" / "config.yaml").read_text()) for p in evals]
    assert sorted((c["algo"]["gamma"], c["buffer"]["kind"]) for c in cfgs) == [
        (0.9, "prioritized"), (0.9, "uniform"), (0.99, "prioritized"), (0.99, "uniform")]


def test_submitit_local_launcher(tmp_path):
    run_app("tracking_rl.train", "-m", "hydra/launcher=local_queue", "algo=per_ddpg", *TINY, f"hydra.sweep.dir={tmp_path}")
    evals = _evals(tmp_path)
    assert len(evals) == 1 and (tmp_path / ".submitit").is_dir()
    cfg = yaml.safe_load((evals[0].parent / ".hydra" / "config.yaml").read_text())
    assert cfg["buffer"]["kind"] == "prioritized"  # per_ddpg brings prioritized replay


def test_slurm_launcher_config_composes_for_clusters():
    """SLURM cannot run here: check the launcher config resolves to submitit's SLURM launcher with our defaults."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    GlobalHydra.instance().clear()
    with initialize_config_dir(version_base="1.3", config_dir=str(Path(__file__).resolve().parents[1] / "conf")):
        cfg = compose("config", overrides=["hydra/launcher=slurm", "hydra.launcher.partition=gpu"], return_hydra_config=True)
    GlobalHydra.instance().clear()
    launcher = cfg.hydra.launcher
    assert launcher._target_.endswith("submitit_launcher.SlurmLauncher")
    assert launcher.partition == "gpu" and launcher.cpus_per_task == 2 and launcher.timeout_min == 120


def _children(pid: int) -> dict[int, str]:
    """The live child processes of ``pid``: their command lines, by pid (a zombie counts as gone)."""
    out = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            state, ppid = stat.read_text().rsplit(")", 1)[1].split()[:2]
            cmd = (stat.parent / "cmdline").read_bytes().replace(b"\0", b" ").decode()
        except (OSError, ValueError):
            continue
        if int(ppid) == pid and state != "Z":
            out[int(stat.parent.name)] = cmd
    return out


def _alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def test_parallel_workers_stop_when_their_sweep_is_killed(tmp_path):
    """tracking_rl/core/orphan.py: joblib's loky workers outlive a killed parent; ours stop within the grace
    period (a KeyboardInterrupt as the parent goes, os._exit at the latest), leaving a checkpoint to resume."""
    long = [o for o in TINY if not o.startswith("collector.total_frames")] + ["collector.total_frames=400000"]
    proc = apps.Popen([sys.executable, "-m", "tracking_rl.train", "-m", "hydra/launcher=parallel", "seed=0,1",
                       *long, f"hydra.sweep.dir={tmp_path}"], cwd=ROOT, start_new_session=True,
                      env=dict(os.environ, TRACKING_RL_TEST_LOKY_FORK="0"),  # loky's own workers, as users get them
                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 240
        while len(list(tmp_path.glob("*/checkpoints/last.pt"))) < 2:  # both jobs are training
            assert proc.poll() is None and time.monotonic() < deadline, "the sweep did not start two jobs"
            time.sleep(1)
        workers = [pid for pid, cmd in _children(proc.pid).items() if "loky" in cmd and "resource_tracker" not in cmd]
        assert len(workers) >= 2, _children(proc.pid)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        killed = time.monotonic()
        deadline = killed + 60
        while any(_alive(pid) for pid in workers) and time.monotonic() < deadline:
            time.sleep(0.05)
        gone_s = time.monotonic() - killed
        assert not any(_alive(pid) for pid in workers), "a worker went on after its sweep was killed"
        # the README's "within a second": the watchdog polls every 0.5 s, the job unwinds, the worker exits
        print(f"workers gone {gone_s:.2f} s after their sweep was killed")
        assert gone_s < 2.5, f"the workers lingered {gone_s:.1f} s after their sweep was killed"
        assert len(list(tmp_path.glob("*/eval.json"))) == 0  # stopped mid-run, not run to the end
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
