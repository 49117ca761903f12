"""Sweep reports: the library behind ``python -m tracking_rl.report`` and its Hydra callback.

Also a Hydra callback (``ReportCallback``) that writes the same files when a multirun ends.
Collects every ``eval.json`` under ``report.dir`` with its job's resolved config, groups the runs by the
``report.group_by`` config keys (seeds pooled), and writes ``report.csv``, ``report.md`` (mean, std and
count per metric), ``report.png`` (a bar per group and metric), ``report_errors.png`` (the image error against
time per group, from the runs' ``errors.csv``; IBVS tasks) and ``report.html`` into ``report.dir``; the table
also goes to the log. ``report.html`` is self-contained in ``report.dir`` (relative links, inline CSS, no script):
for a run directory its resolved config, metrics, plots and videos (``videos/*.webm|mp4``); for a sweep the table
and ``report.png``, then each group's plots (its first run's) and one video (the first of its runs that has one).

Everything is read and checked before the first file is written: a ``report.group_by`` key or ``report.metrics``
entry that no run has, a run's non-numeric metric or a malformed ``errors.csv`` is a one-line error, and then no
report file is replaced (an earlier report stays as it was). The tables (``report.md``, the log, ``report.html``)
show numbers to 4 significant digits (:func:`fmt`); ``report.csv`` keeps them whole.
"""
from __future__ import annotations

import contextlib
import csv
import functools
import html
import io
import json
import logging
import math
import textwrap
from pathlib import Path
from urllib.parse import quote

import yaml
from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

from tracking_rl.core import atomic, schema  # schema: registers the config schema
from tracking_rl.core.config import ConfigError, class_at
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


def _has(cfg: dict, key: str) -> bool:
    """Whether the dotted ``key`` (any alternative of ``a|b``) is in ``cfg``, set or null."""
    for alt in key.split("|"):
        node, found = cfg, True
        for part in alt.split("."):
            if not isinstance(node, dict) or part not in node:
                found = False
                break
            node = node[part]
        if found:
            return True
    return False


def _keys_near(configs: list[dict], key: str) -> tuple[str, list[str]]:
    """The section of the runs' configs nearest to ``key`` (its longest prefix that is a section of some run; ``""``
    for the top level) and the keys in it (a section as ``name.*``), sorted."""
    parts = key.split("|")[0].split(".")
    for depth in range(len(parts) - 1, -1, -1):
        prefix = ".".join(parts[:depth])
        nodes = [n for n in (_select(c, prefix) if prefix else c for c in configs) if isinstance(n, dict)]
        if nodes:
            names = {(f"{prefix}." if prefix else "") + k + (".*" if isinstance(n[k], dict) else "")
                     for n in nodes for k in n}
            return prefix, sorted(names)
    return "", []


@functools.lru_cache(maxsize=None)
def _schema_trees() -> tuple[dict, dict[str, list[dict]]]:
    """The config schema as plain dicts: the primary configs' keys, and each group's options' keys by group."""
    def tree(node) -> dict:
        return OmegaConf.to_container(OmegaConf.structured(node))

    primary = {}
    for node in (schema.Config, schema.MOTEvaluateConfig):
        primary.update(tree(node))
    groups: dict[str, list[dict]] = {}
    for group, _, node in schema.GROUP_SCHEMAS:
        groups.setdefault(group, []).append(tree(node))
    return primary, groups


def _in_schema(tree: dict, key: str) -> bool:
    node = tree
    for part in key.split("."):
        if node == {}:  # a free mapping (Dict[str, Any]: scene.mot's keys are envs.mot_scene's)
            return True
        if not isinstance(node, dict) or part not in node:
            return False
        node = node[part]
    return True


def _schema_has(key: str) -> bool:
    """Whether the dotted ``key`` (an alternative of ``a|b``) is a key of the config schema, of the primary config or
    of some option of its group (``algo.zero_init``: the DDPG family's)."""
    primary, groups = _schema_trees()
    for alt in key.split("|"):
        group, _, rest = alt.partition(".")
        if _in_schema(primary, alt) or (rest and any(_in_schema(t, rest) for t in groups.get(group, []))):
            return True
    return False


def check_group_by(runs, group_by: list[str]) -> None:
    """``ConfigError`` for a ``report.group_by`` key that no run's config has (none of its ``a|b`` alternatives),
    listing the keys the runs have there. A key of the config schema that no run has (``algo.zero_init`` over DQN
    runs: none of them ran with it) is a group label ``None``, as for a run that predates the key."""
    configs = [cfg for cfg, *_ in runs]
    for key in group_by:
        if any(_has(cfg, key) for cfg in configs) or _schema_has(key):
            continue
        prefix, names = _keys_near(configs, key)
        where = f" under {prefix}" if prefix else ""
        have = ", ".join(names) if names else "none (no run has a .hydra/config.yaml)"
        raise ConfigError(f"report.group_by: no run's config has {key!r}; expected a key the runs have{where}: {have}")


def _is_number(value) -> bool:
    return isinstance(value, (int, float))


def check_metrics(runs, metrics: list[str], explicit: bool) -> None:
    """``ConfigError`` for a ``report.metrics`` entry that no run's ``eval.json`` has (``explicit``: the user's list,
    not the tasks' defaults), listing the metrics they have; ``ValueError`` naming the file for a tabulated metric
    that is not a number."""
    if explicit:
        have: list[str] = []
        for _, ev, _ in runs:
            have += [k for k, v in ev.items() if _is_number(v) and k not in have]
        for m in metrics:
            if not any(m in ev for _, ev, _ in runs):
                raise ConfigError(f"report.metrics: no run's eval.json has {m!r}; expected metrics the runs have: "
                                  + ", ".join(sorted(have)))
    for _, ev, run in runs:
        for m in metrics:
            if m in ev and not _is_number(ev[m]):
                raise ValueError(f"report: {run / 'eval.json'}: {m!r} is {json.dumps(ev[m])}; expected a number")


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
        timed = ev.parent / "timing.json"  # a training run's wall-clock seconds: report.metrics=[train_seconds, ...]
        if timed.is_file():
            results = {**atomic.read_json(timed, who="report"), **results}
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


SIGNIFICANT = 4  # digits of a number in the tables (report.md, the log, report.html); report.csv keeps them all


def _decimals(scale: float) -> int | None:
    """Decimals that show numbers of the size of ``scale`` to ``SIGNIFICANT`` digits; ``None``: too large or small
    for fixed notation (scientific then)."""
    scale = float(f"{abs(scale):.{SIGNIFICANT - 1}e}")  # rounded first: 9.99996 counts as 10
    if scale == 0:
        return 0
    if not 1e-4 <= scale < 1e6:
        return None
    return max(0, SIGNIFICANT - 1 - math.floor(math.log10(scale)))


def _fixed(x: float, decimals: int | None) -> str:
    if not math.isfinite(x):
        return str(x)
    return f"{x:.{SIGNIFICANT - 1}e}" if decimals is None else f"{x:.{decimals}f}"


def fmt(value) -> str:
    """A value for reading: a float to ``SIGNIFICANT`` significant digits (1.1398979425430298 as 1.140), an integer
    or anything else as it is."""
    if isinstance(value, float):
        return _fixed(value, _decimals(value) if math.isfinite(value) else 0)
    return str(value)


def mean_std(mean: float, std: float) -> str:
    """``mean ± std``, both with the decimals that give the larger of the two ``SIGNIFICANT`` digits."""
    finite = [abs(x) for x in (mean, std) if math.isfinite(x)]
    decimals = _decimals(max(finite)) if finite else 0
    return f"{_fixed(mean, decimals)} ± {_fixed(std, decimals)}"


def cells(row: dict, group_by: list[str], metrics: list[str], notes: list[str] = ()) -> list[str]:
    """A row of the table as text: its group labels, run count, ``mean ± std`` per metric (``-`` if none; to
    ``SIGNIFICANT`` digits, :func:`mean_std`), and its ``notes`` columns."""
    out = [str(row.get(k)) for k in group_by] + [str(row["runs"])]
    for m in metrics:
        out.append(mean_std(row[f"{m}_mean"], row[f"{m}_std"]) if f"{m}_mean" in row else "-")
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


def _csv_text(rows: list[dict]) -> str:
    """``report.csv``: every column of the rows (the notes after the metrics), the numbers whole."""
    flat = [{**{k: v for k, v in r.items() if k != NOTES}, **r.get(NOTES, {})} for r in rows]
    cols: list[str] = []
    for r in flat:
        cols += [k for k in r if k not in cols]
    buf = io.StringIO(newline="")
    w = csv.DictWriter(buf, fieldnames=cols)
    w.writeheader()
    w.writerows(flat)
    return buf.getvalue()


def write_report(root: Path, group_by: list[str], metrics: list[str] | None,
                 reference=None) -> tuple[list[dict], list[str]]:
    """Write ``report.csv``, ``report.md``, ``report.png`` and ``report.html`` of the runs under ``root`` (a sweep,
    or one run directory: a group of one); returns the rows and the metrics tabulated (``metrics``, or
    :func:`default_metrics` when it is ``None``). ``reference`` (``report.reference``) adds a text column.

    Everything is read, checked and drawn first; the files are then staged beside their targets and renamed only
    once all of them are complete, so a report that cannot be made writes nothing and an earlier one stays."""
    if not root.is_dir():
        raise FileNotFoundError(f"report.dir: no directory at {root}")
    runs = collect(root)
    if not runs:
        raise FileNotFoundError(f"report.dir: no eval.json under {root}")
    check_group_by(runs, group_by)
    explicit = metrics is not None
    metrics = default_metrics(runs) if metrics is None else list(metrics)
    check_metrics(runs, metrics, explicit)
    rows = summarise(runs, group_by, metrics)
    add_reference(rows, group_by, reference)
    groups: dict[tuple, list[Path]] = {}
    for cfg, _, run in runs:
        groups.setdefault(group_key(cfg, group_by), []).append(run)
    ordered = [groups[tuple(r[k] for k in group_by)] for r in rows]
    curves = [pooled_errors(g) for g in ordered]  # reads (and checks) every errors.csv

    figures: dict[str, object] = {}
    try:
        figures["report.png"] = report_figure(rows, group_by, metrics)
        figures["report_errors.png"] = error_figure(rows, group_by, curves)
        figures = {name: fig for name, fig in figures.items() if fig is not None}
        texts = {"report.csv": _csv_text(rows), "report.md": to_markdown(rows, group_by, metrics),
                 "report.html": to_html(root, rows, group_by, metrics, ordered, images=list(figures))}
        # one report writer at a time (a sweep's callback, a user's report); all files staged, then all renamed
        with RunLock(root, REPORT_LOCK), contextlib.ExitStack() as staged:
            for name, text in texts.items():
                _stage_text(staged.enter_context(atomic.writing(root / name)), text)
            for name, fig in figures.items():
                _stage_figure(staged.enter_context(atomic.writing(root / name)), fig)
    finally:
        for fig in figures.values():
            plt.close(fig)
    return rows, metrics


def _stage_text(tmp: Path, text: str) -> None:
    with open(tmp, "w", encoding="utf-8", newline="") as f:
        f.write(text)


def _stage_figure(tmp: Path, fig) -> None:
    fig.savefig(tmp, format="png", dpi=110)


ERROR_COLUMNS = ("time_s", "alive", "e_x_mean", "e_x_std", "e_y_mean", "e_y_std", "norm_mean", "norm_std")


def read_errors(path: Path) -> list[dict]:
    """A run's ``errors.csv`` as numbers (``alive`` an integer); ``ValueError`` naming the file and line of a
    malformed or truncated one."""
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        missing = [c for c in ERROR_COLUMNS if c not in (reader.fieldnames or [])]
        if missing:
            raise ValueError(f"report: {path}: no column {', '.join(missing)}; expected the columns "
                             f"{', '.join(ERROR_COLUMNS)} that evaluations write")
        table = []
        for row in reader:
            values = {}
            for c in ERROR_COLUMNS:
                try:
                    values[c] = int(row[c]) if c == "alive" else float(row[c])
                except (TypeError, ValueError):
                    got = "nothing" if row[c] is None else repr(row[c])
                    raise ValueError(f"report: {path} line {reader.line_num}: column {c}: expected "
                                     f"{'an integer' if c == 'alive' else 'a number'}, got {got} (a truncated or "
                                     "foreign errors.csv)") from None
            table.append(values)
    return table


def pooled_errors(runs: list[Path]) -> dict | None:
    """The ``errors.csv`` of ``runs`` (each a run's per-step statistics over its held-out episodes) pooled over the
    runs: per step the episodes still running and their mean and standard deviation of ``e_x``, ``e_y`` and the
    norm, as if all the runs' episodes were one set; ``None`` when no run has the file."""
    tables = [read_errors(run / "errors.csv") for run in runs if (run / "errors.csv").is_file()]
    tables = [t for t in tables if t]
    if not tables:
        return None
    steps = max(len(t) for t in tables)
    out: dict = {"time_s": [], "alive": []}
    for step in range(steps):
        rows = [t[step] for t in tables if step < len(t)]
        n = [r["alive"] for r in rows]
        total = sum(n)
        out["time_s"].append(rows[0]["time_s"])
        out["alive"].append(total)
        for c in ("e_x", "e_y", "norm"):
            m = [r[f"{c}_mean"] for r in rows]
            s = [r[f"{c}_std"] for r in rows]
            mean = sum(ni * mi for ni, mi in zip(n, m)) / total
            ss = sum((ni - 1) * si ** 2 + ni * (mi - mean) ** 2 for ni, mi, si in zip(n, m, s))
            out.setdefault(f"{c}_mean", []).append(mean)
            out.setdefault(f"{c}_std", []).append(math.sqrt(ss / (total - 1)) if total > 1 else 0.0)
    return out


def plot_error_curves(rows: list[dict], group_by: list[str], groups: list[list[Path]], path: Path) -> Path | None:
    """``report_errors.png`` of :func:`error_figure`, from the groups' run directories."""
    fig = error_figure(rows, group_by, [pooled_errors(g) for g in groups])
    if fig is None:
        return None
    atomic.save_figure(fig, path, dpi=110)
    plt.close(fig)
    return path


def error_figure(rows: list[dict], group_by: list[str], pooled: list[dict | None]):
    """``report_errors.png``: the normalised image error against time, one line per group (each controller) with
    its +-1 std band over the held-out episodes still running (all seeds pooled, ``pooled[i]`` the
    :func:`pooled_errors` of ``rows[i]``), panels ``e_x``, ``e_y`` and ``||e||`` (the layout of the IBVS seed's
    Figs. 3-5), and the fraction of episodes still running; ``None`` when no group has ``errors.csv``."""
    curves = [(r, c) for r, c in zip(rows, pooled) if c is not None]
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
    return fig


VIDEO_TYPES = {".webm": "video/webm", ".mp4": "video/mp4"}
CSS = ("body{font-family:sans-serif;margin:1.5em;max-width:80em}table{border-collapse:collapse}"
       "td,th{border:1px solid #bbb;padding:.25em .6em;text-align:right}th{background:#eee}"
       "td:first-child{text-align:left}pre{background:#f6f6f6;padding:.8em;overflow:auto;font-size:85%}"
       "img,video{max-width:100%;margin:.3em}")


def _videos(run: Path) -> list[Path]:
    # videos/episode_<k> (evaluate, train), videos/<tracker>/ (mot_evaluate), videos/train/ (periodic, last)
    found = [p for p in (run / "videos").rglob("*") if p.suffix in VIDEO_TYPES]
    return sorted(found, key=lambda p: (p.parent.name == "train", str(p)))


def to_html(root: Path, rows: list[dict], group_by: list[str], metrics: list[str], runs: list[list[Path]],
            images: list[str] | None = None) -> str:
    """``report.html``: ``runs[i]`` are the run directories of ``rows[i]``. For a run directory (``root`` holds
    ``eval.json``) its metrics (numbers to :func:`fmt`'s digits), every ``*.png``, its videos and its resolved
    config; for a sweep the table, ``report.png`` and each group's plots (its first run's) and first video. Links
    are relative to ``root``; no CSS or script is fetched. ``images``: the report's figures (``report.png``,
    ``report_errors.png``) that are written with the page; ``None``: those already in ``root``."""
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
        values = [[k, json.dumps(v) if isinstance(v, (dict, list)) else fmt(v)] for k, v in results.items()]
        parts += ["<h2>Metrics</h2>", table(["metric", "value"], values)]
        pngs = sorted({*root.glob("*.png"), *(root / name for name in images or [])})
        parts += ["<h2>Plots and videos</h2>", *media(pngs, _videos(root))]
        config = conf.read_text() if conf.is_file() else "(no .hydra/config.yaml)"
        parts += ["<h2>Config</h2>", f"<pre>{esc(config)}</pre>"]
    else:
        notes = note_titles(rows)
        parts += [table(group_by + ["runs"] + metrics + notes, [cells(r, group_by, metrics, notes) for r in rows])]
        figures = ("report.png", "report_errors.png")
        parts += media([root / n for n in figures if (n in images if images is not None else (root / n).is_file())], [])
        for r, group in zip(rows, runs):
            video = next((v for run in group for v in _videos(run)), None)
            label = ", ".join(f"{k}={r[k]}" for k in group_by) or "all runs"
            first = group[0].relative_to(root).as_posix()
            parts += [f"<h2>{esc(label)}</h2>", f"<p>{len(group)} run(s); the first: {esc(first)}</p>",
                      *media(sorted(group[0].glob("*.png")), [video] if video else [])]
    return ("<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>" + esc(f"report: {root.name}")
            + f"</title><style>{CSS}</style></head><body>\n" + "\n".join(parts) + "\n</body></html>\n")


def plot_report(rows: list[dict], group_by: list[str], metrics: list[str], path: Path) -> Path | None:
    """``report.png`` of :func:`report_figure`."""
    fig = report_figure(rows, group_by, metrics)
    if fig is None:
        return None
    atomic.save_figure(fig, path, dpi=110)
    plt.close(fig)
    return path


def report_figure(rows: list[dict], group_by: list[str], metrics: list[str]):
    """One bar chart per metric of a sweep report: each group's mean with its std over seeds as error bars;
    ``None`` when no row has any of the metrics."""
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
    return fig


class ReportCallback(Callback):
    """Hydra callback: when a multirun ends, write the report of its sweep directory (``report.group_by`` /
    ``report.metrics`` of the experiment). Enable with ``hydra.callbacks.report._target_=tracking_rl.experiment.report.ReportCallback``."""

    def on_multirun_end(self, config: DictConfig, **kwargs) -> None:
        root = Path(config.hydra.sweep.dir)
        group_by = list(config.report.group_by)
        rows, metrics = write_report(root, group_by, config.report.metrics,
                                     OmegaConf.to_container(config.report.reference))
        log.info("report of %s:\n%s", root, to_markdown(rows, group_by, metrics))
