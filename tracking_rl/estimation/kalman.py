"""Batched linear Kalman filter for a ground target's planar (x, y) motion: pure torch functions.

Every function broadcasts over a leading batch dimension ``B`` (one independent filter per row, no
Python loop over environments) and works for any floating dtype and device. Matrices built here
(``F``, ``Q``, ``H``) are unbatched ``[n, n]`` / ``[2, n]`` and broadcast against batched states.

Models (``MODELS``):

* ``"cv"``: constant velocity, state ``[px, py, vx, vy]`` (``n = 4``).
* ``"ca"``: constant acceleration, state ``[px, py, vx, vy, ax, ay]`` (``n = 6``).

The state is ordered by derivative order, then axis (index ``2 * order + axis``), so every matrix is
the Kronecker product of a per-axis matrix with ``I_2``: ``F = F_1 (x) I_2``, ``Q = Q_1 (x) I_2``.

Equations (standard discrete-time Kalman filter, e.g. Bar-Shalom, Li & Kirubarajan, *Estimation with
Applications to Tracking and Navigation*, ch. 5-6):

* predict:  ``x' = F x``,  ``P' = F P F^T + Q``
* update:   ``y = z - H x``,  ``S = H P H^T + R``,  ``K = P H^T S^-1``,  ``x <- x + K y``,
  ``P <- (I - K H) P (I - K H)^T + K R K^T`` (Joseph form, then symmetrised).

Shapes: ``x [B, n]``, ``P [B, n, n]``, ``z [B, 2]``, ``R [2, 2]`` or ``[B, 2, 2]``, masks ``[B]`` bool.
Units: metres and seconds.
"""

from __future__ import annotations

import math
import numbers

import torch

MODELS = ("cv", "ca")
_STATE_DIM = {"cv": 4, "ca": 6}


# --------------------------------------------------------------------------------------------------
# validation helpers
# --------------------------------------------------------------------------------------------------
def _check_model(model) -> str:
    if model not in MODELS:
        raise ValueError(f"model must be one of {MODELS}, got {model!r}")
    return model


def _check_positive(name: str, value) -> float:
    """``value`` as a float; ValueError naming ``name`` unless it is a finite real number > 0."""
    if isinstance(value, torch.Tensor) and value.numel() == 1 and value.dtype != torch.bool:
        value = value.item()
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    value = float(value)
    if not math.isfinite(value) or value <= 0.0:
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    return value


def state_dim(model: str) -> int:
    """State dimension ``n`` of ``model``: 4 for ``"cv"``, 6 for ``"ca"``."""
    return _STATE_DIM[_check_model(model)]


def _kron_i2(m1: torch.Tensor) -> torch.Tensor:
    """Per-axis ``[k, k]`` matrix -> ``[2k, 2k]`` for the interleaved (order, axis) state."""
    return torch.kron(m1, torch.eye(2, dtype=m1.dtype, device=m1.device))


# --------------------------------------------------------------------------------------------------
# model matrices
# --------------------------------------------------------------------------------------------------
def transition(model: str, dt: float, dtype: torch.dtype = torch.float32, device=None) -> torch.Tensor:
    """State transition ``F [n, n]`` over a step ``dt`` (s), so that ``x_{k+1} = F x_k``.

    Per axis: CV ``F_1 = [[1, dt], [0, 1]]``; CA ``F_1 = [[1, dt, dt^2/2], [0, 1, dt], [0, 0, 1]]``
    (exact discretisation of ``p'' = 0`` resp. ``p''' = 0``); ``F = F_1 (x) I_2``.
    """
    _check_model(model)
    dt = _check_positive("dt", dt)
    if model == "cv":
        f1 = [[1.0, dt], [0.0, 1.0]]
    else:
        f1 = [[1.0, dt, 0.5 * dt * dt], [0.0, 1.0, dt], [0.0, 0.0, 1.0]]
    return _kron_i2(torch.tensor(f1, dtype=dtype, device=device))


def process_noise(model: str, dt: float, std: float, dtype: torch.dtype = torch.float32,
                  device=None) -> torch.Tensor:
    """Process noise covariance ``Q [n, n]`` (rank 2, positive semi-definite).

    Discrete white-noise models (Bar-Shalom et al., sec. 6.3.2 / 6.3.3), ``Q = G G^T std^2`` per axis
    with an independent noise sequence per axis (``Q = Q_1 (x) I_2``):

    * CV -- piecewise-constant **acceleration**, ``std`` in m/s^2, ``G = [dt^2/2, dt]^T``, i.e.
      ``Q_1 = std^2 [[dt^4/4, dt^3/2], [dt^3/2, dt^2]]``.
    * CA -- piecewise-constant **jerk**, ``std`` in m/s^3, ``G = [dt^3/6, dt^2/2, dt]^T``.
    """
    _check_model(model)
    dt = _check_positive("dt", dt)
    std = _check_positive("std", std)
    if model == "cv":
        g = [0.5 * dt ** 2, dt]
    else:
        g = [dt ** 3 / 6.0, 0.5 * dt ** 2, dt]
    g = torch.tensor(g, dtype=torch.float64)
    q1 = torch.outer(g, g) * std ** 2
    return _kron_i2(q1).to(dtype=dtype, device=device)


def measurement_matrix(model: str, dtype: torch.dtype = torch.float32, device=None) -> torch.Tensor:
    """Measurement matrix ``H [2, n]``: position is measured, ``z = H x + v = [px, py] + v``."""
    n = state_dim(model)
    h = torch.zeros(2, n, dtype=dtype, device=device)
    h[0, 0] = 1.0
    h[1, 1] = 1.0
    return h


def initial_state(z: torch.Tensor, model: str, pos_std: float, vel_std: float,
                  acc_std: float | None = None) -> tuple[torch.Tensor, torch.Tensor]:
    """Filter state from a first position measurement ``z [B, 2]`` -> ``(x [B, n], P [B, n, n])``.

    ``x = [z, 0, 0(, 0, 0)]`` (velocity and acceleration unknown, prior mean zero) and
    ``P = diag(pos_std^2, pos_std^2, vel_std^2, vel_std^2(, acc_std^2, acc_std^2))``; typically
    ``pos_std`` is the measurement std. ``acc_std`` is required for ``"ca"`` and ignored for ``"cv"``.
    Dtype and device follow ``z``.
    """
    n = state_dim(model)
    pos_std = _check_positive("pos_std", pos_std)
    vel_std = _check_positive("vel_std", vel_std)
    var = [pos_std ** 2] * 2 + [vel_std ** 2] * 2
    if model == "ca":
        if acc_std is None:
            raise ValueError("acc_std must be given (a finite number > 0) for model 'ca'")
        var += [_check_positive("acc_std", acc_std) ** 2] * 2
    if z.shape[-1] != 2:
        raise ValueError(f"z must have shape [..., 2], got {tuple(z.shape)}")
    x = torch.zeros(*z.shape[:-1], n, dtype=z.dtype, device=z.device)
    x[..., :2] = z
    p0 = torch.diag(torch.tensor(var, dtype=z.dtype, device=z.device))
    P = p0.expand(*z.shape[:-1], n, n).clone()
    return x, P


# --------------------------------------------------------------------------------------------------
# filter steps
# --------------------------------------------------------------------------------------------------
def _symmetrise(P: torch.Tensor) -> torch.Tensor:
    return 0.5 * (P + P.transpose(-1, -2))


def predict(x: torch.Tensor, P: torch.Tensor, F: torch.Tensor, Q: torch.Tensor
            ) -> tuple[torch.Tensor, torch.Tensor]:
    """Time update: ``x' = F x``, ``P' = F P F^T + Q``.

    ``x [B, n]``, ``P [B, n, n]``; ``F``, ``Q`` are ``[n, n]`` or ``[B, n, n]``. Returns new tensors.
    """
    x_new = (F @ x.unsqueeze(-1)).squeeze(-1)
    P_new = F @ P @ F.transpose(-1, -2) + Q
    return x_new, _symmetrise(P_new)


def update(x: torch.Tensor, P: torch.Tensor, z: torch.Tensor, H: torch.Tensor, R: torch.Tensor,
           mask: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
    """Measurement update (Joseph form).

    ``y = z - H x``, ``S = H P H^T + R``, ``K = P H^T S^-1`` (computed as ``K^T = solve(S, H P)``,
    no explicit inverse; ``S`` and ``P`` symmetric), ``x <- x + K y``,
    ``P <- (I - K H) P (I - K H)^T + K R K^T``, then ``P <- (P + P^T) / 2``.

    ``x [B, n]``, ``P [B, n, n]``, ``z [B, 2]``, ``H [2, n]``, ``R [2, 2]`` or ``[B, 2, 2]``,
    ``mask [B]`` bool (``None``: all rows). Rows where ``mask`` is False are returned unchanged
    (no measurement; their ``z`` may hold anything, NaN included).
    """
    if mask is not None:
        z = torch.where(mask.unsqueeze(-1), z, torch.zeros_like(z))
    Ht = H.transpose(-1, -2)
    y = z - (H @ x.unsqueeze(-1)).squeeze(-1)                      # [B, 2]
    HP = H @ P                                                      # [B, 2, n]
    S = _symmetrise(HP @ Ht + R)                                    # [B, 2, 2]
    K = torch.linalg.solve(S, HP).transpose(-1, -2)                 # [B, n, 2]
    x_new = x + (K @ y.unsqueeze(-1)).squeeze(-1)
    n = x.shape[-1]
    ikh = torch.eye(n, dtype=x.dtype, device=x.device) - K @ H      # [B, n, n]
    P_new = _symmetrise(ikh @ P @ ikh.transpose(-1, -2) + K @ R @ K.transpose(-1, -2))
    if mask is not None:
        x_new = torch.where(mask.unsqueeze(-1), x_new, x)
        P_new = torch.where(mask[..., None, None], P_new, P)
    return x_new, P_new


def nees(x: torch.Tensor, P: torch.Tensor, truth: torch.Tensor) -> torch.Tensor:
    """Normalised estimation error squared ``e^T P^-1 e`` with ``e = truth - x`` -> ``[B]``.

    For a consistent filter its expectation is ``n`` (chi-square with ``n`` degrees of freedom).
    """
    e = (truth - x).unsqueeze(-1)
    return (e.transpose(-1, -2) @ torch.linalg.solve(P, e)).squeeze(-1).squeeze(-1)


# --------------------------------------------------------------------------------------------------
# helper class
# --------------------------------------------------------------------------------------------------
class KalmanFilter:
    """Parameters and matrices of a stack of identical filters; the state lives in the caller's tensors.

    Args:
        model: ``"cv"`` or ``"ca"`` (see ``MODELS``).
        dt: step (s), > 0.
        accel_std: process noise std: white acceleration (m/s^2) for CV, white jerk (m/s^3) for CA
            (see ``process_noise``).
        meas_std: position measurement std (m) per axis, ``R = meas_std^2 I_2``; also the initial
            position std.
        init_vel_std: prior velocity std (m/s) at initialisation.
        init_acc_std: prior acceleration std (m/s^2) at initialisation (CA only, still validated).

    Attributes: ``model``, ``dt``, ``n`` (state dim), ``F``, ``Q``, ``H``, ``R`` (float64, CPU; cast
    to the state's dtype/device by ``matrices``).
    """

    def __init__(self, model: str, dt: float, accel_std: float, meas_std: float, init_vel_std: float,
                 init_acc_std: float):
        self.model = _check_model(model)
        self.dt = _check_positive("dt", dt)
        self.accel_std = _check_positive("accel_std", accel_std)
        self.meas_std = _check_positive("meas_std", meas_std)
        self.init_vel_std = _check_positive("init_vel_std", init_vel_std)
        self.init_acc_std = _check_positive("init_acc_std", init_acc_std)
        self.n = state_dim(model)
        f64 = torch.float64
        self.F = transition(model, self.dt, dtype=f64)
        self.Q = process_noise(model, self.dt, self.accel_std, dtype=f64)
        self.H = measurement_matrix(model, dtype=f64)
        self.R = torch.eye(2, dtype=f64) * self.meas_std ** 2
        self._cache: dict = {}

    def __repr__(self) -> str:
        return (f"KalmanFilter(model={self.model!r}, dt={self.dt}, accel_std={self.accel_std}, "
                f"meas_std={self.meas_std}, init_vel_std={self.init_vel_std}, "
                f"init_acc_std={self.init_acc_std})")

    def matrices(self, dtype: torch.dtype, device) -> tuple[torch.Tensor, ...]:
        """``(F, Q, H, R)`` cast to ``dtype`` / ``device`` (cached)."""
        key = (dtype, torch.device(device) if device is not None else torch.device("cpu"))
        if key not in self._cache:
            self._cache[key] = tuple(m.to(dtype=dtype, device=key[1])
                                     for m in (self.F, self.Q, self.H, self.R))
        return self._cache[key]

    def empty(self, batch: int, dtype: torch.dtype = torch.float32, device=None
              ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Blank stack ``(x zeros [B, n], P identity [B, n, n], initialised False [B])``."""
        x = torch.zeros(batch, self.n, dtype=dtype, device=device)
        P = torch.eye(self.n, dtype=dtype, device=device).expand(batch, self.n, self.n).clone()
        return x, P, torch.zeros(batch, dtype=torch.bool, device=device)

    def init(self, z: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``initial_state`` from ``z [B, 2]`` with this filter's priors."""
        return initial_state(z, self.model, self.meas_std, self.init_vel_std, self.init_acc_std)

    def step(self, x: torch.Tensor, P: torch.Tensor, initialised: torch.Tensor, z: torch.Tensor,
             has_z: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """One batched cycle -> ``(x [B, n], P [B, n, n], initialised [B])``.

        Rows with ``initialised``: predict, then update where ``has_z``. Rows not yet initialised with
        ``has_z``: initialise from ``z`` (``initial_state``; no predict). Other rows: unchanged.
        ``z [B, 2]`` may hold anything (NaN included) where ``has_z`` is False.
        """
        F, Q, H, R = self.matrices(x.dtype, x.device)
        has_z = has_z.to(torch.bool)
        initialised = initialised.to(torch.bool)
        z = torch.where(has_z.unsqueeze(-1), z.to(x.dtype), torch.zeros_like(x[..., :2]))
        xp, Pp = predict(x, P, F, Q)
        xu, Pu = update(xp, Pp, z, H, R, has_z)
        x0, P0 = self.init(z)
        start = has_z & ~initialised
        x_new = torch.where(initialised.unsqueeze(-1), xu, torch.where(start.unsqueeze(-1), x0, x))
        P_new = torch.where(initialised[..., None, None], Pu, torch.where(start[..., None, None], P0, P))
        return x_new, P_new, initialised | has_z

    # accessors ------------------------------------------------------------------------------------
    @staticmethod
    def position(x: torch.Tensor) -> torch.Tensor:
        """``[..., 2]`` position (m)."""
        return x[..., 0:2]

    @staticmethod
    def velocity(x: torch.Tensor) -> torch.Tensor:
        """``[..., 2]`` velocity (m/s)."""
        return x[..., 2:4]

    def acceleration(self, x: torch.Tensor) -> torch.Tensor:
        """``[..., 2]`` acceleration (m/s^2); zeros for the CV model."""
        if self.n == 6:
            return x[..., 4:6]
        return torch.zeros_like(x[..., 0:2])
