"""``python -m tracking_rl.report`` on a real sweep: the two classical laws (``policy=pid,ibvs``) evaluated by the
real ``tracking_rl.evaluate -m`` at a tiny budget, once per module; each test reports on its own copy.

* a ``report.group_by`` key or ``report.metrics`` entry that no run has is a one-line error that lists what the
  runs have (an ``a|b`` key is one when none of its alternatives is there);
* a report that cannot be made (a truncated ``errors.csv``, a metric that is not a number) writes nothing, and
  an earlier report stays byte for byte;
* the tables (``report.md``, the log, ``report.html``) show 4 significant digits, ``report.csv`` every digit.
"""
from __future__ import annotations

import csv
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tests import apps  # python -m commands from a fork server of pre-imported libraries (tests/apps.py)
import yaml

from tracking_rl.core.config import ConfigError
from tracking_rl.experiment.report import write_report

ROOT = Path(__file__).resolve().parents[1]
EVAL = ["eval.episodes=2", "env.max_steps=30"]


def app(*args: str) -> subprocess.CompletedProcess:
    """An app as a user runs it: without HYDRA_FULL_ERROR, so that a user's mistake is one line and exit 2."""
    env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
    return apps.run([sys.executable, "-m", *args], cwd=ROOT, env=env, capture_output=True, text=True,
                          timeout=600)


def report(directory: Path, *overrides: str) -> subprocess.CompletedProcess:
    return app("tracking_rl.report", f"report.dir={directory}", *overrides,
               f"hydra.run.dir={directory.parent / 'report_log'}")


def snapshot(directory: Path) -> dict[str, bytes]:
    """Every file of ``directory`` (runs included) but the logs, by relative path."""
    return {str(p.relative_to(directory)): p.read_bytes() for p in sorted(directory.rglob("*"))
            if p.is_file() and p.suffix != ".log"}


@pytest.fixture(scope="module")
def made(tmp_path_factory) -> Path:
    sweep = tmp_path_factory.mktemp("made") / "sweep"
    proc = app("tracking_rl.evaluate", "-m", "policy=pid,ibvs", *EVAL, f"hydra.sweep.dir={sweep}")
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert len(list(sweep.glob("*/eval.json"))) == 2 and len(list(sweep.glob("*/errors.csv"))) == 2
    return sweep


@pytest.fixture
def sweep(made, tmp_path) -> Path:
    return Path(shutil.copytree(made, tmp_path / "sweep"))


def runs_by_policy(sweep: Path) -> dict[str, Path]:
    return {yaml.safe_load((run / ".hydra" / "config.yaml").read_text())["policy"]: run
            for run in sorted(p.parent for p in sweep.glob("*/eval.json"))}


def test_a_group_by_key_or_metric_that_no_run_has_is_an_error_listing_what_the_runs_have(sweep):
    assert report(sweep, "report.group_by=[policy]").returncode == 0
    before = snapshot(sweep)

    proc = report(sweep, "report.group_by=[nosuch.key]")  # was: one row "None | 2", exit 0, report.md replaced
    assert proc.returncode == 2, proc.stderr[-2000:]
    line = proc.stderr.strip()
    head = "error: report.group_by: no run's config has 'nosuch.key'; expected a key the runs have: "
    assert "\n" not in line and line.startswith(head)
    have = line[len(head):].split(", ")
    assert have == sorted(have) and {"algo.*", "env.*", "policy", "preset", "seed", "task.*", "tuned"} <= set(have)

    proc = report(sweep, "report.group_by=[policy]", "report.metrics=[mean_return,nosuch_metric]")  # was: "-"s
    metrics = sorted({k for run in sweep.glob("*/eval.json") for k in json.loads(run.read_text())})
    assert proc.returncode == 2 and proc.stderr.strip() == (
        "error: report.metrics: no run's eval.json has 'nosuch_metric'; expected metrics the runs have: "
        + ", ".join(metrics))
    assert "mean_return" in metrics and "convergence_time_median_s" in metrics
    assert snapshot(sweep) == before  # nothing replaced

    # a|b: an error only when no run has either; it lists the keys of the nearest section the runs have
    with pytest.raises(ConfigError, match=r"^report.group_by: no run's config has 'algo.nosuch\|env.nosuch'; "
                                          r"expected a key the runs have under algo: algo._target_, .*algo.name, "):
        write_report(sweep, ["policy", "algo.nosuch|env.nosuch"], None)
    assert snapshot(sweep) == before
    # a present alternative, a key the runs have set to null, and a key of the schema that these runs (TD3's
    # config, evaluate's default algo) lack, DQN's algo.eps_end (experiment=ibvs_residual's algo.zero_init over a
    # DQN sweep), are groups as before
    assert not any(_has_eps_end(run) for run in runs_by_policy(sweep).values())
    rows, _ = write_report(sweep, ["nosuch|policy", "ablation", "algo.eps_end"], ["mean_return"])
    assert [(r["nosuch|policy"], r["ablation"], r["algo.eps_end"], r["runs"]) for r in rows] == \
        [("ibvs", None, None, 1), ("pid", None, None, 1)]


def _has_eps_end(run: Path) -> bool:
    return "eps_end" in yaml.safe_load((run / ".hydra" / "config.yaml").read_text())["algo"]


def _truncate_row(path: Path, row: int, fields: int) -> int:
    """Cut ``path`` (a CSV) inside data row ``row``, after its first ``fields`` fields; returns that row's line."""
    lines = path.read_text().splitlines()
    path.write_text("\n".join(lines[:row] + [",".join(lines[row].split(",")[:fields])]))
    return row + 1


def test_a_report_that_cannot_be_made_writes_nothing_and_keeps_the_earlier_one(made, tmp_path):
    fresh = Path(shutil.copytree(made, tmp_path / "fresh"))
    errors = runs_by_policy(fresh)["ibvs"] / "errors.csv"
    line = _truncate_row(errors, 6, 3)
    proc = report(fresh, "report.group_by=[policy]")  # was: a traceback after report.csv, .md and .png were written
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert proc.stderr.strip() == (f"error: report: {errors} line {line}: column e_x_std: expected a number, got "
                                   "nothing (a truncated or foreign errors.csv)")
    assert sorted(p.name for p in fresh.iterdir() if p.is_file()) == ["multirun.yaml"]  # no report file, no lock

    sweep = Path(shutil.copytree(made, tmp_path / "sweep"))
    assert report(sweep, "report.group_by=[policy]").returncode == 0
    before = snapshot(sweep)
    assert {"report.csv", "report.md", "report.png", "report_errors.png", "report.html"} <= set(before)
    run = runs_by_policy(sweep)["ibvs"]
    original = (run / "errors.csv").read_bytes()
    _truncate_row(run / "errors.csv", 6, 3)
    corrupt = snapshot(sweep)
    with pytest.raises(ValueError, match=r"errors.csv line 7: column e_x_std: expected a number, got nothing"):
        write_report(sweep, ["policy"], None)
    assert snapshot(sweep) == corrupt  # the earlier report untouched, no temporary left

    (run / "errors.csv").write_bytes(original)
    results = json.loads((run / "eval.json").read_text())
    (run / "eval.json").write_text(json.dumps({**results, "mean_return": None}))
    corrupt = snapshot(sweep)
    proc = report(sweep, "report.group_by=[policy]")  # was: a TypeError traceback
    assert proc.returncode == 2 and proc.stderr.strip() == (
        f"error: report: {run / 'eval.json'}: 'mean_return' is null; expected a number")
    assert snapshot(sweep) == corrupt
    assert {k: v for k, v in corrupt.items() if k.startswith("report")} == \
        {k: v for k, v in before.items() if k.startswith("report")}


def _four_digits(text: str, value: float) -> bool:
    """``text`` is ``value`` to 4 significant digits (``0`` for zero)."""
    if value == 0:
        return text == "0"
    digits = text.lstrip("-").replace(".", "").lstrip("0")
    return len(digits) == 4 and float(text) == float(f"{value:.4g}")


def test_tables_show_four_significant_digits_and_the_csv_every_digit(sweep):
    metrics = ["mean_return", "final_error_median", "mean_error", "control_effort"]
    proc = report(sweep, "report.group_by=[policy]", f"report.metrics=[{','.join(metrics)}]")
    assert proc.returncode == 0, proc.stderr[-2000:]
    runs = runs_by_policy(sweep)
    results = {policy: json.loads((run / "eval.json").read_text()) for policy, run in runs.items()}

    md = (sweep / "report.md").read_text().splitlines()
    assert md[0] == "| policy | runs | " + " | ".join(metrics) + " |"
    for line in md[2:]:
        policy, count, *cells = [c.strip() for c in line.strip("|").split("|")]
        assert count == "1"
        for m, cell in zip(metrics, cells, strict=True):
            mean, std = cell.split(" ± ")
            assert _four_digits(mean, results[policy][m]), (m, cell, results[policy][m])
            assert float(std) == 0.0
        assert line in proc.stdout + proc.stderr  # the table in the log is the same

    with (sweep / "report.csv").open(newline="") as f:
        rows = list(csv.DictReader(f))
    assert [r["policy"] for r in rows] == ["ibvs", "pid"]
    for r in rows:  # whole: the float's own repr, read back exactly
        assert [float(r[f"{m}_mean"]) for m in metrics] == [results[r["policy"]][m] for m in metrics]
        assert repr(results[r["policy"]]["mean_return"]) in (sweep / "report.csv").read_text()

    page = (sweep / "report.html").read_text()  # the sweep page: report.md's cells
    assert re.findall(r"<td>([^<]*)</td>", page) == [c.strip() for line in md[2:] for c in line.strip("|").split("|")]

    run = runs["pid"]  # a run directory's page: its eval.json, each number to 4 digits
    write_report(run, ["policy"], None)
    shown = dict(re.findall(r"<tr><td>([^<]*)</td><td>([^<]*)</td></tr>", (run / "report.html").read_text()))
    assert shown.keys() == results["pid"].keys()
    for k, v in results["pid"].items():
        assert shown[k] == str(v) if isinstance(v, int) else _four_digits(shown[k], v), (k, shown[k], v)
