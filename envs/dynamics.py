"""UAV (point mass or quadrotor), wind and ground-target motion: pure, batched update rules.

Frames and angles
-----------------
World frame W: x east, y north, z up (ENU). Body frame B: x forward, y left, z up (FLU); the rotors' thrust acts
along ``+z_B``. The attitude is ``(roll phi, pitch theta, yaw psi)`` in radians with

    R_WB = Rz(psi) Ry(theta) Rx(phi),    z_B in W = R_WB e3 = (c_psi s_theta c_phi + s_psi s_phi,
                                                               s_psi s_theta c_phi - c_psi s_phi,
                                                               c_theta c_phi)

so at ``psi = 0`` a positive pitch tilts the thrust towards ``+x`` (east) and a positive roll towards ``-y``
(south); ``psi = 0`` points the nose east. The total tilt (angle between ``z_B`` and ``z_W``) has
``cos(tilt) = c_theta c_phi``.

Point mass (``env.uav.model=point_mass``, :func:`uav_velocity_update`)
----------------------------------------------------------------------
The closed loop "velocity command -> ground velocity" as a first-order lag ``tau`` with acceleration limits; the
attitude is not modelled (zeros).

Quadrotor (``env.uav.model=quadrotor``, :func:`quadrotor_step`)
----------------------------------------------------------------
Specific forces (per unit mass, m/s^2): thrust ``T z_B`` (``0 <= T <= thrust_max_g g``), gravity ``-g e3`` and a
linear drag against the air-relative velocity, ``-drag (v - w)`` (``w`` the wind, horizontal). So

    dv/dt = T R_WB e3 - g e3 - drag (v - w).                                                          (Q1)

Inner loop (the autopilot, one update per step of ``dt``): a proportional velocity loop with gain ``vel_gain``
(1/s) plus the drag it expects in still air at the commanded velocity,

    a_des = vel_gain (v_cmd - v) + drag v_cmd,                                                         (Q2)

limited to ``a_max_xy`` (horizontal norm) and ``a_max_z`` (0: no limit) as the point mass's acceleration. The
wanted specific force is ``f = a_des + g e3``; it is made feasible (physics, not clamping of an input):
``f_z`` in ``[0, T_max]`` (no negative thrust), then the horizontal part is scaled down, keeping its direction,
to ``|f_xy| <= min(f_z tan(tilt_max), sqrt(T_max^2 - f_z^2))`` (total tilt at most ``tilt_max``, thrust at
most ``T_max``). Solving ``f = T R_WB e3`` for the attitude at the held yaw ``psi``: with ``h = Rz(-psi) f``
(``h = T (s_theta c_phi, -s_phi, c_theta c_phi)``),

    T_d = |f|,   theta_d = atan2(h_x, h_z),   phi_d = atan2(-h_y, sqrt(h_x^2 + h_z^2)).                (Q3)

In steady level acceleration ``a`` along the nose (``v_z`` constant) this is ``tan(theta) = a / g``, sideways
``tan(phi) = -a_y / g``. The total-tilt limit bounds ``|phi|`` and ``|theta|`` by ``tilt_max`` too.

Attitude response: roll and pitch follow their set points as a first-order lag ``attitude_tau`` (exact
discretisation, ``x += (x_d - x)(1 - exp(-dt / attitude_tau))``; 0: at once). As the set of attitudes with
``c_theta c_phi >= cos(tilt_max)`` is convex in ``(phi, theta)`` (``log cos`` is concave), the lagged attitude
stays within the tilt limit. The thrust acts at once (rotor dynamics are much faster) along the new body axis,
set for the vertical force asked for at the tilt reached (tilt compensation), ``T = min(f_z / (c_theta c_phi),
T_max)``: while the attitude lags, the vertical loop is not disturbed, and in steady state ``T = T_d``.
Yaw: the action has no yaw channel, so the autopilot holds the heading set at reset (0, nose east;
the camera's mounting ``yaw_deg`` sets where it looks) with the same lag, its rate limited to ``yaw_rate_max``
(rad/s); nothing in this model turns the UAV, so yaw stays 0 (the state is kept for a yaw command later).

Velocity: (Q1) with the thrust held over the step, integrated exactly for the drag,
``v' = v_inf + (v - v_inf) exp(-drag dt)``, ``v_inf = w + (T z_B - g e3) / drag`` (``v + (T z_B - g e3) dt``
at ``drag = 0``); position ``p' = p + v' dt`` as the point mass's (:func:`point_mass_step`).

Wind (both models, :func:`wind_gust_step`)
------------------------------------------
``w = mean + g`` (horizontal), ``g`` an Ornstein-Uhlenbeck gust per environment and axis with standard deviation
``gust_std`` and correlation time ``gust_tau``, stepped with its exact discretisation. On the quadrotor the wind
acts through the drag in (Q1): with ``v_cmd = 0`` the steady state of (Q1)-(Q2) is ``v = drag w / (vel_gain + drag)``
(a drift downwind) with the thrust tilted into the wind. The point mass's lag is its closed loop identified in
still air, so the wind adds only the drag the loop does not expect, ``drag w``:
``dv/dt = (v_cmd - v) / tau + drag w = (v_cmd + tau drag w - v) / tau`` (:func:`wind_velocity_target`), a lag
towards ``v_cmd + tau drag w``; a perfect inner loop (``tau = 0``) rejects the wind entirely, a slower one drifts
``tau drag w`` downwind, the drift the quadrotor's P loop has with ``1 / tau = vel_gain + drag``.
"""
from __future__ import annotations

import math

import torch

MOTION_MODELS = ("static", "constant_velocity", "constant_acceleration", "random_turns")
UAV_MODELS = ("point_mass", "quadrotor")
GRAVITY = 9.81  # m/s^2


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


def _limit_accel(a: torch.Tensor, a_max_xy: float, a_max_z: float) -> torch.Tensor:
    """``a`` with its horizontal norm at most ``a_max_xy`` and its vertical magnitude at most ``a_max_z`` (0: none)."""
    a_xy, a_z = a[..., :2], a[..., 2:]
    if a_max_xy > 0:
        norm = a_xy.norm(dim=-1, keepdim=True)
        a_xy = a_xy * torch.where(norm > a_max_xy, a_max_xy / norm.clamp(min=1e-12), torch.ones_like(norm))
    if a_max_z > 0:
        a_z = a_z.clamp(-a_max_z, a_max_z)
    return torch.cat([a_xy, a_z], dim=-1)


def wind_velocity_target(v_cmd: torch.Tensor, wind_xy: torch.Tensor, tau: float, drag: float) -> torch.Tensor:
    """The point mass's lag target under wind: ``v_cmd + tau drag w`` (module docstring, "Wind")."""
    shift = tau * drag * wind_xy
    return v_cmd + torch.cat([shift, torch.zeros_like(v_cmd[..., 2:])], dim=-1)


def wind_gust_step(gust: torch.Tensor, dt: float, std: float | torch.Tensor, tau: float,
                   noise: torch.Tensor) -> torch.Tensor:
    """One exact step of the Ornstein-Uhlenbeck gust ``dg = -g / tau dt + std sqrt(2 / tau) dW``.

    ``std``: one value, or a tensor that broadcasts against ``gust`` (``[B, 1]``: one per environment).

    Over ``dt`` the solution is ``g' = g e^{-dt/tau} + std sqrt(1 - e^{-2 dt/tau}) xi`` with ``xi ~ N(0, 1)``
    (``noise``): mean-reverting to 0, stationary variance ``std^2``, autocorrelation ``e^{-|lag|/tau}``.
    """
    decay = math.exp(-dt / tau)
    return gust * decay + std * math.sqrt(1.0 - decay * decay) * noise


def body_z_axis(att: torch.Tensor) -> torch.Tensor:
    """``R_WB e3`` ``[..., 3]`` for attitudes ``(roll, pitch, yaw)`` ``[..., 3]`` (module docstring)."""
    phi, theta, psi = att.unbind(-1)
    cf, sf, ct, st, cp, sp = phi.cos(), phi.sin(), theta.cos(), theta.sin(), psi.cos(), psi.sin()
    return torch.stack([cp * st * cf + sp * sf, sp * st * cf - cp * sf, ct * cf], dim=-1)


def velocity_controller(v: torch.Tensor, v_cmd: torch.Tensor, gain: float, drag: float, a_max_xy: float,
                        a_max_z: float) -> torch.Tensor:
    """The inner loop's acceleration set point (Q2): ``vel_gain (v_cmd - v) + drag v_cmd``, limited."""
    return _limit_accel(gain * (v_cmd - v) + drag * v_cmd, a_max_xy, a_max_z)


def thrust_attitude(a_des: torch.Tensor, yaw: torch.Tensor, tilt_max: float, thrust_max: float,
                    g: float = GRAVITY) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """``(roll_d, pitch_d, T_d)`` that give the specific force ``a_des + g e3`` at the heading ``yaw`` (Q3).

    The force is made feasible first: ``0 <= f_z <= thrust_max``, then ``|f_xy|`` scaled down to
    ``min(f_z tan(tilt_max), sqrt(thrust_max^2 - f_z^2))`` (``tilt_max`` in radians, ``thrust_max`` in m/s^2).
    """
    fz = (a_des[..., 2] + g).clamp(0.0, thrust_max)
    fxy = a_des[..., :2]
    h_max = torch.minimum(fz * math.tan(tilt_max), (thrust_max * thrust_max - fz * fz).clamp(min=0.0).sqrt())
    norm = fxy.norm(dim=-1)
    scale = torch.where(norm > h_max, h_max / norm.clamp(min=1e-12), torch.ones_like(norm))
    fx, fy = fxy[..., 0] * scale, fxy[..., 1] * scale
    c, s = yaw.cos(), yaw.sin()
    hx, hy = c * fx + s * fy, -s * fx + c * fy
    pitch = torch.atan2(hx, fz)
    roll = torch.atan2(-hy, torch.sqrt(hx * hx + fz * fz))
    thrust = torch.sqrt(fx * fx + fy * fy + fz * fz)
    return roll, pitch, thrust


def _lag_gain(dt: float, tau: float | torch.Tensor) -> float | torch.Tensor:
    """``1 - exp(-dt / tau)`` (1 at ``tau = 0``), for one ``tau`` or a tensor of them."""
    if isinstance(tau, torch.Tensor):
        return 1.0 - torch.exp(-dt / tau.clamp(min=1e-12))  # tau = 0: exp(-inf-ish) = 0, gain 1
    return 1.0 if tau <= 0 else 1.0 - math.exp(-dt / tau)


def attitude_update(att: torch.Tensor, att_d: torch.Tensor, dt: float, tau: float | torch.Tensor,
                    yaw_rate_max: float) -> torch.Tensor:
    """First-order response of ``(roll, pitch, yaw)`` to the set points ``att_d`` with time constant ``tau``.

    ``x += (x_d - x)(1 - exp(-dt / tau))`` (``tau = 0``: at once); the yaw moves along the shorter way round, at
    most ``yaw_rate_max dt`` per step. ``tau``: one value, or a tensor ``[...]`` (one per environment).
    """
    gain = _lag_gain(dt, tau)
    gain_rp = gain.unsqueeze(-1) if isinstance(gain, torch.Tensor) else gain
    d = att_d - att
    d_yaw = torch.remainder(d[..., 2] + math.pi, 2 * math.pi) - math.pi
    d_yaw = (d_yaw * gain).clamp(-yaw_rate_max * dt, yaw_rate_max * dt)
    new = torch.cat([att[..., :2] + d[..., :2] * gain_rp, (att[..., 2] + d_yaw).unsqueeze(-1)], dim=-1)
    new_yaw = torch.remainder(new[..., 2] + math.pi, 2 * math.pi) - math.pi
    return torch.cat([new[..., :2], new_yaw.unsqueeze(-1)], dim=-1)


def quadrotor_step(v: torch.Tensor, att: torch.Tensor, v_cmd: torch.Tensor, wind_xy: torch.Tensor, yaw_sp: torch.Tensor,
                   dt: float, *, vel_gain: float, drag: float, attitude_tau: float | torch.Tensor, tilt_max: float,
                   thrust_max: float, yaw_rate_max: float, a_max_xy: float, a_max_z: float,
                   g: float = GRAVITY) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """One step of the quadrotor (module docstring, (Q1)-(Q3)): returns ``(v', att', T)`` (``T`` the thrust applied).

    ``v``, ``v_cmd`` ``[..., 3]`` ground velocities, ``att`` ``[..., 3]`` (roll, pitch, yaw), ``wind_xy``
    ``[..., 2]``, ``yaw_sp`` ``[...]`` the held heading; ``tilt_max`` in radians, ``thrust_max`` in m/s^2;
    ``attitude_tau`` one value or ``[...]`` (one per environment, ``env.randomize``).
    """
    a_des = velocity_controller(v, v_cmd, vel_gain, drag, a_max_xy, a_max_z)
    roll_d, pitch_d, _ = thrust_attitude(a_des, att[..., 2], tilt_max, thrust_max, g)
    att = attitude_update(att, torch.stack([roll_d, pitch_d, yaw_sp], dim=-1), dt, attitude_tau, yaw_rate_max)
    z_b = body_z_axis(att)
    fz = (a_des[..., 2] + g).clamp(0.0, thrust_max)  # the vertical force thrust_attitude made feasible
    thrust = torch.minimum(fz / z_b[..., 2], torch.full_like(fz, thrust_max))  # tilt compensation; cos(tilt) > 0
    a_thrust = thrust.unsqueeze(-1) * z_b
    a_thrust = torch.cat([a_thrust[..., :2], a_thrust[..., 2:] - g], dim=-1)
    wind = torch.cat([wind_xy, torch.zeros_like(wind_xy[..., :1])], dim=-1)
    if drag > 0:
        decay = math.exp(-drag * dt)
        v_inf = wind + a_thrust / drag
        v = v_inf + (v - v_inf) * decay
    else:
        v = v + a_thrust * dt
    return v, att, thrust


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
    rate the caller redraws at random times; the caller also stops and restarts these targets
    (``targets.stop_prob``, ``stop_mean_s``: ``envs.world``'s docstring), passing a stopped one with zero velocity
    and acceleration, so it stays where it is. Targets bounce off the square arena ``|x|, |y| <= arena_half``.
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
