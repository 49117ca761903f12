"""``NormalizedActionTransform``: the DDPG family acts in ``[-1, 1]^D``; the environment gets physical units.

The inverse maps ``a`` to ``low + (a + 1) / 2 * (high - low)`` of the wrapped action spec (m/s for the UAV), so
exploration noise, TD3's target-policy smoothing (``algo.policy_noise``, ``algo.noise_clip``) and the actor's
tanh output are all fractions of the action range, as in the TD3 paper, whatever the task's units.
"""
from __future__ import annotations

import torch
from torchrl.data import Bounded
from torchrl.envs import Transform


def from_unit(a: torch.Tensor, low: torch.Tensor, high: torch.Tensor) -> torch.Tensor:
    """``[-1, 1] -> [low, high]``: ``low + (a + 1) / 2 (high - low)``, the one formula of the
    two ``[-1, 1]`` adapters (``NormalizedActionTransform`` and ``ResidualActionTransform``)."""
    return low + (a + 1.0) * 0.5 * (high - low)


class NormalizedActionTransform(Transform):
    def __init__(self):
        super().__init__(in_keys_inv=["action"], out_keys_inv=["action"])
        self.register_buffer("low", torch.zeros(0))
        self.register_buffer("high", torch.zeros(0))

    def transform_input_spec(self, input_spec):
        spec = input_spec["full_action_spec", "action"]
        if not isinstance(spec, Bounded):
            raise TypeError(f"NormalizedActionTransform needs a Bounded action spec, got {type(spec).__name__}")
        self.low, self.high = spec.space.low.clone(), spec.space.high.clone()
        input_spec["full_action_spec", "action"] = Bounded(-1.0, 1.0, shape=spec.shape, dtype=spec.dtype, device=spec.device)
        return input_spec

    def _inv_call(self, tensordict):
        if self.low.numel() == 0:
            _ = self.container.full_action_spec  # reads the wrapped bounds
        a = tensordict.get("action")
        low, high = self.low.expand_as(a), self.high.expand_as(a)
        return tensordict.set("action", from_unit(a, low, high))
