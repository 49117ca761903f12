"""``DiscreteVelocityTransform``: a joint grid of velocity commands for the DQN family.

The agent picks one index of ``prod(levels)`` actions; the transform's inverse maps it to the velocity
command ``(v_x, v_y, v_z)`` on a grid with ``levels[i]`` evenly spaced values in ``[low_i, high_i]`` (odd
levels include 0, so hovering is always an action). TorchRL's ``ActionDiscretizer`` discretises each axis
separately (a ``MultiCategorical``), which Q-value heads cannot take; this joint grid is the equivalent for
a single categorical action.
"""
from __future__ import annotations

import itertools

import torch
from torchrl.data import Bounded, Categorical
from torchrl.envs import Transform


def velocity_grid(low: torch.Tensor, high: torch.Tensor, levels: list[int]) -> torch.Tensor:
    """All ``prod(levels)`` combinations ``[N, D]`` of per-axis evenly spaced values (last axis fastest)."""
    axes = [torch.linspace(float(lo), float(hi), int(n)) if n > 1 else torch.zeros(1) for lo, hi, n in zip(low, high, levels)]
    return torch.tensor(list(itertools.product(*[a.tolist() for a in axes])), dtype=torch.float32)


class DiscreteVelocityTransform(Transform):
    def __init__(self, levels=(5, 5, 3)):
        super().__init__(in_keys_inv=["action"], out_keys_inv=["action"])
        levels = list(levels)
        if not levels or any(int(n) < 1 for n in levels):
            raise ValueError(f"algo.action_levels: expected a positive number of levels per axis, got {levels}")
        self.levels = levels
        self.register_buffer("grid", torch.zeros(0))

    def transform_input_spec(self, input_spec):
        spec = input_spec["full_action_spec", "action"]
        if not isinstance(spec, Bounded):
            raise TypeError(f"DiscreteVelocityTransform needs a Bounded action spec, got {type(spec).__name__}")
        if len(self.levels) != spec.shape[-1]:
            raise ValueError(
                f"algo.action_levels: expected {spec.shape[-1]} levels (one per action axis), got {self.levels}"
            )
        low, high = spec.space.low.reshape(-1, spec.shape[-1])[0], spec.space.high.reshape(-1, spec.shape[-1])[0]
        self.grid = velocity_grid(low, high, self.levels).to(spec.device)
        input_spec["full_action_spec", "action"] = Categorical(
            self.grid.shape[0], shape=spec.shape[:-1], device=spec.device
        )
        return input_spec

    def _inv_call(self, tensordict):
        if self.grid.numel() == 0:
            _ = self.container.full_action_spec  # builds the grid
        index = tensordict.get("action")
        return tensordict.set("action", self.grid[index.long()])
