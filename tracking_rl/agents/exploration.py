"""Exploration modules of the DDPG family that TorchRL does not have.

:class:`PerEnvGaussianModule` (``algo.noise.scale_range``): additive Gaussian noise whose standard deviation is
drawn per environment at the start of each of its episodes, as FastTD3 (Seo et al., 2025) and PQL (Li et al.,
2023) do with many parallel environments, so that the batch explores at a spread of noise levels at once.
"""
from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torchrl.data import Bounded
from torchrl.envs.utils import ExplorationType, exploration_type
from torchrl.modules import AdditiveGaussianModule

#: where each environment's drawn scale lives in the collector's tensordict (``[*batch, 1]``)
SCALE_KEY = ("exploration", "scale")
#: TorchRL's ``InitTracker`` flag: true on the first step of an episode
IS_INIT = "is_init"


class PerEnvGaussianModule(AdditiveGaussianModule):
    """``a = project(a_actor + sigma * s_e * eps)``, ``eps ~ N(0, I)`` per action element, ``s_e ~ U[low, high]``
    per environment ``e``.

    ``s_e`` is redrawn where ``is_init`` (TorchRL's ``InitTracker``, at the end of every task's env chain) is true,
    i.e. at the first step of each of ``e``'s episodes, and kept in the tensordict at ``("exploration", "scale")``
    (``[*batch, 1]``) between steps, where the collector carries it from one step to the next; ``sigma`` is the
    annealing factor of :class:`~torchrl.modules.AdditiveGaussianModule` (``sigma_init -> sigma_end`` over
    ``annealing_num_steps`` frames, :meth:`step`), which still multiplies. The draws use torch's global generator
    (seeded by ``seed``, saved and restored with every checkpoint): a fresh ``U[low, high]`` for every environment
    on every call, kept only where ``is_init``, so that the generator advances by the same amount whatever the
    episode boundaries are. Evaluation (``ExplorationType`` other than ``RANDOM``) leaves the action unchanged.
    """

    def __init__(self, spec: Bounded, low: float, high: float, *, sigma_init: float, sigma_end: float,
                 annealing_num_steps: int, action_key="action"):
        super().__init__(spec, sigma_init=sigma_init, sigma_end=sigma_end, annealing_num_steps=annealing_num_steps,
                         std=1.0, action_key=action_key, safe=True)
        self.low, self.high = float(low), float(high)
        self.in_keys = [action_key, IS_INIT, SCALE_KEY]
        self.out_keys = [action_key, SCALE_KEY]

    def scales(self, tensordict: TensorDictBase, action: torch.Tensor) -> torch.Tensor:
        """Each environment's scale ``[*batch, 1]``: a new draw where ``is_init``, the kept one elsewhere."""
        is_init = tensordict.get(IS_INIT, None)
        if is_init is None:
            raise RuntimeError("algo.noise.scale_range: the env must write 'is_init' (torchrl's InitTracker) so that "
                               "each environment's noise scale is drawn at the start of its episodes")
        shape = (*action.shape[:-1], 1)
        fresh = torch.rand(shape, device=action.device, dtype=action.dtype) * (self.high - self.low) + self.low
        kept = tensordict.get(SCALE_KEY, None)
        if kept is None:
            return fresh
        return torch.where(is_init.reshape(shape), fresh, kept.to(action.dtype))

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        if exploration_type() is ExplorationType.RANDOM or exploration_type() is None:
            action = tensordict.get(self.action_key)
            scale = self.scales(tensordict, action)
            noise = torch.randn_like(action) * scale * self.sigma
            tensordict.set(SCALE_KEY, scale)
            tensordict.set(self.action_key, self.spec[self.action_key].project(action + noise))
        return tensordict
