"""Batched constant-velocity Kalman filter for bounding boxes (SORT / ByteTrack style).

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

(``|w|``, ``|h|`` are floored at :data:`MIN_NOISE_SIZE` px inside ``s`` only, so a zero-size box still has
a positive-definite covariance.)

Equations: ``x' = F x``, ``P' = F P F^T + Q`` with ``F = [[I, dt I], [0, I]]``; update with the measurement
``z = [cx, cy, w, h]`` (``H = [I 0]``): ``S = P_zz + R``, ``K = P H^T S^-1``, ``x += K (z - H x)``,
``P -= K S K^T`` (then symmetrised).

Every method takes a batch ``mean [T, 8]``, ``cov [T, 8, 8]`` (numpy float64) and works on all rows at once
(the tracker indexes the subset to update); no Python loop over tracks. The arithmetic is numpy float64, the
form :class:`~tracking_rl.tracking.tracker.Tracker` works in: at a few to a few hundred tracks a numpy op
costs ~1 us where a CPU torch op costs ~5-10 us.
"""

from __future__ import annotations

import numpy as np

from tracking_rl.tracking.boxes import cxcywh_to_xyxy

CX, CY, W, H, VCX, VCY, VW, VH = range(8)
STATE_DIM = 8
MEASUREMENT_DIM = 4
STD_WEIGHT_POSITION = 1.0 / 20
STD_WEIGHT_VELOCITY = 1.0 / 160
#: smallest box side (px) the noise model uses: keeps S = P_zz + R invertible for degenerate boxes
MIN_NOISE_SIZE = 1e-3
_EYE8, _EYE4 = np.eye(STATE_DIM), np.eye(MEASUREMENT_DIM)
_DIAG4 = np.arange(MEASUREMENT_DIM)
_OFF_I, _OFF_J = np.nonzero(~np.eye(MEASUREMENT_DIM, dtype=bool))     # off-diagonal of a 4 x 4 matrix
_SIZE_OF_STATE = np.array([W, H, W, H, W, H, W, H])                    # the size that scales each component
_SIZE_OF_MEASUREMENT = _SIZE_OF_STATE[:MEASUREMENT_DIM]
_KEEP_SIZE_FIXED = np.array([1.0] * VW + [0.0, 0.0])                   # zeroes vw, vh


class KalmanBoxMotion:
    """Constant-velocity box motion model; see the module docstring for the state and the noise (the
    weights and ``dt`` are fixed at construction)."""

    def __init__(self, std_weight_position: float = STD_WEIGHT_POSITION,
                 std_weight_velocity: float = STD_WEIGHT_VELOCITY, dt: float = 1.0):
        for name, value in (("std_weight_position", std_weight_position),
                            ("std_weight_velocity", std_weight_velocity), ("dt", dt)):
            if not (float(value) > 0):
                raise ValueError(f"KalmanBoxMotion.{name}: expected a number > 0, got {value!r}")
        self.std_weight_position = float(std_weight_position)
        self.std_weight_velocity = float(std_weight_velocity)
        self.dt = float(dt)
        self._f = np.eye(STATE_DIM)                                          # F = [[I, dt I], [0, I]]
        self._f[:MEASUREMENT_DIM, MEASUREMENT_DIM:] = self.dt * np.eye(MEASUREMENT_DIM)
        self._ft = self._f.T.copy()
        # per-component standard-deviation weights (x-like components scale with w, y-like with h)
        self._initial_weights = self._weights(2, 10)
        self._process_weights = self._weights(1, 1)

    def _noise_std(self, mean: np.ndarray, columns: np.ndarray, weights: np.ndarray) -> np.ndarray:
        """``weights * max(|s|, MIN_NOISE_SIZE)`` with ``s = mean[:, columns]`` (``w`` or ``h`` per column)."""
        return weights * np.maximum(np.abs(mean[:, columns]), MIN_NOISE_SIZE)

    def _weights(self, position: float, velocity: float) -> np.ndarray:
        return np.array([position * self.std_weight_position] * MEASUREMENT_DIM
                        + [velocity * self.std_weight_velocity] * MEASUREMENT_DIM)

    def initiate(self, measurement: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Measurements ``cxcywh [T, 4]`` -> ``mean [T, 8]`` (zero velocity), ``cov [T, 8, 8]``."""
        mean = np.concatenate([measurement, np.zeros_like(measurement)], axis=-1)
        std = self._noise_std(measurement, _SIZE_OF_STATE, self._initial_weights)
        return mean, (std * std)[:, :, None] * _EYE8

    def predict(self, mean: np.ndarray, cov: np.ndarray,
                freeze_size: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """One step ahead for every row (new arrays). ``freeze_size`` (bool ``[T]``): rows whose size
        velocities ``vw, vh`` are zeroed first (ByteTrack does this for lost tracks, so a coasting box does
        not shrink to nothing)."""
        if freeze_size is not None:
            mean = np.where(freeze_size[:, None], mean * _KEEP_SIZE_FIXED, mean)
        q = self._noise_std(mean, _SIZE_OF_STATE, self._process_weights)
        return mean @ self._ft, self._f @ cov @ self._ft + (q * q)[:, :, None] * _EYE8

    def project(self, mean: np.ndarray, cov: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Predicted measurement ``[T, 4]`` and its covariance ``S = H P H^T + R`` ``[T, 4, 4]``."""
        r = self._noise_std(mean, _SIZE_OF_MEASUREMENT, self.std_weight_position)
        return mean[:, :MEASUREMENT_DIM], cov[:, :MEASUREMENT_DIM, :MEASUREMENT_DIM] + (r * r)[:, :, None] * _EYE4

    def update(self, mean: np.ndarray, cov: np.ndarray,
               measurement: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Correct every row with its measurement ``cxcywh [T, 4]`` (pass the matched subset); new arrays."""
        if mean.shape[0] == 0:
            return mean, cov
        z_pred, s = self.project(mean, cov)
        pht = cov[:, :, :MEASUREMENT_DIM]                                         # P H^T [T, 8, 4]
        if s[:, _OFF_I, _OFF_J].any():
            gain = np.linalg.solve(s, pht.transpose(0, 2, 1)).transpose(0, 2, 1)  # K = P H^T S^-1 (S symmetric)
        else:  # the usual case: the model never couples two measured components, so S is diagonal
            gain = pht / s[:, None, _DIAG4, _DIAG4]
        mean = mean + (gain @ (measurement - z_pred)[:, :, None])[:, :, 0]
        cov = cov - gain @ pht.transpose(0, 2, 1)                                 # K S K^T = K H P
        return mean, (cov + cov.transpose(0, 2, 1)) / 2

    @staticmethod
    def boxes_xyxy(mean: np.ndarray) -> np.ndarray:
        """The state's box ``[T, 4]`` as ``x1, y1, x2, y2``."""
        return cxcywh_to_xyxy(mean[:, :MEASUREMENT_DIM])

    @staticmethod
    def uncertainty(mean: np.ndarray, cov: np.ndarray) -> np.ndarray:
        """Position uncertainty per track ``[T]``: ``sqrt(P_cx,cx + P_cy,cy) / sqrt(w h)``.

        The standard deviation of the centre (root of the trace of the position block) in units of the
        box size, so it is scale free; it grows while a track coasts and shrinks with each update.
        (Only the normaliser is kept away from zero, for degenerate boxes.)
        """
        trace = cov[:, CX, CX] + cov[:, CY, CY]
        size = np.maximum(np.sqrt(np.abs(mean[:, W]) * np.abs(mean[:, H])), 1e-6)
        return np.sqrt(trace) / size
