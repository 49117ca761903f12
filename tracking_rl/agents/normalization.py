"""``algo.normalize_obs``: the observation over running statistics, for every family.

:class:`RunningNorm` keeps the running mean and variance of every observation its agent has learned from;
:class:`SharedNormInput` wraps a network so that its first input, the observation, is normalised, with the norm held
outside the network's parameters and buffers: TorchRL's losses copy a network's parameters *and buffers* into its
target copy (``LossModule.convert_to_functional``) and the target updaters Polyak-average or copy every one of them
(``SoftUpdate``, ``HardUpdate``); ``TD3Loss`` even clones the critic's buffers for each of its twin critics.
Statistics among them would be frozen or averaged in the targets. Held outside, one norm is read, unchanged, by the
online networks and by their targets alike (a target network differs from its online one by its weights only), and
by PPO's actor and critic; every family's agent stores it in its own state (``Agent.obs_norm``).
"""
from __future__ import annotations

import torch
from torch import nn


class RunningNorm(nn.Module):
    """``x -> (x - mean) / sqrt(var + eps)`` per entry, with running statistics over every observation seen so far.

    The statistics change only in :meth:`update` (Chan et al.'s parallel merge of the counts, means and variances),
    which only the agent's ``learn`` calls (``algo=ppo``: after it has learned from a rollout, so that the
    log-probabilities the rollout was collected with and those the loss recomputes read the same statistics; the
    off-policy families: before the updates of each collected batch). Before its first update it is the identity.
    Its buffers are part of the agent's state: stored in the checkpoint, used unchanged at evaluation."""

    def __init__(self, dim: int, eps: float = 1e-8):
        super().__init__()
        self.eps = eps
        self.register_buffer("count", torch.zeros(()))
        self.register_buffer("mean", torch.zeros(dim))
        self.register_buffer("var", torch.ones(dim))

    @torch.no_grad()
    def update(self, x: torch.Tensor) -> None:
        x = x.reshape(-1, x.shape[-1]).to(self.mean)
        n = x.shape[0]
        total = self.count + n
        delta = x.mean(0) - self.mean
        m2 = self.var * self.count + x.var(0, unbiased=False) * n + delta.square() * self.count * n / total
        self.mean += delta * n / total
        self.var.copy_(m2 / total)
        self.count.copy_(total)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return (x - self.mean) / torch.sqrt(self.var + self.eps)


class SharedNormInput(nn.Module):
    """``module(norm(observation), *rest)``, ``norm`` held outside this module's parameters and buffers (not a
    submodule): the networks of a loss and their target copies all read the one norm's current statistics.

    ``norm`` does not follow ``.to(device)``: build it on the device of the network (``from_env``: the env's)."""

    def __init__(self, norm: RunningNorm, module: nn.Module):
        super().__init__()
        self.module = module
        self.__dict__["norm"] = norm  # not nn.Module.__setattr__, which would register it

    def forward(self, observation: torch.Tensor, *rest: torch.Tensor) -> torch.Tensor:
        return self.module(self.norm(observation), *rest)
