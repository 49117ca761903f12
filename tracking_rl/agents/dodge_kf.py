"""``policy=dodge_kf``: the ``dodge`` law on onboard information only, for the ``occlusion`` task (no learning).

The scripted ``dodge`` (``tracking_rl.agents.scripted``) reads the simulator's ground truth of the target; this
classical controller reads what the occlusion agent's ``t_occ`` features are computed from
(``tracking_rl.transforms.occlusion_state``), and nothing else:

* the Kalman estimate of the target on the ground (``tracking_rl.transforms.target_estimate``):
  ``("estimate", "position")`` ``p`` ``[2]``, ``("estimate", "velocity")`` ``v`` ``[2]`` and
  ``("estimate", "ready")`` (a detection has initialised the filter);
* the UAV's own position ``("uav", "position")`` ``C`` ``[3]`` (its altitude ``z = C_z``);
* the occluder discs ``("occluders", "centre" | "height" | "radius")`` ``O_k``, ``h_k``, ``r_k``: the map the
  ``t_occ`` features use.

Never ``("targets", ...)``, ``("truth", ...)`` or ``("privileged", ...)`` (tests/test_dodge_kf.py fills those
with NaN and checks that the actions do not change). The law is ``dodge``'s with the estimate in place of the truth
(gains ``controller.dodge_kf.*``, tracking_rl/core/schema.py: ``DodgeKFController``):

    q      = p + T v                                      (the target ``T = lookahead`` seconds ahead)
    need_k = max(0, r_k + m - |q - O_k|) z / h_k           (``m = margin``, metres)
    Delta  = clip(sum_k need_k (q - O_k) / |q - O_k|, -M z, M z)  per axis (``M = max_offset``)
    v_xy   = g (p + Delta - C_xy) + v                      (``g = gain``, 1/s), clipped to ``v_max_xy``; v_z = 0

The offset is the disc geometry of ``geometry.shadow``: a ground point ``q`` is hidden by the disc ``(O, h, r)``
from a camera at ``C = q + (Delta, z)`` iff ``|q - O + (h / z) Delta| < r`` (the shadow test with
``k = z / (z - h)``, divided by ``k``), so moving the camera by ``need_k z / h_k`` along ``q - O_k`` puts the
predicted target ``margin`` metres outside that disc's shadow; ``M z`` is ``M`` image half-widths at hfov 90
degrees. Until the filter has a first detection (``ready`` false) the action is zero (hover). The output is the
DDPG family's ``[-1, 1]`` action (``NormalizedActionTransform``), as the other laws'.
"""
from __future__ import annotations

import torch
from tensordict.nn import TensorDictModule
from torch import nn

from tracking_rl.agents.scripted import dodge_offset

POLICIES = ("dodge_kf",)
IN_KEYS = [("estimate", "position"), ("estimate", "velocity"), ("estimate", "ready"), ("uav", "position"),
           ("occluders", "centre"), ("occluders", "height"), ("occluders", "radius")]


class DodgeKFPolicy(nn.Module):
    """The law of the module docstring; every value from ``controller.dodge_kf`` (no defaults here)."""

    def __init__(self, v_max_xy: float, gain: float, margin: float, lookahead: float, max_offset: float):
        super().__init__()
        self.v_max, self.gain, self.margin = float(v_max_xy), float(gain), float(margin)
        self.lookahead, self.max_offset = float(lookahead), float(max_offset)

    def offset(self, p, v, z, centre, height, radius):
        """``Delta`` ``[B, 2]``: the camera's offset from the estimated target that clears the predicted shadows."""
        return dodge_offset(p, v, z, centre, height, radius, margin=self.margin, lookahead=self.lookahead,
                            max_offset=self.max_offset)

    def forward(self, est_pos, est_vel, ready, cam, centre, height, radius):
        z = cam[..., 2:3]
        goal = est_pos + self.offset(est_pos, est_vel, z, centre, height, radius)
        cmd = ((self.gain * (goal - cam[..., :2]) + est_vel) / self.v_max).clamp(-1.0, 1.0)
        cmd = torch.where(ready, cmd, torch.zeros_like(cmd))  # no estimate yet: hover
        return torch.cat([cmd, torch.zeros_like(cmd[..., :1])], -1)


def dodge_kf_policy(cfg, base) -> TensorDictModule:
    """``policy=dodge_kf`` for ``cfg`` (``controller.dodge_kf``) and the simulator ``base`` (an
    ``envs.UAVTrackingEnv``: its horizontal action bound), on the occlusion task built with
    ``classical.action_adapter`` (the ``[-1, 1]`` action of ``NormalizedActionTransform``)."""
    c = cfg.controller.dodge_kf
    module = DodgeKFPolicy(float(base.action_bounds[0]), gain=float(c.gain), margin=float(c.margin),
                           lookahead=float(c.lookahead), max_offset=float(c.max_offset))
    return TensorDictModule(module, in_keys=IN_KEYS, out_keys=["action"])
