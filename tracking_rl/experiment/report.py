"""Sweep reports: the library behind ``python -m tracking_rl.report`` and its Hydra callback.

Also a Hydra callback (``ReportCallback``) that writes the same files when a multirun ends.
Collects every ``eval.json`` under ``report.dir`` with its job's resolved config, groups the runs by the
``report.group_by`` config keys (seeds pooled), and writes ``report.csv``, ``report.md`` (mean, std and
count per metric) and ``report.png`` (a bar per group and metric) into ``report.dir``; the table also goes to the log.
"""
from __future__ import annotations

import csv
import logging
import math
import textwrap
from pathlib import Path

import yaml
from hydra.experimental.callback import Callback
from omegaconf import DictConfig

import tracking_rl.core.schema  # noqa: F401  (registers the config schema)
from tracking_rl.core import atomic
from tracking_rl.core.config import class_at
from tracking_rl.core.rundir import REPORT_LOCK, RunLock
from tracking_rl.tasks.base import Task
from tracking_rl.tasks.plots import plt  # pyplot on the Agg backend (chosen there)

log = logging.getLogger("tracking_rl.report")


def _select(cfg: dict, key: str):
    node = cfg
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    return node


def collect(root: Path) -> list[tuple[dict, dict]]:
    """``(config, eval)`` pairs of every finished run under ``root``."""
    runs = []
    for ev in sorted(root.rglob("eval.json")):
        conf = ev.parent / ".hydra" / "config.yaml"
        try:
            cfg = yaml.safe_load(conf.read_text()) if conf.is_file() else {}
        except yaml.YAMLError as err:
            raise ValueError(f"report: {conf} is not a readable config ({str(err).splitlines()[0]})") from None
        results = atomic.read_json(ev, who="report")
        if not isinstance(results, dict):
            raise ValueError(f"report: {ev}: expected a JSON object of metrics, got {type(results).__name__}")
        runs.append((cfg if isinstance(cfg, dict) else {}, results))
    return runs


def _label(value):
    """A config value as a group label: lists (``task.features``) become their ``[a, b]`` text."""
    return "[" + ", ".join(str(v) for v in value) + "]" if isinstance(value, list) else value


def summarise(runs, group_by: list[str], metrics: list[str]) -> list[dict]:
    groups: dict[tuple, list[dict]] = {}
    for cfg, ev in runs:
        groups.setdefault(tuple(_label(_select(cfg, k)) for k in group_by), []).append(ev)
    rows = []
    for key, evs in sorted(groups.items(), key=lambda kv: tuple(str(x) for x in kv[0])):
        row = dict(zip(group_by, key))
        row["runs"] = len(evs)
        for m in metrics:
            vals = [float(e[m]) for e in evs if m in e]
            if not vals:
                continue
            mean = sum(vals) / len(vals)
            std = math.sqrt(sum((v - mean) ** 2 for v in vals) / (len(vals) - 1)) if len(vals) > 1 else 0.0
            row[f"{m}_mean"], row[f"{m}_std"] = mean, std
        rows.append(row)
    return rows


def to_markdown(rows: list[dict], group_by: list[str], metrics: list[str]) -> str:
    head = group_by + ["runs"] + metrics
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        cells = [str(r.get(k)) for k in group_by] + [str(r["runs"])]
        for m in metrics:
            cells.append(f"{r[m + '_mean']:.3f} ± {r[m + '_std']:.3f}" if f"{m}_mean" in r else "-")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def default_metrics(runs) -> list[str]:
    """The metrics of ``report.metrics=null``: each run's task's ``report_metrics`` (``task._target_``), in order,
    without repeats; a run whose config names no task class (saved before tasks had one) adds ``mean_return``."""
    out: list[str] = []
    for cfg, _ in runs:
        target = _select(cfg, "task._target_")
        out += [m for m in (class_at(target, Task, "report: a run's task._target_").report_metrics if target else Task.report_metrics) if m not in out]
    return out


def write_report(root: Path, group_by: list[str], metrics: list[str] | None) -> tuple[list[dict], list[str]]:
    """Write ``report.csv``, ``report.md`` and ``report.png`` of the runs under ``root``; returns the rows and the
    metrics tabulated (``metrics``, or :func:`default_metrics` when it is ``None``)."""
    if not root.is_dir():
        raise FileNotFoundError(f"report.dir: no directory at {root}")
    runs = collect(root)
    if not runs:
        raise FileNotFoundError(f"report.dir: no eval.json under {root}")
    metrics = default_metrics(runs) if metrics is None else list(metrics)
    rows = summarise(runs, group_by, metrics)

    with RunLock(root, REPORT_LOCK):  # one report writer at a time (a sweep's callback, a user's report)
        with atomic.writing(root / "report.csv") as tmp, tmp.open("w", newline="") as f:
            cols: list[str] = []
            for r in rows:
                cols += [k for k in r if k not in cols]
            w = csv.DictWriter(f, fieldnames=cols)
            w.writeheader()
            w.writerows(rows)
        atomic.write_text(root / "report.md", to_markdown(rows, group_by, metrics))
        plot_report(rows, group_by, metrics, root / "report.png")
    return rows, metrics


def plot_report(rows: list[dict], group_by: list[str], metrics: list[str], path: Path) -> Path | None:
    """One bar chart per metric of a sweep report: each group's mean with its std over seeds as error bars."""
    metrics = [m for m in metrics if any(f"{m}_mean" in r for r in rows)]
    if not rows or not metrics:
        return None

    varying = [k for k in group_by if len({str(x.get(k)) for x in rows}) > 1]  # label groups by what differs
    labels = [textwrap.fill(" ".join(str(r.get(k)) for k in varying), 16) or "all" for r in rows]
    fig, axes = plt.subplots(1, len(metrics), figsize=(2.2 + 2.0 * len(metrics) * max(1, len(rows)) / 2, 3.6),
                             squeeze=False)
    for ax, m in zip(axes[0], metrics):
        mean = [r.get(f"{m}_mean", float("nan")) for r in rows]
        std = [r.get(f"{m}_std", 0.0) for r in rows]
        ax.bar(range(len(rows)), mean, yerr=std, capsize=4, color="C0", alpha=0.8)
        ax.set_xticks(range(len(rows)), labels, fontsize=6)
        ax.set_title(m, fontsize=8)
        ax.grid(axis="y", alpha=0.3)
    fig.suptitle(f"mean ± std over {', '.join(str(r['runs']) for r in rows)} runs", fontsize=8)
    fig.tight_layout()
    atomic.save_figure(fig, path, dpi=110)
    plt.close(fig)
    return path


class ReportCallback(Callback):
    """Hydra callback: when a multirun ends, write the report of its sweep directory (``report.group_by`` /
    ``report.metrics`` of the experiment). Enable with ``hydra.callbacks.report._target_=tracking_rl.experiment.report.ReportCallback``."""

    def on_multirun_end(self, config: DictConfig, **kwargs) -> None:
        root = Path(config.hydra.sweep.dir)
        group_by = list(config.report.group_by)
        rows, metrics = write_report(root, group_by, config.report.metrics)
        log.info("report of %s:\n%s", root, to_markdown(rows, group_by, metrics))
