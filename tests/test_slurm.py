"""``hydra/launcher=slurm`` on a real SLURM: the single-node cluster of tests/slurm_cluster.py.

A two-job sweep (td3, seeds 0 and 1, tests/test_train.py's TINY budget) goes through sbatch as one job array; both
jobs write their run directory and ``eval.json``, SLURM's accounting shows them completed in the partition with
the resources the command asked for, and ``report`` pools the two seeds. The README's own SLURM command runs on the
same cluster in tests/test_readme.py.
"""
from __future__ import annotations

import csv
import json
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests import apps  # python -m commands from a fork server of pre-imported libraries (tests/apps.py)

from tests.slurm_cluster import XDIST_GROUP
from tests.test_train import IBVS_KEYS, TINY

pytestmark = pytest.mark.xdist_group(XDIST_GROUP)  # beside the README's SLURM command: one cluster, one worker

#: what this test asks of each job: one core, so that the two jobs run side by side on two
RESOURCES = {"timeout_min": 10, "cpus_per_task": 1, "mem_gb": 2}
WARNING = re.compile(r"warning", re.IGNORECASE)


def _logs(sweep: Path) -> str:
    """submitit's per-job logs: where a job's own error is."""
    out = []
    for log in sorted((sweep / ".submitit").glob("*/*_log.*")):
        text = log.read_text(errors="replace").splitlines()
        out.append(f"--- {log.relative_to(sweep)}\n" + "\n".join(text[-30:]))
    return "\n".join(out) or "(no submitit logs)"


def _app(cluster, cwd: Path, sweep: Path, module: str, *overrides: str, timeout: float = 600) -> str:
    shown = f"python -m {module} {' '.join(overrides)}"
    try:
        proc = apps.run([sys.executable, "-m", module, *overrides], cwd=cwd, env=dict(cluster.env, HYDRA_FULL_ERROR="1"),
                              capture_output=True, text=True, timeout=timeout, check=False)
    except subprocess.TimeoutExpired as e:
        raise AssertionError(f"{shown}\nstill running after {timeout:.0f} s\n{_logs(sweep)}\n{cluster.diagnostics()}") from e
    assert proc.returncode == 0, (f"{shown}\nexited {proc.returncode}\nstderr:\n{proc.stderr[-4000:]}\n"
                                  f"{_logs(sweep)}\n{cluster.diagnostics()}")
    return proc.stdout + proc.stderr


def test_a_two_job_sweep_runs_on_slurm_and_report_pools_it(slurm_cluster, tmp_path):
    sweep = tmp_path / "sweep"
    log = _app(slurm_cluster, tmp_path, sweep, "tracking_rl.train", "-m", "hydra/launcher=slurm",
               f"hydra.launcher.partition={slurm_cluster.partition}",
               *(f"hydra.launcher.{k}={v}" for k, v in RESOURCES.items()),
               "algo=td3", "seed=0,1", *TINY, f"hydra.sweep.dir={sweep}")
    warnings = [line for line in log.splitlines() if WARNING.search(line)]
    assert not warnings, "warnings in the launcher's log:\n" + "\n".join(warnings[:20])

    # both jobs wrote their run, with their own seed
    evals = sorted(sweep.glob("*/eval.json"))
    assert [p.parent.name for p in evals] == ["0_ibvs_td3_seed0", "1_ibvs_td3_seed1"], _logs(sweep)
    results = [json.loads(p.read_text()) for p in evals]
    for res in results:
        assert set(IBVS_KEYS) <= set(res) and res["episodes"] == 3 and res["train_frames"] == 400, res
    assert results[0] != results[1]  # two seeds, two runs
    for seed, p in enumerate(evals):
        assert f"seed={seed}" in (p.parent / ".hydra" / "overrides.yaml").read_text()

    # ... as the two tasks of one job array, which SLURM ran to completion with what the command asked for
    tasks = sorted(d.name for d in (sweep / ".submitit").iterdir() if re.fullmatch(r"\d+_\d+", d.name))
    assert len(tasks) == 2 and {t.split("_")[0] for t in tasks} == {tasks[0].split("_")[0]}, tasks
    array = tasks[0].split("_")[0]
    # (the launcher returns on the jobs' results, which they write just before they end)
    deadline = time.monotonic() + 60
    while True:
        acct = slurm_cluster.run("sacct", "-X", "-n", "-P", "-j", array, "-o", "JobID,State,Partition,AllocCPUS,Timelimit,NodeList")
        rows = sorted(line.split("|") for line in acct.stdout.split())
        if rows and all(len(row) > 1 and row[1] not in ("RUNNING", "COMPLETING") for row in rows) or time.monotonic() > deadline:
            break
        time.sleep(0.5)
    assert rows == [[t, "COMPLETED", slurm_cluster.partition, str(RESOURCES["cpus_per_task"]),
                     f"00:{RESOURCES['timeout_min']:02d}:00", slurm_cluster.node] for t in tasks], \
        f"sacct:\n{acct.stdout}{acct.stderr}"
    script = (sweep / ".submitit" / array / f"{array}_submission.sh").read_text()
    assert f"#SBATCH --mem={RESOURCES['mem_gb']}GB" in script and f"#SBATCH --partition={slurm_cluster.partition}" in script

    # report pools the two seeds
    _app(slurm_cluster, tmp_path, sweep, "tracking_rl.report", f"report.dir={sweep}", f"hydra.run.dir={sweep / 'report_log'}")
    with (sweep / "report.csv").open() as f:
        table = list(csv.DictReader(f))
    assert [(r["algo.name"], r["runs"]) for r in table] == [("td3", "2")], table
    mean = sum(r["mean_return"] for r in results) / 2
    assert abs(float(table[0]["mean_return_mean"]) - mean) < 1e-6
    assert "td3" in (sweep / "report.md").read_text()
