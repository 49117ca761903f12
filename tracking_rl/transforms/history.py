"""``HistoryTransform``: the last ``K`` steps of the episode appended to the observation (``task.history = K``).

A step's frame is ``[c (3), e (3), f (1)]``: ``c`` the velocity command the step applied to the UAV,
``("uav", "command")`` (the one issued ``env.uav.action_latency`` steps earlier; with ``task.residual``, the law's
command plus the agent's correction), divided by the action bounds (so in ``[-1, 1]``); ``e`` and ``f`` the IBVS
error ``("ibvs", "error")`` and found flag ``("ibvs", "found")`` (1.0 / 0.0) of the observation the step started
from, the state the command was applied in. The observation gains the ``K`` frames
flattened, oldest first (``7 K`` entries, after everything the chain wrote before it); the current error and flag
are the observation's own.

The frames live in the tensordict, ``("history", "command" | "error" | "found")`` ``[K, 3 | 3 | 1]`` (oldest
first; ``found`` a float): every step drops the oldest and appends the new one. A reset fills them with zeros, a
frame that is all zeros standing for "before the episode"; a partial reset of a batch zeroes only the envs that
reset (the others keep theirs: the environment restores their entries from the tensordict it was given).
"""
from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torchrl.data import Unbounded

from tracking_rl.transforms.base import ChainTransform
from tracking_rl.transforms.detections import ensure_group

#: the frame's parts and their widths, in the frame's order
PARTS = {"command": 3, "error": 3, "found": 1}
FRAME = sum(PARTS.values())


class HistoryTransform(ChainTransform):
    """Appends ``7 * steps`` entries to ``observation``, writes the ``("history", ...)`` frames (module docstring)."""

    def __init__(self, steps: int, command_scale: tuple[float, float, float]):
        super().__init__(in_keys=["observation", ("uav", "command"), ("ibvs", "error"), ("ibvs", "found")],
                         out_keys=["observation"])
        if isinstance(steps, bool) or not isinstance(steps, int) or steps < 1:
            raise ValueError(f"task.history: expected an integer >= 1 for a history stage, got {steps!r}")
        scale = tuple(float(v) for v in command_scale)
        if len(scale) != 3 or min(scale) <= 0:
            raise ValueError(f"command_scale: expected three action bounds > 0 (v_xy, v_xy, v_z), got {scale}")
        self.steps, self.command_scale = steps, scale

    def transform_observation_spec(self, observation_spec):
        b, dev = observation_spec.shape, observation_spec.device
        width = observation_spec["observation"].shape[-1] + FRAME * self.steps
        observation_spec["observation"] = Unbounded(shape=(*b, width), device=dev)
        group = ensure_group(observation_spec, "history")
        for key, n in PARTS.items():
            group[key] = Unbounded(shape=(*b, self.steps, n), device=dev)
        return observation_spec

    def frame(self, td: TensorDictBase, prev_td: TensorDictBase) -> dict:
        """This step's ``command``, ``error``, ``found`` ``[B, 1, n]``: the applied command, the previous state."""
        command = td.get(("uav", "command")).float()
        command = command / command.new_tensor(self.command_scale)
        error, found = prev_td.get(("ibvs", "error")).float(), prev_td.get(("ibvs", "found")).float()
        return {"command": command.unsqueeze(-2), "error": error.unsqueeze(-2), "found": found.unsqueeze(-2)}

    def compute(self, td: TensorDictBase, prev_td: TensorDictBase | None) -> TensorDictBase:
        obs = td.get("observation")
        if prev_td is None:
            frames = {k: obs.new_zeros(*obs.shape[:-1], self.steps, n) for k, n in PARTS.items()}
        else:
            new = self.frame(td, prev_td)
            frames = {k: torch.cat([prev_td.get(("history", k))[..., 1:, :], new[k]], -2) for k in PARTS}
        for key, value in frames.items():
            td.set(("history", key), value)
        flat = torch.cat([frames[k] for k in PARTS], -1).flatten(-2)  # [B, K * 7]: frame after frame
        td.set("observation", torch.cat([obs, flat.to(obs)], -1))
        return td
