"""Point-mass UAV and ground-target motion: pure, batched update rules."""
from __future__ import annotations

import torch

MOTION_MODELS = ("static", "constant_velocity", "constant_acceleration", "random_turns")


def uav_velocity_update(v: torch.Tensor, v_cmd: torch.Tensor, dt: float, tau: float, a_max_xy: float, a_max_z: float) -> torch.Tensor:
    """Velocity the inner-loop controller reaches after one step of ``dt``.

    A first-order lag ``dv/dt = (v_cmd - v) / tau`` (exact discretisation ``1 - exp(-dt / tau)``; ``tau = 0``
    follows the command at once), then the change is limited to ``a_max * dt`` (horizontal norm, vertical
    magnitude). This stands in for the inner loop the IBVS seed (section V.B) leaves to the autopilot.
    """
    gain = 1.0 if tau <= 0 else 1.0 - torch.exp(torch.tensor(-dt / tau)).item()
    dv = (v_cmd - v) * gain
    dv_xy, dv_z = dv[..., :2], dv[..., 2:]
    if a_max_xy > 0:
        norm = dv_xy.norm(dim=-1, keepdim=True)
        limit = a_max_xy * dt
        dv_xy = dv_xy * torch.where(norm > limit, limit / norm.clamp(min=1e-12), torch.ones_like(norm))
    if a_max_z > 0:
        dv_z = dv_z.clamp(-a_max_z * dt, a_max_z * dt)
    return v + torch.cat([dv_xy, dv_z], dim=-1)


def point_mass_step(p: torch.Tensor, v: torch.Tensor, dt: float) -> torch.Tensor:
    """IBVS seed eq. (10): ``Y_{t+1} = Y_t + V_t dt``."""
    return p + v * dt


def target_step(
    pos: torch.Tensor,
    vel: torch.Tensor,
    acc: torch.Tensor,
    yaw_rate: torch.Tensor,
    model: torch.Tensor,
    dt: float,
    speed_max: float,
    arena_half: float,
):
    """One step of every ground target (``[..., T, 2]`` tensors, ``model`` an index into ``MOTION_MODELS``).

    static: no motion. constant_velocity: ``p += v dt``. constant_acceleration:
    ``p += v dt + a dt^2 / 2``, ``v += a dt``, the acceleration dropping to zero once the speed reaches
    ``speed_max`` (a vehicle's top speed). random_turns: the velocity turns at ``yaw_rate`` (rad/s), a
    rate the caller redraws at random times. Targets bounce off the square arena ``|x|, |y| <= arena_half``.
    Returns the new ``(pos, vel, acc)``.
    """
    is_static = (model == 0).unsqueeze(-1)
    is_acc = (model == 2).unsqueeze(-1)
    is_turn = (model == 3).unsqueeze(-1)

    ang = yaw_rate.unsqueeze(-1) * dt
    c, s = torch.cos(ang), torch.sin(ang)
    turned = torch.cat([c * vel[..., :1] - s * vel[..., 1:], s * vel[..., :1] + c * vel[..., 1:]], dim=-1)
    vel = torch.where(is_turn, turned, vel)

    a = torch.where(is_acc, acc, torch.zeros_like(acc))
    new_pos = pos + vel * dt + 0.5 * a * dt * dt
    new_vel = vel + a * dt
    speed = new_vel.norm(dim=-1, keepdim=True)
    over = speed > speed_max
    new_vel = torch.where(over, new_vel * speed_max / speed.clamp(min=1e-12), new_vel)
    acc = torch.where(over & is_acc, torch.zeros_like(acc), acc)

    # reflect at the arena walls
    over_hi = new_pos > arena_half
    over_lo = new_pos < -arena_half
    new_pos = torch.where(over_hi, 2 * arena_half - new_pos, new_pos)
    new_pos = torch.where(over_lo, -2 * arena_half - new_pos, new_pos)
    flip = over_hi | over_lo
    new_vel = torch.where(flip, -new_vel, new_vel)
    acc = torch.where(flip, -acc, acc)

    new_pos = torch.where(is_static, pos, new_pos)
    new_vel = torch.where(is_static, torch.zeros_like(vel), new_vel)
    return new_pos, new_vel, acc
