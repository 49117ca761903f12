"""``IBVSStateTransform``: the image-based visual-servoing state of seed ``drl_ibvs_uav_ddpg_td3_per`` eq. (8).

``s_t = [e_x, e_y, e_a, de_x, de_y, de_a]`` from the tracked target's detection: the most confident valid
detection of class ``target_class`` (the seed keeps "the target object with the highest probability").
When no such detection exists the errors are held at their last value and the rates are zero;
``("ibvs", "found")`` says which, and ``("ibvs", "box")`` is the selected detection's fused box (later stages
read it rather than selecting again).
"""
from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torchrl.data import Categorical, Unbounded

from tracking_rl.transforms.base import ChainTransform
from tracking_rl.transforms.detections import ensure_group

ATTITUDE = ("sensing", "attitude")  # roll, pitch, yaw estimate (tracking_rl.transforms.sensing)
COMMAND = ("uav", "command")  # the velocity command the step applied, m/s (envs.uav_env)
POSITION = ("uav", "position")  # its altitude [..., 2] is the altimeter the classical laws read (agents.classical)
#: the altimeter's scale in the observation (task.state_altitude): the middle of the default initial altitude range
#: env.uav.init_altitude = [8, 12] m, so the entry is about 1 at the start of an episode
ALTITUDE_SCALE_M = 10.0


def state_dim(attitude: bool = False, command: bool = False, found: bool = False, altitude: bool = False) -> int:
    """Length of the IBVS observation: eq. 8's 6, then roll and pitch (2), the applied command (3), the found
    flag (1) and the altitude (1), each where on."""
    return 6 + 2 * bool(attitude) + 3 * bool(command) + bool(found) + bool(altitude)


def select_target(confidence: torch.Tensor, labels: torch.Tensor, valid: torch.Tensor, target_class: int):
    """Index ``[B]`` of the most confident valid detection of ``target_class`` and whether one exists."""
    ok = valid & (labels == target_class)
    score = torch.where(ok, confidence, torch.full_like(confidence, -1.0))
    return score.argmax(-1), ok.any(-1)


def ibvs_errors(boxes: torch.Tensor, width: int, height: int, desired_area: float) -> torch.Tensor:
    """Normalised IBVS errors ``[..., 3]`` of xyxy ``boxes`` ``[..., 4]`` (seed eq. 8, normalisation of Sec. VI).

    ``e_x = (u_c - W/2) / (W/2)``, ``e_y = (v_c - H/2) / (H/2)`` with ``(u_c, v_c)`` the box centre: the seed's
    ``e_x / 320``, ``e_y / 240`` at 640x480. The seed calls ``e_a`` "the error magnitude between the target point
    and the image point", which would only repeat ``||[e_x, e_y]||``; we read it as the normalised box-size error
    ``e_a = sqrt(A / A_d) - 1`` with ``A`` the box area and ``A_d`` the desired area (pixels^2). For a ground target
    seen from altitude ``z`` the box side scales as ``1 / z``, so ``e_a = z_d / z - 1``: the relative altitude error,
    the signal the vertical axis needs.
    """
    cx = 0.5 * (boxes[..., 0] + boxes[..., 2])
    cy = 0.5 * (boxes[..., 1] + boxes[..., 3])
    area = ((boxes[..., 2] - boxes[..., 0]).clamp(min=0) * (boxes[..., 3] - boxes[..., 1]).clamp(min=0))
    e_x = (cx - width / 2) / (width / 2)
    e_y = (cy - height / 2) / (height / 2)
    e_a = torch.sqrt(area / desired_area) - 1.0
    return torch.stack([e_x, e_y, e_a], dim=-1)


def backward_rate(error: torch.Tensor, prev_error: torch.Tensor, dt: float) -> torch.Tensor:
    """Seed eq. (8) rate terms: the backward difference ``(e_t - e_{t-1}) / dt`` (per second)."""
    return (error - prev_error) / dt


class IBVSStateTransform(ChainTransform):
    """Writes ``observation`` ``[6]`` (eq. 8), ``("ibvs", "error")`` ``[3]``, ``("ibvs", "rate")`` ``[3]``,
    ``("ibvs", "found")`` ``[1]``, ``("ibvs", "box")`` ``[4]`` (xyxy; meaningless where not found).

    With ``attitude=True`` (``task.state_attitude``) the observation is ``[8]``: eq. 8 and then the roll and pitch
    of the attitude estimate ``("sensing", "attitude")`` in radians, of the frame the detections come from. On a
    body-fixed camera the image moves with the airframe's tilt; with it an agent can tell its own motion from the
    target's, the information the ``ibvs`` law's de-rotation uses (``controller.ibvs.derotate``).

    With ``command_scale=(v_xy, v_xy, v_z)`` (``task.state_command``) three more entries follow: the velocity
    command the last step applied, ``("uav", "command")``, divided by the action bounds (so in ``[-1, 1]``; zero
    after a reset). Under an attitude lag, latency and wind the errors alone are not a Markov state; the command the
    autopilot is still executing is what the controller itself knows (it issued it), and a PID carries the like in
    its integral.

    With ``found=True`` (``task.state_found``) one more entry follows: ``("ibvs", "found")`` as 1.0 / 0.0. With
    ``altitude=True`` (``task.state_altitude``) then one more: the UAV's altitude ``("uav", "position")[..., 2]``
    over ``ALTITUDE_SCALE_M``, the altimeter the classical laws take their depth from (``agents.classical``: the
    current altitude, undelayed and noise-free, as the laws read it). Layout: ``[eq. 8 (6), roll, pitch (2),
    command (3), found (1), altitude (1)]``, each group only where on.
    """

    def __init__(self, width: int, height: int, dt: float, desired_area_frac: float = 0.02, target_class: int = 0,
                 attitude: bool = False, command_scale: tuple[float, float, float] | None = None,
                 found: bool = False, altitude: bool = False):
        in_keys = [("detections", "fused_boxes")] + ([ATTITUDE] if attitude else [])
        in_keys += ([COMMAND] if command_scale is not None else []) + ([POSITION] if altitude else [])
        super().__init__(in_keys=in_keys, out_keys=["observation"])
        self.attitude, self.found, self.altitude = bool(attitude), bool(found), bool(altitude)
        if command_scale is not None:
            command_scale = tuple(float(v) for v in command_scale)
            if len(command_scale) != 3 or min(command_scale) <= 0:
                raise ValueError("command_scale: expected three action bounds > 0 (v_xy, v_xy, v_z), "
                                 f"got {command_scale}")
        self.command_scale = command_scale
        if not 0 < desired_area_frac < 1:
            raise ValueError(f"task.desired_area_frac: expected a fraction of the image in (0, 1), got {desired_area_frac}")
        self.width, self.height, self.dt = width, height, dt
        self.desired_area = desired_area_frac * width * height
        self.target_class = target_class

    @property
    def obs_dim(self) -> int:
        return state_dim(self.attitude, self.command_scale is not None, self.found, self.altitude)

    def transform_observation_spec(self, observation_spec):
        b, dev = observation_spec.shape, observation_spec.device
        observation_spec["observation"] = Unbounded(shape=(*b, self.obs_dim), device=dev)
        group = ensure_group(observation_spec, "ibvs")
        group["error"] = Unbounded(shape=(*b, 3), device=dev)
        group["rate"] = Unbounded(shape=(*b, 3), device=dev)
        group["found"] = Categorical(2, shape=(*b, 1), dtype=torch.bool, device=dev)
        group["box"] = Unbounded(shape=(*b, 4), device=dev)
        return observation_spec

    def compute(self, td: TensorDictBase, prev_td: TensorDictBase | None) -> TensorDictBase:
        det = td.get("detections")
        idx, found = select_target(det.get("confidence"), det.get("labels"), det.get("valid"), self.target_class)
        box = det.get("fused_boxes").gather(-2, idx.view(-1, 1, 1).expand(-1, 1, 4)).squeeze(-2)
        error = ibvs_errors(box, self.width, self.height, self.desired_area)
        if prev_td is None:
            prev = torch.zeros_like(error)
            rate = torch.zeros_like(error)
        else:
            prev = prev_td.get(("ibvs", "error"))
            rate = backward_rate(error, prev, self.dt)
        f = found.unsqueeze(-1)
        error = torch.where(f, error, prev)
        rate = torch.where(f, rate, torch.zeros_like(rate))
        td.set(("ibvs", "error"), error)
        td.set(("ibvs", "rate"), rate)
        td.set(("ibvs", "found"), f)
        td.set(("ibvs", "box"), box)
        td.set("observation", torch.cat(self._parts(td, error, rate, f), dim=-1))
        return td

    def _parts(self, td: TensorDictBase, error: torch.Tensor, rate: torch.Tensor, found: torch.Tensor) -> list:
        """The observation's pieces, in the layout of the class docstring."""
        parts = [error, rate] + ([td.get(ATTITUDE)[..., :2].to(error)] if self.attitude else [])
        if self.command_scale is not None:
            parts.append(td.get(COMMAND).to(error) / error.new_tensor(self.command_scale))
        if self.found:
            parts.append(found.to(error))
        if self.altitude:
            parts.append(td.get(POSITION)[..., 2:3].to(error) / ALTITUDE_SCALE_M)
        return parts
