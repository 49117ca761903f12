"""Shared plumbing for the chain's transforms.

Each stage is a stateless ``torchrl.envs.Transform``: everything it needs from the previous step travels in
the tensordict (so partial resets of a batch and checkpoints need no special care), it declares the keys it
writes in ``transform_observation_spec`` and computes them in ``compute(next_td, prev_td)``; ``prev_td`` is
the tensordict the step started from, or ``None`` right after a reset.
"""
from __future__ import annotations

import torch

from tensordict import TensorDictBase
from torchrl.envs import Transform


class ChainTransform(Transform):
    """A transform that computes the same outputs after a step and after a reset."""

    def __init__(self, in_keys=(), out_keys=()):
        super().__init__(in_keys=list(in_keys), out_keys=list(out_keys))

    def compute(self, next_td: TensorDictBase, prev_td: TensorDictBase | None) -> TensorDictBase:
        raise NotImplementedError

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        return self.compute(next_tensordict, tensordict)

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        return self.compute(tensordict_reset, None)

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:  # used by TransformedEnv when stepping
        return self.compute(next_tensordict, None)

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        """Apply the stage to a tensordict outside an environment (tests, offline data)."""
        return self.compute(tensordict, None)

    @property
    def generator(self) -> torch.Generator:
        """The random generator of the environment this transform sits on (``UAVTrackingEnv.generator``: one seed
        drives the whole stack), or the one set with ``transform.generator = gen`` outside an environment."""
        gen = getattr(self, "_generator", None)
        if gen is None:
            env = self.parent
            gen = getattr(getattr(env, "base_env", env), "generator", None)
            if gen is None:
                raise RuntimeError(f"{type(self).__name__}: no generator; append it to a UAVTrackingEnv or set "
                                   "transform.generator")
            self._generator = gen
        return gen

    @generator.setter
    def generator(self, gen: torch.Generator) -> None:
        self._generator = gen
