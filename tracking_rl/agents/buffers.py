"""Replay buffers chosen by ``buffer=uniform|prioritized``."""
from __future__ import annotations

from torchrl.data import (
    LazyTensorStorage,
    TensorDictPrioritizedReplayBuffer,
    TensorDictReplayBuffer,
)

from tracking_rl.transforms.privileged import STATE

#: the keys a transition needs; the rest of the chain's outputs (world state, detections) stay out of the buffer
TRANSITION_KEYS = ("observation", "action", ("next", "observation"), ("next", "reward"), ("next", "done"),
                   ("next", "terminated"))
#: what a privileged critic's transition adds (``algo.privileged_critic``: the critic reads the state and its next)
PRIVILEGED_KEYS = (STATE, ("next", *STATE))


def transition_keys(privileged: bool = False) -> tuple:
    """The keys the replay buffer stores: ``TRANSITION_KEYS``, and ``PRIVILEGED_KEYS`` with a privileged critic."""
    return TRANSITION_KEYS + PRIVILEGED_KEYS if privileged else TRANSITION_KEYS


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
