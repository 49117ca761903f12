"""``python -m tracking_rl.mot_curves SWEEP_DIR [--key train_return] [--group algo.name]``: training curves of a sweep.

The seed's Figs. 4-6 (reward per episode of DQN, DDQN and DDDQN), measured: every run under ``SWEEP_DIR``
(``metrics.csv`` + ``.hydra/config.yaml``) is grouped by the ``--group`` config key; each group's curve of
``--key`` against training frames is the mean over its runs (seeds) on their common log steps, with the
min-max band. Writes ``<SWEEP_DIR>/curves_<key>.png`` and ``curves_<key>.csv``.
"""

from __future__ import annotations

import argparse
import csv
import math
from pathlib import Path

import matplotlib
import yaml

from tracking_rl.core import atomic
from tracking_rl.experiment.report import _select

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (after choosing the backend)


def load_runs(root: Path, key: str, group: str) -> dict[str, list[dict[int, float]]]:
    """``{group value: [ {frames: value} per run ]}`` from every ``metrics.csv`` under ``root``."""
    out: dict[str, list[dict[int, float]]] = {}
    for path in sorted(Path(root).rglob("metrics.csv")):
        conf = path.parent / ".hydra" / "config.yaml"
        cfg = yaml.safe_load(conf.read_text()) if conf.is_file() else {}
        with path.open() as f:
            curve = {int(r["frames"]): float(r[key]) for r in csv.DictReader(f)
                     if r.get(key) not in (None, "") and not math.isnan(float(r[key]))}
        if curve:
            out.setdefault(str(_select(cfg, group)), []).append(curve)
    return out


def summarise(runs: list[dict[int, float]]) -> list[tuple[int, float, float, float]]:
    """``(frames, mean, min, max)`` over the runs at the log steps every run has."""
    common = sorted(set.intersection(*(set(r) for r in runs)))
    rows = []
    for f in common:
        vals = [r[f] for r in runs]
        rows.append((f, sum(vals) / len(vals), min(vals), max(vals)))
    return rows


def plot(root: Path, key: str = "train_return", group: str = "algo.name") -> Path:

    groups = load_runs(root, key, group)
    if not groups:
        raise FileNotFoundError(f"{root}: no metrics.csv with a {key!r} column")
    fig, ax = plt.subplots(figsize=(7, 4))
    table = []
    for name, runs in sorted(groups.items()):
        rows = summarise(runs)
        f = [r[0] for r in rows]
        ax.plot(f, [r[1] for r in rows], lw=1.5, label=f"{name} ({len(runs)} runs)")
        ax.fill_between(f, [r[2] for r in rows], [r[3] for r in rows], alpha=0.2)
        table += [(name, len(runs), *r) for r in rows]
    ax.set_xlabel("training frames (decisions)")
    ax.set_ylabel(key)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"{key}: mean over seeds, min-max band")
    fig.tight_layout()
    png = Path(root) / f"curves_{key}.png"
    atomic.save_figure(fig, png, dpi=110)
    plt.close(fig)
    with atomic.writing(Path(root) / f"curves_{key}.csv") as tmp, tmp.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow([group, "runs", "frames", "mean", "min", "max"])
        w.writerows(table)
    return png


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("root", type=Path)
    p.add_argument("--key", default="train_return")
    p.add_argument("--group", default="algo.name")
    a = p.parse_args(argv)
    print(plot(a.root, a.key, a.group))


if __name__ == "__main__":
    main()
