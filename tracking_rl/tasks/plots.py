"""PNG plots of a run: normalised image errors against time (the IBVS seed's Figs. 3-5) and return per episode."""
from __future__ import annotations

from pathlib import Path

import matplotlib

from tracking_rl.core import atomic

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np


def plot_errors(traces: dict, path: Path, max_episodes: int = 5, title: str = "") -> Path | None:
    if "error" not in traces:
        return None
    t, err, alive = traces["time"].numpy(), traces["error"].numpy(), traces["alive"].numpy()
    fig, axes = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    for i in range(min(max_episodes, err.shape[0])):
        n = int(alive[i].sum())
        for ax, k, name in ((axes[0], 0, "e_x"), (axes[1], 1, "e_y")):
            ax.plot(t[:n], err[i, :n, k], lw=1.2, label=f"episode {i}")
            ax.set_ylabel(f"normalised {name}")
    for ax in axes:
        ax.axhline(0.0, color="k", lw=0.5)
        ax.grid(alpha=0.3)
    axes[1].set_xlabel("time (s)")
    axes[0].legend(fontsize=7, ncol=3)
    axes[0].set_title(title or "normalised image error of the tracked target")
    fig.tight_layout()
    atomic.save_figure(fig, path, dpi=110)
    plt.close(fig)
    return path


ERROR_COLUMNS = ("time_s", "alive", "e_x_mean", "e_x_std", "e_y_mean", "e_y_std", "norm_mean", "norm_std")


def error_table(traces: dict) -> list[dict]:
    """Per step of the held-out episodes: how many are still running (``alive``: not yet lost or ended) and the
    mean and standard deviation over those of the true image errors ``e_x``, ``e_y`` and their norm: what
    ``python -m tracking_rl.report`` pools into each controller's error-versus-time curve."""
    err, alive = traces["error"].double(), traces["alive"].double()
    t = traces["time"].double()
    n = alive.sum(0)
    rows = []
    comps = {"e_x": err[..., 0], "e_y": err[..., 1], "norm": err.norm(dim=-1)}
    stats = {}
    for name, x in comps.items():
        mean = (x * alive).sum(0) / n.clamp(min=1)
        var = (((x - mean) ** 2) * alive).sum(0) / (n - 1).clamp(min=1)
        stats[name] = (mean, var.sqrt())
    for i in range(err.shape[1]):
        if n[i] == 0:
            break
        row = {"time_s": float(t[i]), "alive": int(n[i])}
        for name, (mean, std) in stats.items():
            row[f"{name}_mean"], row[f"{name}_std"] = float(mean[i]), float(std[i])
        rows.append(row)
    return rows


def write_error_table(traces: dict, path: Path) -> Path | None:
    """``errors.csv`` of :func:`error_table`."""
    if "error" not in traces:
        return None
    lines = [",".join(ERROR_COLUMNS)]
    lines += [",".join(repr(r[c]) if isinstance(r[c], float) else str(r[c]) for c in ERROR_COLUMNS)
              for r in error_table(traces)]
    return atomic.write_text(path, "\n".join(lines) + "\n")


def plot_returns(frames: list[float], returns: list[float], path: Path, title: str = "") -> Path:
    fig, ax = plt.subplots(figsize=(7, 3.5))
    if returns:
        ax.plot(frames, returns, ".", ms=3, alpha=0.5, label="episode return")
        k = max(1, len(returns) // 20)
        if len(returns) >= k:
            smooth = np.convolve(returns, np.ones(k) / k, mode="valid")
            ax.plot(frames[k - 1:], smooth, lw=2, label=f"moving mean ({k})")
        ax.legend(fontsize=8)
    ax.set_xlabel("environment frames")
    ax.set_ylabel("return per episode")
    ax.set_title(title or "training returns")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    atomic.save_figure(fig, path, dpi=110)
    plt.close(fig)
    return path
