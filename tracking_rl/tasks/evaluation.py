"""Greedy evaluation on held-out seeds: run ``episodes`` environments side by side, one episode each."""
from __future__ import annotations

import torch
from omegaconf import OmegaConf
from tensordict import TensorDictBase
from torchrl.envs.utils import ExplorationType, set_exploration_type

from tracking_rl.tasks.metrics import convergence_time, first_done_mask, median, occlusion_intervals, visible_fraction
from tracking_rl.tasks import make_env


def _horizon(cfg, env) -> int:
    if cfg.task.name in ("ibvs", "occlusion"):
        return int(env.base_env.cfg.max_steps)
    return int(cfg.task.max_episode_steps)


def rollout(cfg, actor, episodes: int, seed: int) -> tuple[TensorDictBase, object]:
    env = make_env(cfg, num_envs=episodes, seed=seed)
    with set_exploration_type(ExplorationType.DETERMINISTIC), torch.no_grad():
        td = env.rollout(_horizon(cfg, env), actor, break_when_any_done=False, auto_cast_to_device=True)
    env.close()
    return td, env


def ibvs_errors_true(td: TensorDictBase, width: int, height: int, key=("truth", "centre")) -> torch.Tensor:
    """Normalised image error ``[E, S, 2]`` of the tracked target's true box centre."""
    c = td.get(key)[..., 0, :]
    return torch.stack([(c[..., 0] - width / 2) / (width / 2), (c[..., 1] - height / 2) / (height / 2)], -1)


def visibility_metrics(td: TensorDictBase, alive: torch.Tensor, dt: float, threshold: float) -> dict:
    """``visible_fraction``, ``occlusion_events`` (mean per episode) and ``mean_occlusion_s`` of the tracked target.

    Visible: ``("truth", "visible")`` (in view and not behind an occluder) at least ``threshold``. Occluded: not
    visible while at least ``threshold`` of it is in view and part of it is behind a disc, i.e. hidden by an
    occluder rather than by the image border. ``mean_occlusion_s`` is the mean length of an occlusion (0 if none).
    """
    truth = td.get(("next", "truth"))
    visible = truth.get("visible")[..., 0] >= threshold
    occluded = ~visible & (truth.get("in_view")[..., 0] >= threshold) & (truth.get("occluded")[..., 0] > 0)
    events, frames = occlusion_intervals(occluded, alive)
    n = int(events.sum())
    return {
        "visible_fraction": float(visible_fraction(visible, alive).mean()),
        "occlusion_events": float(events.float().mean()),
        "mean_occlusion_s": float(frames.sum()) * dt / n if n else 0.0,
    }


def evaluate_policy(cfg, actor, episodes: int | None = None, seed: int | None = None) -> tuple[dict, dict]:
    """Metrics (flat numbers, for ``eval.json``) and traces (for plots) of ``actor`` on held-out episodes."""
    episodes = int(cfg.eval.episodes if episodes is None else episodes)
    seed = int(cfg.eval.seed if seed is None else seed)
    if cfg.task.name == "mot":
        from tracking_rl.mot.evaluation import evaluate_mot_policy

        return evaluate_mot_policy(cfg, actor, episodes, seed)
    td, env = rollout(cfg, actor, episodes, seed)
    done = td.get(("next", "done")).squeeze(-1)
    terminated = td.get(("next", "terminated")).squeeze(-1)
    alive = first_done_mask(done)
    reward = td.get(("next", "reward")).squeeze(-1)
    returns = (reward * alive).sum(-1)
    lengths = alive.sum(-1)
    metrics = {
        "episodes": episodes,
        "mean_return": float(returns.mean()),
        "median_return": median(returns),
        "mean_episode_steps": float(lengths.float().mean()),
    }
    traces = {"returns": returns}
    if cfg.task.name in ("ibvs", "occlusion"):
        base = env.base_env
        cam, dt, horizon = base.camera, base.cfg.dt, base.cfg.max_steps
        lost = (td.get(("next", "ibvs", "lost")).squeeze(-1) & alive).any(-1)
        err = ibvs_errors_true(td, cam.width, cam.height)
        norm = err.norm(dim=-1)
        conv = convergence_time(norm, alive, dt, threshold=float(cfg.eval.converge_threshold),
                                hold_s=float(cfg.eval.converge_hold_s), horizon_steps=horizon)
        last = (lengths - 1).clamp(min=0)
        final_err = ibvs_errors_true(td.get("next"), cam.width, cam.height).norm(dim=-1).gather(1, last[:, None]).squeeze(1)
        metrics.update(
            lost_rate=float(lost.float().mean()),
            convergence_time_median_s=median(conv),
            converged_rate=float((conv < horizon * dt).float().mean()),
            final_error_median=median(final_err),
            mean_error=float((norm * alive).sum() / alive.sum()),
        )
        # checkpoints from before the occlusion task have no eval.visible_threshold: its default applies
        threshold = float(OmegaConf.select(cfg, "eval.visible_threshold", default=0.5))
        metrics.update(visibility_metrics(td, alive, dt, threshold))
        traces.update(time=torch.arange(norm.shape[1]) * dt, error=err, alive=alive, convergence=conv)
    else:
        metrics["lost_rate"] = float((terminated & alive).any(-1).float().mean())
    return metrics, traces
