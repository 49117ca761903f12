"""Evaluation metrics as pure functions over batched episode tensors ``[episodes, steps]``."""
from __future__ import annotations

import torch


def convergence_time(err: torch.Tensor, alive: torch.Tensor, dt: float, threshold: float = 0.05,
                     hold_s: float = 1.0, horizon_steps: int | None = None) -> torch.Tensor:
    """First time (s) the error norm drops below ``threshold`` and stays below it for ``hold_s`` seconds.

    ``err``: ``[E, S]`` normalised error norms, ``alive``: ``[E, S]`` true while the episode runs. Step ``k`` is at
    time ``k * dt``. An episode converges at step ``k`` when ``err[k : k + h + 1] < threshold`` on
    ``h = round(hold_s / dt)`` further steps, all inside the episode. Episodes that never converge count as the
    episode length ``horizon_steps * dt`` (default ``S * dt``).
    """
    e, s = err.shape
    h = int(round(hold_s / dt))
    horizon = s if horizon_steps is None else horizon_steps
    below = (err < threshold) & alive
    if s <= h:
        return torch.full((e,), horizon * dt)
    # window k..k+h all below: a running minimum over h + 1 steps
    win = below.unfold(1, h + 1, 1).all(-1)  # [E, S - h]
    idx = torch.arange(win.shape[1]).expand(e, -1)
    first = torch.where(win, idx, torch.full_like(idx, s)).amin(-1)
    return torch.where(first < s, first.float() * dt, torch.full((e,), float(horizon * dt)))


def first_done_mask(done: torch.Tensor) -> torch.Tensor:
    """``alive[e, k]``: true up to and including the first step where ``done[e, k]`` holds."""
    d = done.long()
    before = torch.cumsum(d, dim=1) - d  # dones strictly before step k
    return before == 0


def median(x: torch.Tensor) -> float:
    """The median (mean of the two middle values for an even count), as a float."""
    return float(torch.quantile(x.double(), 0.5))


def visible_fraction(visible: torch.Tensor, alive: torch.Tensor) -> torch.Tensor:
    """Per episode: frames with the target visible over all ``S`` frames of the horizon ``[E]``.

    ``visible``, ``alive``: ``[E, S]`` bool. Frames after the episode ended (the target was lost) count as not
    visible, so losing the target early can only lower the fraction.
    """
    return (visible & alive).float().mean(-1)


def occlusion_intervals(occluded: torch.Tensor, alive: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Occlusion events and occluded frames per episode, ``([E], [E])``.

    ``occluded``: ``[E, S]`` bool, the target hidden by an occluder. An event is a maximal run of occluded frames
    inside the episode (one that is already running at the first frame counts).
    """
    occ = occluded & alive
    start = occ.clone()
    start[:, 1:] &= ~occ[:, :-1]
    return start.sum(-1), occ.sum(-1)
