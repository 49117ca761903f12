"""The batched world: UAV, ground targets and the camera, all in tensors, no per-environment loop.

``World`` is the raw simulator (``reset(mask)``, ``step(v_cmd)``); ``envs.uav_env.UAVTrackingEnv`` wraps it
as a TorchRL ``EnvBase``. Randomness comes from the world's own ``torch.Generator`` (never the global RNG),
seeded by ``seed()``, so a world's trajectory depends only on its seed and the actions it receives.

The UAV is ``env.uav.model``'s (``envs.dynamics``: a point mass or a quadrotor whose attitude is ``uav_att``),
pushed by the wind (``env.wind``: mean plus an Ornstein-Uhlenbeck gust ``wind_gust`` per environment, drawn only
when ``gust_std > 0``, so a still-air world keeps its random stream), and its velocity commands reach it
``env.uav.action_latency`` steps late (the FIFO ``cmd_fifo``, zero commands after a reset).

A ``random_turns`` target turns and, with ``targets.stop_prob > 0``, stops (``envs.dynamics.target_step``). Each
step, before the targets move, and in this order:

* turns (``turn_prob > 0``): with probability ``turn_prob`` the yaw rate is redrawn, uniform in
  ``[-turn_rate_max, turn_rate_max]`` rad/s (a stopped target's too: it applies once it moves again);
* stops (``stop_prob > 0``; one uniform ``u`` per target): a moving target stops when ``u < p_stop =
  stop_prob``, saving its velocity as ``tgt_cruise``; a stopped one starts again when ``u < p_go = dt /
  stop_mean_s``, its velocity set back to ``tgt_cruise``. A stopped target (``tgt_stopped``) has exactly zero
  velocity and acceleration for the whole step and keeps its position and heading. So a stop lasts ``n >= 1``
  steps with ``P(n) = (1 - p_go)^(n - 1) p_go`` (mean ``stop_mean_s`` seconds), and in the long run a fraction
  ``p_stop / (p_stop + p_go)`` of the steps end stopped. A restarting target moves in its restart step: its
  velocity after that step is ``tgt_cruise`` turned by ``yaw_rate dt`` (as every moving random_turns target's).

These draws happen only when their probability is positive, so a world without turns or stops keeps its random
stream. After a reset every target moves.

Domain randomisation (``env.randomize``, the training env only): at each environment's reset (only those
``reset(mask)`` names) the world draws that environment's attitude lag ``attitude_tau`` ``[B]`` (s), mean wind
``wind_mean`` ``[B, 2]`` (m/s: a speed in ``randomize.wind_speed`` towards a heading uniform in ``[0, 2 pi)``) and
gust std ``gust_std`` ``[B]`` (m/s), each uniform in its range, from the world's generator, after the scene's draws
and before the initial gust. A null range leaves that parameter at its ``env.uav`` / ``env.wind`` value for every
environment; with every range null nothing is drawn and the step uses the scalar values, as without randomisation.
"""
from __future__ import annotations

import math

import torch

from envs.config import SimConfig
from envs.dynamics import (
    GRAVITY,
    MOTION_MODELS,
    point_mass_step,
    quadrotor_step,
    target_step,
    uav_velocity_update,
    wind_gust_step,
    wind_velocity_target,
)
from tracking_rl.geometry.camera import (
    backproject_to_ground,
    camera_rotation,
    footprint_corners,
    project,
    project_boxes,
)
from tracking_rl.geometry.shadow import is_occluded

#: footprint sample grid (along length x width) for the occluded fraction of a target
_SAMPLES = (10, 5)


class World:
    def __init__(self, cfg: SimConfig):
        self.cfg = cfg
        self.n = cfg.num_envs
        self.device = torch.device(cfg.device)
        self.generator = torch.Generator(device=self.device)
        self.generator.manual_seed(0)
        cam = cfg.camera
        self.K = cam.intrinsics().to(self.device)
        self.R = cam.rotation().to(self.device)  # the mounting R_BC; R_WC itself for a gimbal (camera_rotation)
        b, t = self.n, cfg.targets.num
        z = lambda *s: torch.zeros(*s, device=self.device)  # noqa: E731
        self.uav_pos, self.uav_vel = z(b, 3), z(b, 3)
        self.uav_att = z(b, 3)  # roll, pitch, yaw (rad; envs.dynamics' frames); zeros for the point mass
        self.cmd_fifo = z(b, cfg.uav.action_latency, 3)  # issued, not yet applied; oldest first
        self.wind_gust = z(b, 2)
        # per-environment physical parameters (env.randomize redraws them at reset; else the config's, fixed)
        self.wind_mean = torch.tensor([float(x) for x in cfg.wind.mean], device=self.device).repeat(b, 1)
        self.attitude_tau = torch.full((b,), float(cfg.uav.attitude_tau), device=self.device)
        self.gust_std = torch.full((b,), float(cfg.wind.gust_std), device=self.device)
        r = cfg.randomize
        self.gusty = cfg.wind.gust_std > 0 if r.gust_std is None else r.gust_std[1] > 0  # whether gusts are drawn
        self.tgt_pos, self.tgt_vel, self.tgt_acc = z(b, t, 2), z(b, t, 2), z(b, t, 2)
        self.tgt_heading, self.tgt_yaw_rate = z(b, t), z(b, t)
        self.tgt_stopped = torch.zeros(b, t, dtype=torch.bool, device=self.device)  # random_turns: stopped now
        self.tgt_cruise = z(b, t, 2)  # the velocity a stopped target resumes (meaningful while tgt_stopped)
        self.tgt_size = z(b, t, 2)
        self.tgt_model = torch.zeros(b, t, dtype=torch.long, device=self.device)
        self.tgt_class = torch.zeros(b, t, dtype=torch.long, device=self.device)
        self.tgt_id = torch.zeros(b, t, dtype=torch.long, device=self.device)
        self.appearance = z(b, t, 4)  # colour hue, saturation, value, texture phase in [0, 1)
        self.scene_seed = torch.zeros(b, dtype=torch.long, device=self.device)
        self.step_count = torch.zeros(b, dtype=torch.long, device=self.device)
        k_occ = cfg.occluders.num
        self.occ_centre, self.occ_height, self.occ_radius = z(b, k_occ, 2), z(b, k_occ), z(b, k_occ)
        self._next_id = 0

    # ------------------------------------------------------------------ randomness
    def seed(self, seed: int) -> None:
        self.generator.manual_seed(int(seed))

    def _u(self, *shape, lo=0.0, hi=1.0) -> torch.Tensor:
        return lo + (hi - lo) * torch.rand(*shape, generator=self.generator, device=self.device)

    # ------------------------------------------------------------------ reset
    def reset(self, mask: torch.Tensor | None = None) -> None:
        """Re-draw the scenes of the environments where ``mask`` (``[B]`` bool) is true (all if ``None``)."""
        if mask is None:
            mask = torch.ones(self.n, dtype=torch.bool, device=self.device)
        m = mask.nonzero().squeeze(-1)
        k = int(m.numel())
        if k == 0:
            return
        cfg, tc, uc = self.cfg, self.cfg.targets, self.cfg.uav
        t = tc.num
        # targets: the tracked target (index 0) near the origin, the others spread over the view
        spread = 0.5 * uc.init_altitude[1]
        pos = self._u(k, t, 2, lo=-spread, hi=spread)
        pos[:, 0] = 0.0
        heading = self._u(k, t, lo=-torch.pi, hi=torch.pi)
        direction = torch.stack([torch.cos(heading), torch.sin(heading)], -1)
        speed = self._u(k, t, 1, lo=tc.speed[0], hi=tc.speed[1])
        acc_dir = self._u(k, t, lo=-torch.pi, hi=torch.pi)
        acc = torch.stack([torch.cos(acc_dir), torch.sin(acc_dir)], -1) * self._u(k, t, 1, hi=tc.acc_max)
        if tc.motion == "mixed":
            model = (self._u(k, t) * len(MOTION_MODELS)).long().clamp(max=len(MOTION_MODELS) - 1)
        else:
            model = torch.full((k, t), MOTION_MODELS.index(tc.motion), dtype=torch.long, device=self.device)
        vel = torch.where((model == 0).unsqueeze(-1), torch.zeros_like(direction), direction * speed)
        self.tgt_pos[m], self.tgt_vel[m], self.tgt_acc[m] = pos, vel, acc
        self.tgt_heading[m] = heading
        self.tgt_yaw_rate[m] = self._u(k, t, lo=-tc.turn_rate_max, hi=tc.turn_rate_max) * (model == 3)
        self.tgt_model[m] = model
        self.tgt_stopped[m] = False
        self.tgt_cruise[m] = 0.0
        self.tgt_size[m] = torch.stack(
            [self._u(k, t, lo=tc.length[0], hi=tc.length[1]), self._u(k, t, lo=tc.width[0], hi=tc.width[1])], -1
        )
        # class 0 is the tracked target's (index 0); with more classes the others draw from 1 .. num_classes - 1
        u = self._u(k, t)
        if tc.num_classes > 1:
            cls = 1 + (u * (tc.num_classes - 1)).long().clamp(max=tc.num_classes - 2)
        else:
            cls = torch.zeros(k, t, dtype=torch.long, device=self.device)
        cls[:, 0] = 0
        self.tgt_class[m] = cls
        self.tgt_id[m] = torch.arange(t, device=self.device).expand(k, t) + self._next_id
        self._next_id += t
        self.appearance[m] = self._u(k, t, 4)
        self.scene_seed[m] = (self._u(k) * 2**31).long()
        # UAV: at a random altitude, placed so the tracked target appears at a random image offset
        z = self._u(k, lo=uc.init_altitude[0], hi=uc.init_altitude[1])
        cam = cfg.camera
        cx, cy = cam.centre
        off = self._u(k, 2, lo=-uc.init_offset, hi=uc.init_offset)
        uv = torch.stack([cx + off[:, 0] * cam.width / 2, cy + off[:, 1] * cam.height / 2], -1)
        probe = torch.stack([torch.zeros_like(z), torch.zeros_like(z), z], -1)
        self.uav_att[m] = 0.0  # level, nose east (the heading the autopilot then holds), before the back-projection
        rot = self._rot()
        rot = rot if rot.dim() == 2 else rot[m]
        ground = backproject_to_ground(uv, probe, rot, self.K)  # where that pixel meets the ground from (0, 0, z)
        self.uav_pos[m] = torch.stack([pos[:, 0, 0] - ground[:, 0], pos[:, 0, 1] - ground[:, 1], z], -1)
        self.uav_vel[m] = 0.0
        self.step_count[m] = 0
        self.cmd_fifo[m] = 0.0  # hover commands until the first issued one arrives
        if cfg.occluders.num:  # drawn last, so scenes without occluders keep their random stream
            self._reset_occluders(m, pos[:, 0], vel[:, 0], acc[:, 0] * (model[:, 0:1] == 2), heading[:, 0])
        if cfg.randomized:  # only with env.randomize: a config without it keeps its random stream
            self._randomize(m)
        if self.gusty:  # after everything else and only with gusts: still air keeps its random stream
            std = self.gust_std[m].unsqueeze(-1) if cfg.randomize.gust_std is not None else cfg.wind.gust_std
            self.wind_gust[m] = std * torch.randn(k, 2, generator=self.generator, device=self.device)

    def _randomize(self, m: torch.Tensor) -> None:
        """Draw the environments ``m``'s ``attitude_tau``, ``wind_mean`` and ``gust_std`` (``env.randomize``'s set
        ranges, in this order; module docstring)."""
        r, k = self.cfg.randomize, int(m.numel())
        if r.attitude_tau is not None:
            self.attitude_tau[m] = self._u(k, lo=r.attitude_tau[0], hi=r.attitude_tau[1])
        if r.wind_speed is not None:
            speed = self._u(k, lo=r.wind_speed[0], hi=r.wind_speed[1])
            heading = self._u(k, lo=0.0, hi=2 * math.pi)
            self.wind_mean[m] = speed.unsqueeze(-1) * torch.stack([torch.cos(heading), torch.sin(heading)], -1)
        if r.gust_std is not None:
            self.gust_std[m] = self._u(k, lo=r.gust_std[0], hi=r.gust_std[1])

    def _reset_occluders(self, m, p0, v0, a0, heading) -> None:
        """Occluder discs for the environments ``m`` around the tracked target (``OccluderConfig``)."""
        oc, k, n = self.cfg.occluders, self.cfg.occluders.num, int(m.numel())
        radius = self._u(n, k, lo=oc.radius[0], hi=oc.radius[1])
        height = self._u(n, k, lo=oc.height[0], hi=oc.height[1])
        if oc.placement == "path":
            t = self._u(n, k, 1, lo=oc.path_time[0], hi=oc.path_time[1])
            along = p0.unsqueeze(1) + v0.unsqueeze(1) * t + 0.5 * a0.unsqueeze(1) * t**2
            speed = v0.norm(dim=-1, keepdim=True)
            direction = torch.where(speed > 1e-6, v0 / speed.clamp(min=1e-6),
                                    torch.stack([torch.cos(heading), torch.sin(heading)], -1))
            normal = torch.stack([-direction[:, 1], direction[:, 0]], -1).unsqueeze(1)
            side = self._u(n, k, 1, lo=-oc.lateral, hi=oc.lateral) * radius.unsqueeze(-1)
            centre = along + normal * side
        else:
            centre = p0.unsqueeze(1) + self._u(n, k, 2, lo=-oc.spread, hi=oc.spread)
        if oc.clear_at_reset:
            centre = self._clear_target(centre, height, radius, p0, direction=v0, m=m)
        self.occ_centre[m], self.occ_height[m], self.occ_radius[m] = centre, height, radius

    def _clear_target(self, centre, height, radius, p0, direction, m):
        """Push discs away from the tracked target until no shadow touches its footprint at reset.

        The shadow of a disc ``(O, h, r)`` seen from ``C`` is the disc ``S = k O + (1 - k) C_xy``, ``k r`` with
        ``k = z / (z - h)`` (``tracking_rl.geometry.shadow``), so ``|p - S| >= k |p - O| - (k - 1) |C_xy - p|``;
        with the target's footprint within ``rho`` (its half-diagonal) of ``p``, it is clear when
        ``|p - O| >= r + (rho + (k - 1) |C_xy - p|) / k``.
        """
        cam = self.uav_pos[m]
        k = cam[:, 2:3] / (cam[:, 2:3] - height)
        rho = 0.5 * self.tgt_size[m, 0].norm(dim=-1, keepdim=True)
        offset = (cam[:, :2] - p0).norm(dim=-1, keepdim=True)
        need = radius + (rho + (k - 1) * offset) / k + 1e-3
        rel = centre - p0.unsqueeze(1)
        dist = rel.norm(dim=-1)
        fallback = torch.where(direction.norm(dim=-1, keepdim=True) > 1e-6, direction, torch.ones_like(direction))
        fallback = fallback / fallback.norm(dim=-1, keepdim=True)
        unit = torch.where((dist > 1e-6).unsqueeze(-1), rel / dist.clamp(min=1e-6).unsqueeze(-1), fallback.unsqueeze(1))
        return torch.where((dist < need).unsqueeze(-1), p0.unsqueeze(1) + unit * need.unsqueeze(-1), centre)

    # ------------------------------------------------------------------ step
    @property
    def wind(self) -> torch.Tensor:
        """The horizontal wind ``[B, 2]`` (m/s, east, north) at the UAVs: the mean (``env.wind.mean``, or the
        episode's draw) plus the gust."""
        return self.wind_mean + self.wind_gust

    def step(self, v_cmd: torch.Tensor) -> torch.Tensor:
        """Advance every environment by ``dt`` under the velocity command ``v_cmd`` ``[B, 3]`` (m/s) issued now.

        The command applied is the one issued ``action_latency`` steps ago (a zero command in the first steps
        after a reset); it is returned. The gust advances first, and the step applies
        the new wind (``wind``).
        """
        cfg, uc, tc, wc, r = self.cfg, self.cfg.uav, self.cfg.targets, self.cfg.wind, self.cfg.randomize
        if uc.action_latency > 0:
            fifo = torch.cat([self.cmd_fifo, v_cmd.unsqueeze(1)], dim=1)
            v_cmd, self.cmd_fifo = fifo[:, 0].clone(), fifo[:, 1:].clone()
        if self.gusty:
            xi = torch.randn(self.wind_gust.shape, generator=self.generator, device=self.device)
            std = self.gust_std.unsqueeze(-1) if r.gust_std is not None else wc.gust_std
            self.wind_gust = wind_gust_step(self.wind_gust, cfg.dt, std, wc.gust_tau, xi)
        windy = self.gusty or r.wind_speed is not None or any(float(x) != 0.0 for x in wc.mean)
        if uc.model == "quadrotor":
            self.uav_vel, self.uav_att, _ = quadrotor_step(
                self.uav_vel, self.uav_att, v_cmd, self.wind, torch.zeros_like(self.uav_att[:, 2]), cfg.dt,
                vel_gain=uc.vel_gain, drag=uc.drag,
                attitude_tau=self.attitude_tau if r.attitude_tau is not None else uc.attitude_tau,
                tilt_max=math.radians(uc.tilt_max_deg), thrust_max=uc.thrust_max_g * GRAVITY,
                yaw_rate_max=uc.yaw_rate_max, a_max_xy=uc.a_max_xy, a_max_z=uc.a_max_z,
            )
        else:
            target = wind_velocity_target(v_cmd, self.wind, uc.tau, uc.drag) if windy else v_cmd
            self.uav_vel = uav_velocity_update(self.uav_vel, target, cfg.dt, uc.tau, uc.a_max_xy, uc.a_max_z)
        pos = point_mass_step(self.uav_pos, self.uav_vel, cfg.dt)
        # the altitude range is a hard floor and ceiling: the UAV stops there
        hit = (pos[:, 2] < uc.z_min) | (pos[:, 2] > uc.z_max)
        pos[:, 2] = pos[:, 2].clamp(uc.z_min, uc.z_max)
        self.uav_vel[:, 2] = torch.where(hit, torch.zeros_like(self.uav_vel[:, 2]), self.uav_vel[:, 2])
        self.uav_pos = pos
        if tc.turn_prob > 0:
            redraw = (self._u(*self.tgt_yaw_rate.shape) < tc.turn_prob) & (self.tgt_model == 3)
            rate = self._u(*self.tgt_yaw_rate.shape, lo=-tc.turn_rate_max, hi=tc.turn_rate_max)
            self.tgt_yaw_rate = torch.where(redraw, rate, self.tgt_yaw_rate)
        if tc.stop_prob > 0:  # after the turns' draws, and only with stops: the random stream is kept otherwise
            u = self._u(*self.tgt_stopped.shape)
            stop = ~self.tgt_stopped & (self.tgt_model == 3) & (u < tc.stop_prob)
            go = self.tgt_stopped & (u < cfg.dt / tc.stop_mean_s)
            self.tgt_cruise = torch.where(stop.unsqueeze(-1), self.tgt_vel, self.tgt_cruise)
            self.tgt_stopped = (self.tgt_stopped & ~go) | stop
            halt = self.tgt_stopped.unsqueeze(-1)
            self.tgt_vel = torch.where(go.unsqueeze(-1), self.tgt_cruise, self.tgt_vel)
            self.tgt_vel = torch.where(halt, torch.zeros_like(self.tgt_vel), self.tgt_vel)
            self.tgt_acc = torch.where(halt, torch.zeros_like(self.tgt_acc), self.tgt_acc)
        self.tgt_pos, self.tgt_vel, self.tgt_acc = target_step(
            self.tgt_pos, self.tgt_vel, self.tgt_acc, self.tgt_yaw_rate, self.tgt_model, cfg.dt, tc.speed_max, tc.arena_half
        )
        speed = self.tgt_vel.norm(dim=-1)
        heading = torch.atan2(self.tgt_vel[..., 1], self.tgt_vel[..., 0])
        self.tgt_heading = torch.where(speed > 1e-3, heading, self.tgt_heading)
        self.step_count += 1
        return v_cmd

    # ------------------------------------------------------------------ observation
    def _rot(self) -> torch.Tensor:
        """The current ``R_WC`` as the projections take it: ``[3, 3]`` for a gimbal (one matrix, the arithmetic of a
        fixed camera), ``[B, 3, 3]`` for a body-fixed camera (``geometry.camera.camera_rotation``)."""
        return camera_rotation(self.cfg.camera.mount, self.R, self.uav_att)

    def camera_rotation(self) -> torch.Tensor:
        """The current camera rotation ``R_WC`` of every environment, ``[B, 3, 3]`` (camera axes in the world frame;
        the same matrix for all with a gimbal, ``R_WB(uav_att) @ R_BC`` with a body-fixed camera)."""
        return self._rot().expand(self.n, 3, 3)

    def project_targets(self):
        """Ground-truth image boxes of all targets.

        Returns ``boxes`` (clipped to the image, ``[B, T, 4]`` xyxy pixels), ``centre`` (unclipped box centre,
        ``[B, T, 2]``), ``inside`` (fraction of the box inside the image, ``[B, T]``), ``corners``
        (``[B, T, 4, 2]`` projected footprint corners) and ``depth`` (``[B, T]`` camera depth of the centre).
        """
        cam = self.cfg.camera
        corners_w = footprint_corners(self.tgt_pos, self.tgt_size, self.tgt_heading)  # [B, T, 4, 3]
        b, t = corners_w.shape[:2]
        uv, depth = project(corners_w.reshape(b, t * 4, 3), self.uav_pos, self._rot(), self.K)
        uv, depth = uv.reshape(b, t, 4, 2), depth.reshape(b, t, 4)
        boxes, clipped, inside = project_boxes(uv, depth > 0, cam.width, cam.height)
        centre = 0.5 * (boxes[..., :2] + boxes[..., 2:])
        return clipped, centre, inside, uv, depth.mean(-1)

    def occluded_fraction(self) -> torch.Tensor:
        """Fraction ``[B, T]`` of each target's in-view footprint whose line of sight crosses an occluder disc.

        Sampled on a ``_SAMPLES`` grid of cell centres over the footprint: among the samples that project inside
        the image (all of them, when none does), the share hidden by any disc (``geometry.shadow.is_occluded``).
        Zeros without occluders.
        """
        b, t = self.tgt_pos.shape[:2]
        if self.cfg.occluders.num == 0:
            return torch.zeros(b, t, device=self.device)
        nl, nw = _SAMPLES
        gl = (torch.arange(nl, device=self.device) + 0.5) / nl - 0.5
        gw = (torch.arange(nw, device=self.device) + 0.5) / nw - 0.5
        lx = (gl[:, None] * self.tgt_size[..., 0, None, None]).expand(b, t, nl, nw).reshape(b, t, -1)
        ly = (gw[None, :] * self.tgt_size[..., 1, None, None]).expand(b, t, nl, nw).reshape(b, t, -1)
        c, s = torch.cos(self.tgt_heading).unsqueeze(-1), torch.sin(self.tgt_heading).unsqueeze(-1)
        pts = self.tgt_pos.unsqueeze(-2) + torch.stack([c * lx - s * ly, s * lx + c * ly], -1)  # [B, T, G, 2]
        cam = self.cfg.camera
        uv, depth = project(torch.cat([pts, torch.zeros_like(pts[..., :1])], -1).reshape(b, -1, 3), self.uav_pos, self._rot(),
                            self.K)
        uv, depth = uv.reshape(b, t, -1, 2), depth.reshape(b, t, -1)
        in_image = (depth > 0) & (uv[..., 0] >= 0) & (uv[..., 0] < cam.width) & (uv[..., 1] >= 0) & (uv[..., 1] < cam.height)
        hidden = is_occluded(pts, self.uav_pos[:, None, None, :], self.occ_centre[:, None, None],
                             self.occ_height[:, None, None], self.occ_radius[:, None, None])
        weight = torch.where(in_image.any(-1, keepdim=True), in_image, torch.ones_like(in_image)).float()
        return (hidden.float() * weight).sum(-1) / weight.sum(-1)

    # ------------------------------------------------------------------ checkpoints
    _STATE = (
        "uav_pos", "uav_vel", "tgt_pos", "tgt_vel", "tgt_acc", "tgt_heading", "tgt_yaw_rate", "tgt_size",
        "tgt_model", "tgt_class", "tgt_id", "appearance", "scene_seed", "step_count", "occ_centre", "occ_height",
        "occ_radius", "uav_att", "cmd_fifo", "wind_gust", "tgt_stopped", "tgt_cruise",
    )
    #: keys a checkpoint from before occluders (occ_*), before the quadrotor, wind and latency, or before target
    #: stops may lack; they load as zeros (an empty scene's discs, a level attitude, still air, an empty FIFO,
    #: every target moving)
    _OPTIONAL = ("occ_centre", "occ_height", "occ_radius", "uav_att", "cmd_fifo", "wind_gust", "tgt_stopped",
                 "tgt_cruise")

    #: the per-environment parameters (``env.randomize``); a checkpoint without them keeps the config's values
    _PARAMS = ("attitude_tau", "wind_mean", "gust_std")

    def state_dict(self) -> dict:
        state = {k: getattr(self, k).clone() for k in self._STATE + self._PARAMS}
        state["generator"] = self.generator.get_state()
        state["next_id"] = self._next_id
        return state

    def load_state_dict(self, state: dict) -> None:
        for k in self._STATE:
            if k in state or k not in self._OPTIONAL:
                getattr(self, k).copy_(state[k])
            else:  # an older checkpoint: no discs, a level airframe, still air, nothing in the FIFO, no stops
                getattr(self, k).zero_()
        for k in (k for k in self._PARAMS if k in state):
            getattr(self, k).copy_(state[k])
        self.generator.set_state(state["generator"])
        self._next_id = int(state["next_id"])
