"""Replay buffers chosen by ``buffer=uniform|prioritized``, and the n-step transitions (``algo.n_step``) they store."""
from __future__ import annotations

from tensordict import TensorDictBase
from torchrl.data import (
    LazyTensorStorage,
    TensorDictPrioritizedReplayBuffer,
    TensorDictReplayBuffer,
)
from torchrl.data.postprocs import MultiStep

from tracking_rl.transforms.privileged import STATE

#: the keys a transition needs; the rest of the chain's outputs (world state, detections) stay out of the buffer
TRANSITION_KEYS = ("observation", "action", ("next", "observation"), ("next", "reward"), ("next", "done"),
                   ("next", "terminated"))
#: what a privileged critic's transition adds (``algo.privileged_critic``: the critic reads the state and its next)
PRIVILEGED_KEYS = (STATE, ("next", *STATE))


def transition_keys(privileged: bool = False) -> tuple:
    """The keys the replay buffer stores: ``TRANSITION_KEYS``, and ``PRIVILEGED_KEYS`` with a privileged critic."""
    return TRANSITION_KEYS + PRIVILEGED_KEYS if privileged else TRANSITION_KEYS


#: what an n-step transition adds: k, the number of steps merged (TorchRL's TD0Estimator discounts by gamma ** k)
STEPS_KEY = "steps_to_next_obs"


def n_step_postproc(gamma: float, n_step: int) -> MultiStep:
    """TorchRL's ``MultiStep(gamma, n_step)`` for :func:`n_step_transitions`: it gathers every ``"next"`` key but
    the done keys; this one gathers those too (``done_keys = ()``: they are not excluded from the gather; the
    trajectories are still cut at ``("next", "done")``), so that a merged transition's done and terminated flags
    are those of its last step."""
    multi_step = MultiStep(gamma, n_step)
    multi_step.done_keys = ()
    return multi_step


def n_step_transitions(multi_step: MultiStep, batch: TensorDictBase) -> TensorDictBase:
    """A collected ``[num_envs, T]`` batch of one-step transitions (time last) as n-step transitions, same shape.

    With ``n = multi_step.n_steps`` and ``k_t = min(n, e_t - t + 1)``, where ``e_t`` is the last step of ``t``'s
    episode within the batch (its first done, terminated or truncated, at or after ``t``; else ``T - 1``):
    ``("next", "reward") = sum_{i<k_t} gamma^i r_{t+i}``, every other ``"next"`` entry (observation, done,
    terminated, privileged state) is that of step ``t + k_t - 1``, i.e. ``s_{t+k_t}`` and whether it ends the
    episode, and ``steps_to_next_obs = k_t``. The target ``R + gamma^k (1 - terminated) Q'(s_{t+k})``
    (TorchRL's ``TD0Estimator`` reads ``steps_to_next_obs``) so never bootstraps across an episode boundary, and a
    truncated episode still bootstraps from its true last observation. The last ``n - 1`` steps of the batch lack
    their future within it: they merge fewer steps (``k_t = T - t``) and bootstrap from the batch's last next
    observation, so nothing is carried from one batch to the next (no state outside the replay buffer).
    ``multi_step``: :func:`n_step_postproc`'s."""
    out = multi_step(batch)
    keep = [k for k in batch.keys(True, True)] + [STEPS_KEY]
    return out.select(*keep)


def make_buffer(cfg, batch_size: int, device=None):
    """``buffer.kind``'s replay buffer; its storage lives on ``device`` (the env's: ``device=cuda`` keeps the
    transitions on the GPU; ``None``, an env without a device: the CPU)."""
    storage = LazyTensorStorage(int(cfg.size), device=device if device is not None else "cpu")
    if cfg.kind == "uniform":
        return TensorDictReplayBuffer(storage=storage, batch_size=batch_size)
    if cfg.kind == "prioritized":
        return TensorDictPrioritizedReplayBuffer(alpha=float(cfg.alpha), beta=float(cfg.beta), eps=float(cfg.eps),
                                                 storage=storage, batch_size=batch_size, priority_key="td_error")
    raise ValueError(f"buffer.kind: expected 'uniform' or 'prioritized', got {cfg.kind!r}")
