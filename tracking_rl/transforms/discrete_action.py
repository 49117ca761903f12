"""``DiscreteVelocityTransform``: a joint grid of velocity commands for the DQN family.

The agent picks one index of ``prod(levels)`` actions; the transform's inverse maps it to the velocity
command ``(v_x, v_y, v_z)`` on a grid with ``levels[i]`` evenly spaced values in ``[low_i, high_i]`` (odd
levels include 0, so hovering is always an action). TorchRL's ``ActionDiscretizer`` discretises each axis
separately (a ``MultiCategorical``), which Q-value heads cannot take; this joint grid is the equivalent for
a single categorical action.

The index is checked before it is used (:func:`check_categorical_action`): an action that is not an
integer-valued index in ``[0, n)`` (negative, ``>= n``, fractional, NaN or inf) raises ``ValueError`` naming
the environments and the values, as the continuous path (``UAVTrackingEnv.check_action``) does for NaN or
out-of-range velocity commands; -1 does not wrap to the last grid cell and 0.7 is not truncated to 0.
:class:`CategoricalActionCheck` applies the same check in front of an environment with a native
categorical action (a discrete gymnasium task).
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


def check_categorical_action(action: torch.Tensor, n: int, what: str = "action", detail: str = "") -> torch.Tensor:
    """``action`` (indices, batch-shaped) as int64, or ``ValueError`` naming the environments (batch indices,
    at most 5), their values and the valid range when one is not an integer-valued index in ``[0, n)``.

    One vectorised check over the batch (a single host sync); ``detail`` is appended to the message (e.g. what
    the indices mean).
    """
    if action.dtype == torch.bool or action.dtype.is_complex:
        raise ValueError(f"{what}: expected integer indices in [0, {n}){detail}, got a {action.dtype} tensor")
    if action.dtype.is_floating_point:
        # NaN fails every comparison, so test the valid set and negate it
        bad = ~((action >= 0) & (action < n) & (action == torch.floor(action)))
    else:
        bad = (action < 0) | (action >= n)
    if bool(bad.any()):
        where = bad.reshape(1) if bad.ndim == 0 else bad
        envs = where.nonzero()[:5]
        envs = envs.flatten().tolist() if where.ndim == 1 else envs.tolist()
        values = action.reshape(where.shape)[where][:5].tolist()
        if action.dtype.is_floating_point:
            values = [float(f"{v:.7g}") for v in values]  # 0.7, not float32's 0.699999988
        raise ValueError(f"{what}: expected integer indices in [0, {n}){detail}, got {values} in environments {envs}")
    return action.long()


class CategoricalActionCheck(Transform):
    """Checks (:func:`check_categorical_action`) the categorical ``action`` an env with a ``Categorical``
    action spec receives, so a bad index fails with the environments and values named instead of being
    truncated (0.7 -> 0) or failing deep in the wrapped library."""

    def __init__(self):
        super().__init__(in_keys_inv=["action"], out_keys_inv=["action"])
        self.n: int | None = None

    def transform_input_spec(self, input_spec):
        spec = input_spec["full_action_spec", "action"]
        if not isinstance(spec, Categorical):
            raise TypeError(f"CategoricalActionCheck needs a Categorical action spec, got {type(spec).__name__}")
        self.n = int(spec.space.n)
        return input_spec

    def _inv_call(self, tensordict):
        if self.n is None:
            _ = self.container.full_action_spec  # reads n
        index = tensordict.get("action")
        return tensordict.set("action", check_categorical_action(index, self.n))


class DiscreteVelocityTransform(Transform):
    def __init__(self, levels=(5, 5, 3)):
        super().__init__(in_keys_inv=["action"], out_keys_inv=["action"])
        levels = list(levels)
        if not levels or any(int(n) < 1 for n in levels):
            raise ValueError(f"task.action_levels: expected a positive number of levels per axis, got {levels}")
        self.levels = levels
        self._detail = f" (the {'x'.join(str(int(n)) for n in levels)} action grid)"
        self.register_buffer("grid", torch.zeros(0))

    def transform_input_spec(self, input_spec):
        spec = input_spec["full_action_spec", "action"]
        if not isinstance(spec, Bounded):
            raise TypeError(f"DiscreteVelocityTransform needs a Bounded action spec, got {type(spec).__name__}")
        if len(self.levels) != spec.shape[-1]:
            raise ValueError(
                f"task.action_levels: expected {spec.shape[-1]} levels (one per action axis), got {self.levels}"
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
        index = check_categorical_action(tensordict.get("action"), self.grid.shape[0], detail=self._detail)
        return tensordict.set("action", self.grid[index])
