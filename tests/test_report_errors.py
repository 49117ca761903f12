"""The controller comparison's pieces: per-run error tables (errors.csv) pooled exactly over runs, the
error-versus-time figure, and the ``policy|algo.name`` group label over a sweep of the classical laws."""
from __future__ import annotations

import csv
import sys

import pytest

from tests import apps  # python -m commands from a fork server of pre-imported libraries (tests/apps.py)
import torch

from tracking_rl.experiment.report import pooled_errors, write_report
from tracking_rl.tasks.plots import error_table, write_error_table


def _traces(episodes: int, steps: int, seed: int) -> dict:
    g = torch.Generator().manual_seed(seed)
    lengths = torch.randint(3, steps + 1, (episodes,), generator=g)
    alive = torch.arange(steps)[None, :] < lengths[:, None]
    return {"error": torch.randn(episodes, steps, 2, generator=g), "alive": alive, "time": torch.arange(steps) * 0.1}


def test_pooling_run_tables_equals_the_table_of_all_episodes(tmp_path):
    parts = [_traces(5, 12, 0), _traces(7, 9, 1)]
    runs = []
    for i, tr in enumerate(parts):
        run = tmp_path / f"run{i}"
        run.mkdir()
        write_error_table(tr, run / "errors.csv")
        runs.append(run)
    pooled = pooled_errors(runs)
    steps = 12
    pad = lambda x: torch.nn.functional.pad(x, (0, 0, 0, steps - x.shape[1])) if x.dim() == 3 else \
        torch.nn.functional.pad(x, (0, steps - x.shape[1]))  # noqa: E731
    both = {"error": torch.cat([pad(p["error"]) for p in parts]), "alive": torch.cat([pad(p["alive"]) for p in parts]),
            "time": torch.arange(steps) * 0.1}
    whole = error_table(both)
    assert pooled["alive"] == [r["alive"] for r in whole]
    for c in ("e_x_mean", "e_x_std", "e_y_mean", "e_y_std", "norm_mean", "norm_std"):
        assert pooled[c] == pytest.approx([r[c] for r in whole], rel=1e-9, abs=1e-12)
    with (runs[0] / "errors.csv").open(newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == int(parts[0]["alive"].any(0).sum()) and int(rows[0]["alive"]) == 5


def test_a_sweep_of_the_classical_laws_reports_one_row_per_law_and_their_error_curves(tmp_path):
    sweep = tmp_path / "sweep"
    proc = apps.run([sys.executable, "-m", "tracking_rl.evaluate", "-m", "experiment=ibvs_laws",
                           "eval.episodes=3", "env.max_steps=30", f"hydra.sweep.dir={sweep}"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert sorted(p.name for p in sweep.iterdir() if p.is_dir()) == ["0_pid", "1_ibvs"]
    rows, metrics = write_report(sweep, ["preset", "policy|algo.name", "tuned"], None)
    assert [(r["preset"], r["policy|algo.name"], r["tuned"], r["runs"]) for r in rows] == \
        [("ideal", "ibvs", None, 1), ("ideal", "pid", None, 1)]
    assert metrics[:3] == ["convergence_time_median_s", "converged_rate", "lost_rate"] and "control_effort" in metrics
    assert (sweep / "report_errors.png").stat().st_size > 10_000
    assert "report_errors.png" in (sweep / "report.html").read_text()

    # report.reference: a text column keyed by a group label (what a source reports), never averaged
    reference = {"key": "policy|algo.name", "title": "seed reports", "values": {"pid": "about 9 s"}}
    rows, _ = write_report(sweep, ["preset", "policy|algo.name", "tuned"], None, reference)
    md = (sweep / "report.md").read_text().splitlines()
    assert md[0].endswith("| seed reports |") and md[2].endswith("| - |") and md[3].endswith("| about 9 s |")
    with (sweep / "report.csv").open(newline="") as f:
        assert [r["seed reports"] for r in csv.DictReader(f)] == ["-", "about 9 s"]
    assert "<th>seed reports</th>" in (sweep / "report.html").read_text()
    with pytest.raises(ValueError, match=r"report.reference.key: expected one of report.group_by"):
        write_report(sweep, ["preset"], None, reference)
