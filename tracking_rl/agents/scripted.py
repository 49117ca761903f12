"""Scripted reference policies for the ``ibvs`` and ``occlusion`` tasks (continuous actions, no learning).

Both read the simulator's ground truth (``("targets", "position" | "velocity")``), so they are *privileged*
references that bracket a learned policy, not trackers: ``follow`` is the naive follower that keeps the camera
right above the target (it loses sight whenever the target drives under a disc), ``dodge`` also offsets the
camera so that the line of sight passes beside the discs. They output the ``[-1, 1]`` action of the DDPG family's
chain (``NormalizedActionTransform``): ``v_xy = gain (goal - C_xy) + v_target``, clipped to ``v_max_xy``; altitude held.

Dodge offset: a ground point ``p`` is hidden by a disc ``(O, h, r)`` seen from ``C = p + (Delta, z)`` iff
``|p - O + (h / z) Delta| < r`` (the occlusion test of ``geometry.shadow`` with ``k = z / (z - h)``, divided by
``k``). For each disc the camera moves along ``p - O`` (away from the disc) by ``(r + margin - |p - O|) z / h``
wherever that is positive, with ``p`` the target ``lookahead`` seconds ahead; the sum is limited to
``max_offset * z`` per axis (the image's half-width at hfov 90 degrees is ``z``).
"""
from __future__ import annotations

import torch
from tensordict.nn import TensorDictModule
from torch import nn

from tracking_rl.transforms.scale_action import NormalizedActionTransform

POLICIES = ("follow", "dodge")
#: the privileged references' fixed gains (not config keys: a reference does not move; controller.dodge_kf, its
#: onboard counterpart, starts from the same values and is tuned)
REFERENCE_GAINS = {"gain": 1.0, "margin": 1.0, "lookahead": 1.0, "max_offset": 0.6}


class ScriptedPolicy(nn.Module):
    def __init__(self, v_max_xy: float, dodge: bool, gain: float, margin: float, lookahead: float, max_offset: float):
        super().__init__()
        self.v_max, self.dodge, self.gain = float(v_max_xy), bool(dodge), float(gain)
        self.margin, self.lookahead, self.max_offset = float(margin), float(lookahead), float(max_offset)

    def forward(self, target_pos, target_vel, cam, disc_centre, disc_height, disc_radius):
        p, v = target_pos[..., 0, :], target_vel[..., 0, :]
        goal = p
        if self.dodge:
            goal = p + dodge_offset(p, v, cam[..., 2:3], disc_centre, disc_height, disc_radius,
                                    margin=self.margin, lookahead=self.lookahead, max_offset=self.max_offset)
        cmd = (self.gain * (goal - cam[..., :2]) + v) / self.v_max
        return torch.cat([cmd.clamp(-1.0, 1.0), torch.zeros_like(cmd[..., :1])], -1)


def dodge_offset(p, v, z, centre, height, radius, margin: float, lookahead: float, max_offset: float):
    """The module docstring's offset ``Delta`` ``[B, 2]`` of the camera from the ground point ``p`` ``[B, 2]``
    moving at ``v`` ``[B, 2]``, seen from altitude ``z`` ``[B, 1]``, past the discs ``centre`` ``[B, K, 2]``,
    ``height`` and ``radius`` ``[B, K]``: zero when ``K = 0``. ``dodge`` calls it with the truth, ``dodge_kf``
    (tracking_rl.agents.dodge_kf) with the Kalman estimate."""
    if radius.shape[-1] == 0:
        return torch.zeros_like(p)
    rel = (p + v * lookahead).unsqueeze(-2) - centre  # [B, K, 2]
    dist = rel.norm(dim=-1)
    need = (radius + margin - dist).clamp(min=0.0) * z / height
    delta = (rel / dist.clamp(min=1e-6).unsqueeze(-1) * need.unsqueeze(-1)).sum(-2)
    bound = max_offset * z
    return torch.maximum(torch.minimum(delta, bound), -bound)


def action_adapter(levels=None) -> NormalizedActionTransform:
    """The scripted policies' action reaches the task as the DDPG family's does: ``[-1, 1]`` per axis, scaled."""
    return NormalizedActionTransform()


def scripted_policy(name: str, cfg) -> TensorDictModule:
    """``follow`` or ``dodge`` for ``cfg`` (its ``env.uav.v_max_xy``), on a task built with :func:`action_adapter`
    (``make_task(cfg, action_adapter)``), whatever ``cfg.algo`` says."""
    if name not in POLICIES:
        raise ValueError(f"policy: expected one of {POLICIES} (or a checkpoint=...), got {name!r}")
    module = ScriptedPolicy(cfg.env.uav.v_max_xy, dodge=name == "dodge", **REFERENCE_GAINS)
    keys = [("targets", "position"), ("targets", "velocity"), ("uav", "position"),
            ("occluders", "centre"), ("occluders", "height"), ("occluders", "radius")]
    return TensorDictModule(module, in_keys=keys, out_keys=["action"])
