"""``PrivilegedStateTransform``: the simulator's ground truth for a privileged critic (``algo.privileged_critic``).

Writes ``("privileged", "state")`` float ``[B, 14]``, read by the critic only (never by the actor, so an evaluation
does not depend on it), laid out as:

* ``[0:3]`` the true image error ``[e_x, e_y, e_a]`` of the tracked target (index 0): seed eq. 8's
  ``ibvs_errors`` of its true box ``("truth", "boxes")`` (xyxy pixels clipped to the image), noise-free, without
  the perception's misses and the sensing's latency; dimensionless
* ``[3:6]`` its rate, ``backward_rate`` of that error (per second; zero after a reset)
* ``[6:9]`` the true attitude ``("uav", "attitude")``: roll, pitch, yaw in radians
* ``[9:11]`` the horizontal wind ``("uav", "wind")``, m/s (east, north)
* ``[11:13]`` the tracked target's ground velocity relative to the UAV, ``("targets", "velocity")[..., 0, :]``
  minus ``("uav", "velocity")[..., :2]``, m/s
* ``[13]`` the altitude ``("uav", "position")[..., 2]``, m

``("privileged", "error")`` ``[B, 3]`` keeps the step's true error for the next step's rate. The stage draws
nothing from the generator and writes nothing else, so the rest of the chain is as without it.
"""
from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torchrl.data import Unbounded

from tracking_rl.transforms.base import ChainTransform
from tracking_rl.transforms.detections import ensure_group
from tracking_rl.transforms.ibvs_state import backward_rate, ibvs_errors

#: the entries of ``("privileged", "state")`` and their widths, in its order (module docstring)
PARTS = {"error": 3, "rate": 3, "attitude": 3, "wind": 2, "relative_velocity": 2, "altitude": 1}
PRIVILEGED_DIM = sum(PARTS.values())
STATE = ("privileged", "state")
ERROR = ("privileged", "error")
IN_KEYS = [("truth", "boxes"), ("uav", "attitude"), ("uav", "wind"), ("uav", "velocity"), ("uav", "position"),
           ("targets", "velocity")]


class PrivilegedStateTransform(ChainTransform):
    """Writes ``("privileged", "state")`` ``[14]`` and ``("privileged", "error")`` ``[3]`` (module docstring) for
    an image of ``width x height`` pixels, a desired box area of ``desired_area_frac`` of it and a step of ``dt`` s."""

    def __init__(self, width: int, height: int, dt: float, desired_area_frac: float):
        super().__init__(in_keys=IN_KEYS, out_keys=[STATE, ERROR])
        if not 0 < desired_area_frac < 1:
            raise ValueError(f"task.desired_area_frac: expected a fraction of the image in (0, 1), got {desired_area_frac}")
        self.width, self.height, self.dt = int(width), int(height), float(dt)
        self.desired_area = desired_area_frac * width * height

    def transform_observation_spec(self, observation_spec):
        b, dev = observation_spec.shape, observation_spec.device
        group = ensure_group(observation_spec, "privileged")
        group["state"] = Unbounded(shape=(*b, PRIVILEGED_DIM), device=dev)
        group["error"] = Unbounded(shape=(*b, PARTS["error"]), device=dev)
        return observation_spec

    def compute(self, td: TensorDictBase, prev_td: TensorDictBase | None) -> TensorDictBase:
        error = ibvs_errors(td.get(("truth", "boxes"))[..., 0, :].float(), self.width, self.height, self.desired_area)
        rate = torch.zeros_like(error) if prev_td is None else backward_rate(error, prev_td.get(ERROR), self.dt)
        uav_velocity = td.get(("uav", "velocity"))[..., :2]
        parts = [error, rate, td.get(("uav", "attitude")), td.get(("uav", "wind")),
                 td.get(("targets", "velocity"))[..., 0, :] - uav_velocity, td.get(("uav", "position"))[..., 2:3]]
        td.set(ERROR, error)
        td.set(STATE, torch.cat([p.to(error) for p in parts], dim=-1))
        return td
