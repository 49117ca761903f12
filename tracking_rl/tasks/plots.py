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
