"""Batched constant-velocity Kalman filter for bounding boxes (SORT / ByteTrack style), pure torch.

State (``n = 8``), one row per track::

    [cx, cy, w, h, vcx, vcy, vw, vh]        (index: CX, CY, W, H, VCX, VCY, VW, VH)

centre, width and height in pixels, and their velocities in pixels per frame. This is the ``xywh`` variant
(as BoT-SORT uses) rather than ByteTrack's ``[cx, cy, a, h]`` (aspect ratio): every component is in pixels,
so the noise of an ``x``-like component scales with the box width and that of a ``y``-like component with
its height, and a UAV view's wide or tall boxes are not penalised through a squashed aspect ratio.

Noise (ByteTrack's weights; ``s = [w, h, w, h]`` of the current state, ``wp = 1/20``, ``wv = 1/160``):

* initial covariance: ``diag([2 wp s, 10 wv s])^2`` around ``[z, 0]``;
* process noise ``Q = diag([wp s, wv s])^2`` (per frame, ``s`` from the state before the prediction);
* measurement noise ``R = diag(wp s)^2``.

Equations: ``x' = F x``, ``P' = F P F^T + Q`` with ``F = [[I, dt I], [0, I]]``; update with the measurement
``z = [cx, cy, w, h]`` (``H = [I 0]``): ``S = P_zz + R``, ``K = P H^T S^-1``, ``x += K (z - H x)``,
``P -= K S K^T`` (then symmetrised).

Every method takes a batch ``mean [T, 8]``, ``cov [T, 8, 8]`` and works on all rows at once (the tracker
indexes the subset to update); no Python loop over tracks.
"""

from __future__ import annotations

import torch

from tracking_rl.tracking.boxes import cxcywh_to_xyxy

CX, CY, W, H, VCX, VCY, VW, VH = range(8)
STATE_DIM = 8
MEASUREMENT_DIM = 4
STD_WEIGHT_POSITION = 1.0 / 20
STD_WEIGHT_VELOCITY = 1.0 / 160


class KalmanBoxMotion:
    """Constant-velocity box motion model; see the module docstring for the state and the noise."""

    def __init__(self, std_weight_position: float = STD_WEIGHT_POSITION,
                 std_weight_velocity: float = STD_WEIGHT_VELOCITY, dt: float = 1.0):
        for name, value in (("std_weight_position", std_weight_position),
                            ("std_weight_velocity", std_weight_velocity), ("dt", dt)):
            if not (float(value) > 0):
                raise ValueError(f"KalmanBoxMotion.{name}: expected a number > 0, got {value!r}")
        self.std_weight_position = float(std_weight_position)
        self.std_weight_velocity = float(std_weight_velocity)
        self.dt = float(dt)

    # ------------------------------------------------------------------------------------------
    @staticmethod
    def _size_scale(wh: torch.Tensor) -> torch.Tensor:
        """``[T, 2]`` (w, h) -> ``[T, 4]`` (w, h, w, h), absolute values (noise is a scale)."""
        wh = wh.abs()
        return torch.cat([wh, wh], dim=-1)

    def _transition(self, like: torch.Tensor) -> torch.Tensor:
        f = torch.eye(STATE_DIM, dtype=like.dtype, device=like.device)
        f[:MEASUREMENT_DIM, MEASUREMENT_DIM:] = self.dt * torch.eye(MEASUREMENT_DIM, dtype=like.dtype,
                                                                     device=like.device)
        return f

    def initiate(self, measurement: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Measurements ``cxcywh [T, 4]`` -> ``mean [T, 8]`` (zero velocity), ``cov [T, 8, 8]``."""
        s = self._size_scale(measurement[:, 2:4])
        mean = torch.cat([measurement, torch.zeros_like(measurement)], dim=-1)
        std = torch.cat([2 * self.std_weight_position * s, 10 * self.std_weight_velocity * s], dim=-1)
        return mean, torch.diag_embed(std.square())

    def predict(self, mean: torch.Tensor, cov: torch.Tensor,
                freeze_size: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        """One step ahead for every row. ``freeze_size`` (bool ``[T]``): rows whose size velocities
        ``vw, vh`` are zeroed first (ByteTrack does this for lost tracks, so a coasting box does not
        shrink to nothing)."""
        if freeze_size is not None:
            keep = (~freeze_size).to(mean.dtype)[:, None]
            mean = torch.cat([mean[:, :VW], mean[:, VW:] * keep], dim=-1)
        s = self._size_scale(mean[:, W:H + 1])
        q = torch.diag_embed(torch.cat([self.std_weight_position * s, self.std_weight_velocity * s],
                                       dim=-1).square())
        f = self._transition(mean)
        mean = mean @ f.T
        cov = f @ cov @ f.T + q
        return mean, cov

    def project(self, mean: torch.Tensor, cov: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Predicted measurement ``[T, 4]`` and its covariance ``S = H P H^T + R`` ``[T, 4, 4]``."""
        r = torch.diag_embed((self.std_weight_position * self._size_scale(mean[:, W:H + 1])).square())
        return mean[:, :MEASUREMENT_DIM], cov[:, :MEASUREMENT_DIM, :MEASUREMENT_DIM] + r

    def update(self, mean: torch.Tensor, cov: torch.Tensor,
               measurement: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Correct every row with its measurement ``cxcywh [T, 4]`` (pass the matched subset)."""
        if mean.shape[0] == 0:
            return mean, cov
        z_pred, s = self.project(mean, cov)
        pht = cov[:, :, :MEASUREMENT_DIM]                                  # P H^T [T, 8, 4]
        gain = torch.linalg.solve(s, pht.transpose(1, 2)).transpose(1, 2)  # K = P H^T S^-1 (S symmetric)
        mean = mean + (gain @ (measurement - z_pred)[:, :, None])[:, :, 0]
        cov = cov - gain @ s @ gain.transpose(1, 2)
        return mean, (cov + cov.transpose(1, 2)) / 2

    # ------------------------------------------------------------------------------------------
    @staticmethod
    def boxes_xyxy(mean: torch.Tensor) -> torch.Tensor:
        """The state's box ``[T, 4]`` as ``x1, y1, x2, y2``."""
        return cxcywh_to_xyxy(mean[:, :MEASUREMENT_DIM])

    @staticmethod
    def uncertainty(mean: torch.Tensor, cov: torch.Tensor) -> torch.Tensor:
        """Position uncertainty per track ``[T]``: ``sqrt(P_cx,cx + P_cy,cy) / sqrt(w h)``.

        The standard deviation of the centre (root of the trace of the position block) in units of the
        box size, so it is scale free; it grows while a track coasts and shrinks with each update.
        (Only the normaliser is kept away from zero, for degenerate boxes.)
        """
        trace = cov[:, CX, CX] + cov[:, CY, CY]
        size = (mean[:, W].abs() * mean[:, H].abs()).sqrt().clamp_min(1e-6)
        return trace.sqrt() / size
