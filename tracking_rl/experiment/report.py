"""Sweep reports: the library behind ``python -m tracking_rl.report`` and its Hydra callback.

Also a Hydra callback (``ReportCallback``) that writes the same files when a multirun ends.
Collects every ``eval.json`` under ``report.dir`` with its job's resolved config, groups the runs by the
``report.group_by`` config keys (seeds pooled), and writes ``report.csv``, ``report.md`` (mean, std and
count per metric), ``report.png`` (a bar per group and metric), ``report_errors.png`` (the image error against
time per group, from the runs' ``errors.csv``; IBVS tasks) and ``report.html`` into ``report.dir``; the table
also goes to the log. ``report.html`` is self-contained in ``report.dir`` (relative links, inline CSS, no script):
for a run directory its resolved config, metrics, plots and videos (``videos/*.webm|mp4``); for a sweep the table
and ``report.png``, then each group's plots (its first run's) and one video (the first of its runs that has one).
"""
from __future__ import annotations

import csv
import html
import json
import logging
import math
import textwrap
from pathlib import Path
from urllib.parse import quote

import yaml
from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

import tracking_rl.core.schema  # noqa: F401  (registers the config schema)
from tracking_rl.core import atomic
from tracking_rl.core.config import class_at
from tracking_rl.core.rundir import REPORT_LOCK, RunLock
from tracking_rl.experiment.checkpoint import upgrade_config
from tracking_rl.tasks.base import Task
from tracking_rl.tasks.plots import plt  # pyplot on the Agg backend (chosen there)

log = logging.getLogger("tracking_rl.report")


def _select(cfg: dict, key: str):
    """The value at the dotted ``key``; ``a|b``: the first of ``a``, ``b`` that is set (``policy|algo.name``: a
    classical law's name, else the trained algorithm's)."""
    if "|" in key:
        return next((v for v in (_select(cfg, k) for k in key.split("|")) if v is not None), None)
    node = cfg
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    return node


def collect(root: Path) -> list[tuple[dict, dict, Path]]:
    """``(config, eval, run directory)`` of every finished run under ``root`` (``root`` itself for a run directory);
    the config as today's schema reads it (``checkpoint.upgrade_config``)."""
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
        # a key added to the schema since the run: the default it ran with (a group label, not None)
        runs.append((upgrade_config(cfg) if isinstance(cfg, dict) else {}, results, ev.parent))
    return runs


def _label(value):
    """A config value as a group label: lists (``task.features``) become their ``[a, b]`` text."""
    return "[" + ", ".join(str(v) for v in value) + "]" if isinstance(value, list) else value


def group_key(cfg: dict, group_by: list[str]) -> tuple:
    """The group of a run's config: its labels of the ``group_by`` keys (a row of :func:`summarise` holds them)."""
    return tuple(_label(_select(cfg, k)) for k in group_by)


def summarise(runs, group_by: list[str], metrics: list[str]) -> list[dict]:
    groups: dict[tuple, list[dict]] = {}
    for cfg, ev, _ in runs:
        groups.setdefault(group_key(cfg, group_by), []).append(ev)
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


NOTES = "notes"  # a row's text columns after the metrics ({title: text}: report.reference), never averaged


def note_titles(rows: list[dict]) -> list[str]:
    """The text columns of the table: every row's ``NOTES`` titles, in order of appearance."""
    out: list[str] = []
    for r in rows:
        out += [t for t in r.get(NOTES, {}) if t not in out]
    return out


def cells(row: dict, group_by: list[str], metrics: list[str], notes: list[str] = ()) -> list[str]:
    """A row of the table as text: its group labels, run count, ``mean ± std`` per metric (``-`` if none), and
    its ``notes`` columns."""
    out = [str(row.get(k)) for k in group_by] + [str(row["runs"])]
    for m in metrics:
        out.append(f"{row[m + '_mean']:.3f} ± {row[m + '_std']:.3f}" if f"{m}_mean" in row else "-")
    return out + [str(row.get(NOTES, {}).get(t, "-")) for t in notes]


def add_reference(rows: list[dict], group_by: list[str], reference) -> None:
    """``report.reference``: the column ``title`` holding ``values[label]`` of each row's ``key`` label."""
    if not reference or reference.get("key") is None:
        return
    key = reference["key"]
    if key not in group_by:
        raise ValueError(f"report.reference.key: expected one of report.group_by {group_by}, got {key!r}")
    values = dict(reference.get("values") or {})
    for r in rows:
        r.setdefault(NOTES, {})[str(reference.get("title") or "reported")] = values.get(str(r[key]), "-")


def to_markdown(rows: list[dict], group_by: list[str], metrics: list[str]) -> str:
    notes = note_titles(rows)
    head = group_by + ["runs"] + metrics + notes
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(cells(r, group_by, metrics, notes)) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def default_metrics(runs) -> list[str]:
    """The metrics of ``report.metrics=null``: each run's task's ``report_metrics`` (``task._target_``), in order,
    without repeats; a run whose config names no task class (saved before tasks had one) adds ``mean_return``."""
    out: list[str] = []
    for cfg, *_ in runs:
        target = _select(cfg, "task._target_")
        out += [m for m in (class_at(target, Task, "report: a run's task._target_").report_metrics if target else Task.report_metrics) if m not in out]
    return out


def write_report(root: Path, group_by: list[str], metrics: list[str] | None,
                 reference=None) -> tuple[list[dict], list[str]]:
    """Write ``report.csv``, ``report.md``, ``report.png`` and ``report.html`` of the runs under ``root`` (a sweep,
    or one run directory: a group of one); returns the rows and the metrics tabulated (``metrics``, or
    :func:`default_metrics` when it is ``None``). ``reference`` (``report.reference``) adds a text column."""
    if not root.is_dir():
        raise FileNotFoundError(f"report.dir: no directory at {root}")
    runs = collect(root)
    if not runs:
        raise FileNotFoundError(f"report.dir: no eval.json under {root}")
    metrics = default_metrics(runs) if metrics is None else list(metrics)
    rows = summarise(runs, group_by, metrics)
    add_reference(rows, group_by, reference)

    with RunLock(root, REPORT_LOCK):  # one report writer at a time (a sweep's callback, a user's report)
        with atomic.writing(root / "report.csv") as tmp, tmp.open("w", newline="") as f:
            flat = [{**{k: v for k, v in r.items() if k != NOTES}, **r.get(NOTES, {})} for r in rows]
            cols: list[str] = []
            for r in flat:
                cols += [k for k in r if k not in cols]
            w = csv.DictWriter(f, fieldnames=cols)
            w.writeheader()
            w.writerows(flat)
        atomic.write_text(root / "report.md", to_markdown(rows, group_by, metrics))
        plot_report(rows, group_by, metrics, root / "report.png")
        groups: dict[tuple, list[Path]] = {}
        for cfg, _, run in runs:
            groups.setdefault(group_key(cfg, group_by), []).append(run)
        ordered = [groups[tuple(r[k] for k in group_by)] for r in rows]
        plot_error_curves(rows, group_by, ordered, root / "report_errors.png")
        atomic.write_text(root / "report.html", to_html(root, rows, group_by, metrics,
                                                        [groups[tuple(r[k] for k in group_by)] for r in rows]))
    return rows, metrics


def pooled_errors(runs: list[Path]) -> dict | None:
    """The ``errors.csv`` of ``runs`` (each a run's per-step statistics over its held-out episodes) pooled over the
    runs: per step the episodes still running and their mean and standard deviation of ``e_x``, ``e_y`` and the
    norm, as if all the runs' episodes were one set; ``None`` when no run has the file."""
    tables = []
    for run in runs:
        path = run / "errors.csv"
        if path.is_file():
            with path.open(newline="") as f:
                tables.append(list(csv.DictReader(f)))
    if not tables:
        return None
    steps = max(len(t) for t in tables)
    out: dict = {"time_s": [], "alive": []}
    for step in range(steps):
        rows = [t[step] for t in tables if step < len(t)]
        n = [int(r["alive"]) for r in rows]
        total = sum(n)
        out["time_s"].append(float(rows[0]["time_s"]))
        out["alive"].append(total)
        for c in ("e_x", "e_y", "norm"):
            m = [float(r[f"{c}_mean"]) for r in rows]
            s = [float(r[f"{c}_std"]) for r in rows]
            mean = sum(ni * mi for ni, mi in zip(n, m)) / total
            ss = sum((ni - 1) * si ** 2 + ni * (mi - mean) ** 2 for ni, mi, si in zip(n, m, s))
            out.setdefault(f"{c}_mean", []).append(mean)
            out.setdefault(f"{c}_std", []).append(math.sqrt(ss / (total - 1)) if total > 1 else 0.0)
    return out


def plot_error_curves(rows: list[dict], group_by: list[str], groups: list[list[Path]], path: Path) -> Path | None:
    """``report_errors.png``: the normalised image error against time, one line per group (each controller) with
    its +-1 std band over the held-out episodes still running (all seeds pooled), panels ``e_x``, ``e_y`` and
    ``||e||`` (the layout of the IBVS seed's Figs. 3-5), and the fraction of episodes still running."""
    curves = [(r, pooled_errors(g)) for r, g in zip(rows, groups)]
    curves = [(r, c) for r, c in curves if c is not None]
    if not curves:
        return None
    varying = [k for k in group_by if len({str(r.get(k)) for r, _ in curves}) > 1] or group_by
    fig, axes = plt.subplots(4, 1, figsize=(7.5, 9), sharex=True)
    for i, (r, c) in enumerate(curves):
        label = " ".join(str(r.get(k)) for k in varying)
        t = c["time_s"]
        for ax, name in zip(axes[:3], ("e_x", "e_y", "norm")):
            mean, std = c[f"{name}_mean"], c[f"{name}_std"]
            ax.plot(t, mean, color=f"C{i}", lw=1.4, label=label)
            ax.fill_between(t, [m - s for m, s in zip(mean, std)], [m + s for m, s in zip(mean, std)],
                            color=f"C{i}", alpha=0.12, lw=0)
        axes[3].plot(t, [a / c["alive"][0] for a in c["alive"]], color=f"C{i}", lw=1.4, label=label)
    for ax, name in zip(axes, ("normalised e_x", "normalised e_y", "||e||", "episodes running")):
        ax.set_ylabel(name, fontsize=8)
        ax.grid(alpha=0.3)
    axes[0].axhline(0.0, color="k", lw=0.5)
    axes[1].axhline(0.0, color="k", lw=0.5)
    axes[3].set_xlabel("time (s)")
    axes[0].legend(fontsize=7, ncol=2)
    axes[0].set_title("image error of the target, mean +- std over the held-out episodes still running", fontsize=9)
    fig.tight_layout()
    atomic.save_figure(fig, path, dpi=110)
    plt.close(fig)
    return path


VIDEO_TYPES = {".webm": "video/webm", ".mp4": "video/mp4"}
CSS = ("body{font-family:sans-serif;margin:1.5em;max-width:80em}table{border-collapse:collapse}"
       "td,th{border:1px solid #bbb;padding:.25em .6em;text-align:right}th{background:#eee}"
       "td:first-child{text-align:left}pre{background:#f6f6f6;padding:.8em;overflow:auto;font-size:85%}"
       "img,video{max-width:100%;margin:.3em}")


def _videos(run: Path) -> list[Path]:
    # videos/episode_<k> (evaluate, train), videos/<tracker>/ (mot_evaluate), videos/train/ (periodic, last)
    found = [p for p in (run / "videos").rglob("*") if p.suffix in VIDEO_TYPES]
    return sorted(found, key=lambda p: (p.parent.name == "train", str(p)))


def to_html(root: Path, rows: list[dict], group_by: list[str], metrics: list[str], runs: list[list[Path]]) -> str:
    """``report.html``: ``runs[i]`` are the run directories of ``rows[i]``. For a run directory (``root`` holds
    ``eval.json``) its metrics, every ``*.png``, its videos and its resolved config; for a sweep the table,
    ``report.png`` and each group's plots (its first run's) and first video. Links are relative to ``root``; no CSS
    or script is fetched."""
    esc = html.escape

    def src(p: Path) -> str:
        return esc(quote(p.relative_to(root).as_posix()))

    def media(pngs: list[Path], videos: list[Path]) -> list[str]:
        out = [f'<img src="{src(p)}" alt="{esc(p.name)}">' for p in pngs]
        return out + [f'<video controls muted loop preload="auto"><source src="{src(v)}" '
                      f'type="{VIDEO_TYPES[v.suffix]}"></video>' for v in videos]

    def table(head: list[str], body: list[list[str]]) -> str:
        return ("<table><tr>" + "".join(f"<th>{esc(h)}</th>" for h in head) + "</tr>"
                + "".join("<tr>" + "".join(f"<td>{esc(c)}</td>" for c in r) + "</tr>" for r in body) + "</table>")

    single = (root / "eval.json").is_file()
    parts = [f"<h1>{'Run' if single else 'Sweep'} report: {esc(root.name)}</h1>"]
    if single:
        results = atomic.read_json(root / "eval.json", who="report")
        conf = root / ".hydra" / "config.yaml"
        values = [[k, json.dumps(v) if isinstance(v, (dict, list)) else str(v)] for k, v in results.items()]
        parts += ["<h2>Metrics</h2>", table(["metric", "value"], values)]
        parts += ["<h2>Plots and videos</h2>", *media(sorted(root.glob("*.png")), _videos(root))]
        config = conf.read_text() if conf.is_file() else "(no .hydra/config.yaml)"
        parts += ["<h2>Config</h2>", f"<pre>{esc(config)}</pre>"]
    else:
        notes = note_titles(rows)
        parts += [table(group_by + ["runs"] + metrics + notes, [cells(r, group_by, metrics, notes) for r in rows])]
        parts += media([p for p in (root / "report.png", root / "report_errors.png") if p.is_file()], [])
        for r, group in zip(rows, runs):
            video = next((v for run in group for v in _videos(run)), None)
            label = ", ".join(f"{k}={r[k]}" for k in group_by) or "all runs"
            first = group[0].relative_to(root).as_posix()
            parts += [f"<h2>{esc(label)}</h2>", f"<p>{len(group)} run(s); the first: {esc(first)}</p>",
                      *media(sorted(group[0].glob("*.png")), [video] if video else [])]
    return ("<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>" + esc(f"report: {root.name}")
            + f"</title><style>{CSS}</style></head><body>\n" + "\n".join(parts) + "\n</body></html>\n")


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
        rows, metrics = write_report(root, group_by, config.report.metrics,
                                     OmegaConf.to_container(config.report.reference))
        log.info("report of %s:\n%s", root, to_markdown(rows, group_by, metrics))
