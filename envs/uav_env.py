"""``UAVTrackingEnv``: the batched world as a TorchRL environment.

Output keys (batch ``[num_envs]``; ``T`` targets):

* ``("uav", "position")`` ``[3]`` m, ``("uav", "velocity")`` ``[3]`` m/s (ground velocity), ``("uav", "command")``
  ``[3]`` the velocity command the step applied (zero after a reset; with ``env.uav.action_latency = k`` the
  action issued ``k`` steps earlier, zero in an episode's first ``k`` steps), ``("uav", "attitude")`` ``[3]``
  roll, pitch, yaw in radians (``World.uav_att``, frames in ``envs.dynamics``; zeros for the point mass),
  ``("uav", "wind")`` ``[2]`` m/s the horizontal wind (east, north) the step applied (``World.wind``; after a
  reset the initial one)
* ``("targets", "position" | "velocity" | "acceleration")`` ``[T, 2]``, ``("targets", "heading")`` ``[T]``,
  ``("targets", "size")`` ``[T, 2]`` (length, width in m), ``("targets", "class" | "id")`` ``[T]``,
  ``("targets", "appearance")`` ``[T, 4]`` (hue, saturation, value, texture phase in [0, 1))
* ``("scene", "seed")`` ``[]``: the seed of the scene's background texture
* ``("occluders", "centre")`` ``[K, 2]``, ``("occluders", "height" | "radius")`` ``[K]``: the horizontal discs
  (``K = env.occluders.num``, possibly 0), fixed over an episode
* ``("truth", "boxes")`` ``[T, 4]`` xyxy pixels clipped to the image, ``("truth", "centre")`` ``[T, 2]``
  (unclipped), ``("truth", "in_view")`` ``[T]`` fraction of the box inside the image, ``("truth", "occluded")``
  ``[T]`` fraction of the in-view footprint hidden by occluders (``World.occluded_fraction``),
  ``("truth", "visible")`` ``[T]`` = ``in_view * (1 - occluded)``, ``("truth", "depth")`` ``[T]``
* ``step_count`` ``[1]``; ``reward`` ``[1]`` (zero here: the task's reward transform writes it);
  ``done`` / ``terminated`` / ``truncated`` ``[1]`` (truncated after ``max_steps``).

Action: ``action`` ``[3]``, the velocity command ``(v_x, v_y, v_z)`` in m/s within
``[-v_max_xy, v_max_xy]^2 x [-v_max_z, v_max_z]``. A NaN or out-of-range action raises ``ValueError``:
the policy's output is never silently clamped.
"""
from __future__ import annotations

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from envs.config import SimConfig, sim_config
from envs.world import World


class UAVTrackingEnv(EnvBase):
    batch_locked = True

    def __init__(self, cfg: SimConfig | dict | None = None, seed: int | None = None, **overrides):
        if cfg is None or isinstance(cfg, dict):
            cfg = dict(cfg or {})
            cfg.update(overrides)
        elif overrides:
            raise TypeError("pass either a SimConfig or keyword overrides, not both")
        cfg = sim_config(cfg)
        super().__init__(batch_size=torch.Size([cfg.num_envs]), device=cfg.device)
        self.cfg = cfg
        self.world = World(cfg)
        self.camera = cfg.camera
        self._make_specs()
        if seed is not None:
            self.set_seed(seed)

    # ------------------------------------------------------------------ what the chain and the loop may use
    @property
    def generator(self) -> torch.Generator:
        """The simulator's random generator (seeded by ``set_seed``). The chain's transforms draw from it too
        (``ChainTransform.generator``), so one seed drives the whole stack."""
        return self.world.generator

    @property
    def rotation(self) -> torch.Tensor:
        """The current camera rotation ``R_WC`` ``[num_envs, 3, 3]`` the simulator projects with
        (``World.camera_rotation``: the mounting ``camera.rotation()`` for a gimbal, turned by the attitude for a
        body-fixed camera)."""
        return self.world.camera_rotation()

    @property
    def mount_rotation(self) -> torch.Tensor:
        """The camera's mounting rotation ``R_BC`` ``[3, 3]`` (``camera.rotation()``), constant over a run: ``R_WC``
        itself for a gimbal."""
        return self.world.R

    @property
    def intrinsics(self) -> torch.Tensor:
        """The camera's intrinsic matrix the simulator projects with (``camera.intrinsics()``)."""
        return self.world.K

    def sim_state(self) -> dict:
        """The simulator's full state (UAV, targets, occluders, step counters, generator) for a checkpoint."""
        return self.world.state_dict()

    def load_sim_state(self, state: dict) -> None:
        """Restore a :meth:`sim_state` (a resumed run continues the same episodes and random draws)."""
        self.world.load_state_dict(state)

    # ------------------------------------------------------------------ specs
    @property
    def action_bounds(self) -> tuple[float, float, float]:
        """The velocity command's limits per axis in m/s, ``(v_max_xy, v_max_xy, v_max_z)``: the action spec's."""
        return tuple(float(v) for v in self.action_spec.space.high.reshape(-1, 3)[0])

    def _make_specs(self) -> None:
        b, t, dev = self.batch_size, self.cfg.targets.num, self.device
        k = self.cfg.occluders.num
        uc, cam = self.cfg.uav, self.cfg.camera
        f = lambda *s: Unbounded(shape=(*b, *s), device=dev)  # noqa: E731
        lim = torch.tensor([uc.v_max_xy, uc.v_max_xy, uc.v_max_z], device=dev).expand(*b, 3)
        self.action_spec = Bounded(low=-lim, high=lim, shape=(*b, 3), device=dev)
        self.observation_spec = Composite(
            uav=Composite(position=f(3), velocity=f(3), command=f(3), attitude=f(3), wind=f(2), shape=b),
            targets=Composite(
                position=f(t, 2), velocity=f(t, 2), acceleration=f(t, 2), heading=f(t), size=f(t, 2),
                **{"class": Categorical(self.cfg.targets.num_classes, shape=(*b, t), device=dev)},
                id=Unbounded(shape=(*b, t), dtype=torch.long, device=dev),
                appearance=Bounded(0.0, 1.0, shape=(*b, t, 4), device=dev),
                shape=b,
            ),
            scene=Composite(seed=Unbounded(shape=b, dtype=torch.long, device=dev), shape=b),
            occluders=Composite(centre=f(k, 2), height=f(k), radius=f(k), shape=b),
            truth=Composite(
                boxes=Bounded(
                    torch.zeros(*b, t, 4, device=dev),
                    torch.tensor([cam.width, cam.height] * 2, dtype=torch.float32, device=dev).expand(*b, t, 4),
                    shape=(*b, t, 4), device=dev,
                ),
                centre=f(t, 2),
                in_view=Bounded(0.0, 1.0, shape=(*b, t), device=dev),
                occluded=Bounded(0.0, 1.0, shape=(*b, t), device=dev),
                visible=Bounded(0.0, 1.0, shape=(*b, t), device=dev),
                depth=f(t),
                shape=b,
            ),
            step_count=Bounded(0, self.cfg.max_steps, shape=(*b, 1), dtype=torch.long, device=dev),
            shape=b,
        )
        self.reward_spec = Unbounded(shape=(*b, 1), device=dev)
        done = Categorical(2, shape=(*b, 1), dtype=torch.bool, device=dev)
        self.done_spec = Composite(done=done, terminated=done.clone(), truncated=done.clone(), shape=b)

    # ------------------------------------------------------------------ EnvBase API
    def _set_seed(self, seed: int | None) -> None:
        self.world.seed(0 if seed is None else seed)

    def _observe(self, command: torch.Tensor | None = None) -> TensorDict:
        w = self.world
        boxes, centre, inside, _, depth = w.project_targets()
        occluded = w.occluded_fraction()
        b = self.batch_size
        return TensorDict(
            {
                "uav": {
                    "position": w.uav_pos.clone(),
                    "velocity": w.uav_vel.clone(),
                    "command": torch.zeros_like(w.uav_vel) if command is None else command,
                    "attitude": w.uav_att.clone(),
                    "wind": w.wind.clone(),
                },
                "targets": {
                    "position": w.tgt_pos.clone(), "velocity": w.tgt_vel.clone(), "acceleration": w.tgt_acc.clone(),
                    "heading": w.tgt_heading.clone(), "size": w.tgt_size.clone(), "class": w.tgt_class.clone(),
                    "id": w.tgt_id.clone(), "appearance": w.appearance.clone(),
                },
                "scene": {"seed": w.scene_seed.clone()},
                "occluders": {"centre": w.occ_centre.clone(), "height": w.occ_height.clone(), "radius": w.occ_radius.clone()},
                "truth": {"boxes": boxes, "centre": centre, "in_view": inside, "occluded": occluded,
                          "visible": inside * (1.0 - occluded), "depth": depth},
                "step_count": w.step_count.unsqueeze(-1).clone(),
            },
            batch_size=b,
            device=self.device,
        )

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        mask = None
        if tensordict is not None and "_reset" in tensordict.keys():
            mask = tensordict.get("_reset").reshape(self.batch_size)
        self.world.reset(mask)
        out = self._observe()
        zeros = torch.zeros(*self.batch_size, 1, dtype=torch.bool, device=self.device)
        out.update({"done": zeros, "terminated": zeros.clone(), "truncated": zeros.clone()})
        return out

    def check_action(self, action: torch.Tensor) -> None:
        """Raise ``ValueError`` naming the problem when an action is NaN/inf or outside the action bounds."""
        if not torch.isfinite(action).all():
            bad = (~torch.isfinite(action)).any(-1).nonzero().flatten()[:5].tolist()
            raise ValueError(f"action: expected finite velocity commands, got NaN/inf in environments {bad}")
        spec = self.action_spec
        tol = 1e-5
        out = (action < spec.space.low - tol) | (action > spec.space.high + tol)
        if out.any():
            idx = out.any(-1).nonzero().flatten()[:5].tolist()
            raise ValueError(
                f"action: expected velocity commands within [{spec.space.low[0].tolist()}, "
                f"{spec.space.high[0].tolist()}] m/s, got {action[idx].tolist()} in environments {idx}"
            )

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        action = tensordict.get("action")
        self.check_action(action)
        action = action.to(torch.float32)
        applied = self.world.step(action)
        out = self._observe(command=applied.clone())
        truncated = (self.world.step_count >= self.cfg.max_steps).unsqueeze(-1)
        terminated = torch.zeros_like(truncated)
        out.update(
            {
                "reward": torch.zeros(*self.batch_size, 1, device=self.device),
                "done": truncated | terminated,
                "terminated": terminated,
                "truncated": truncated,
            }
        )
        return out
