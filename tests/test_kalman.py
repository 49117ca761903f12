"""Batched linear Kalman filter (``tracking_rl.estimation.kalman``): matrices, accuracy, consistency."""

import math

import pytest
import torch

from tracking_rl.estimation.kalman import (
    MODELS,
    KalmanFilter,
    initial_state,
    measurement_matrix,
    nees,
    predict,
    process_noise,
    transition,
    update,
)

DT = 0.1
#: a filter's every argument (the tests vary one at a time)
KF = dict(model="cv", dt=DT, accel_std=1.0, meas_std=0.5, init_vel_std=2.0, init_acc_std=1.0)


def _noise_gain(model, dt, dtype=torch.float64):
    """``[n, 2]`` gain mapping per-axis white acceleration (CV) / jerk (CA) into the state."""
    g = [0.5 * dt ** 2, dt] if model == "cv" else [dt ** 3 / 6, 0.5 * dt ** 2, dt]
    return torch.kron(torch.tensor(g, dtype=dtype)[:, None], torch.eye(2, dtype=dtype))


def _simulate(kf, truth0, steps, gen, process_std=0.0, meas_std=None, burn_in=0):
    """Run truth (``x <- F x + G w``) and ``kf`` together; returns per-step lists of (truth, x, P, z)."""
    meas_std = kf.meas_std if meas_std is None else meas_std
    dtype = truth0.dtype
    B = truth0.shape[0]
    F = transition(kf.model, kf.dt, dtype=dtype)
    G = _noise_gain(kf.model, kf.dt, dtype)
    truth = truth0.clone()
    x, P, init = kf.empty(B, dtype=dtype)
    has_z = torch.ones(B, dtype=torch.bool)
    out = []
    for k in range(steps):
        if k > 0:
            truth = truth @ F.T
            if process_std > 0:
                truth = truth + (torch.randn(B, 2, generator=gen, dtype=dtype) * process_std) @ G.T
        z = truth[:, :2] + meas_std * torch.randn(B, 2, generator=gen, dtype=dtype)
        x, P, init = kf.step(x, P, init, z, has_z)
        if k >= burn_in:
            out.append((truth.clone(), x, P, z))
    assert bool(init.all())
    return out


def _rms(a):
    return float(a.pow(2).sum(-1).mean().sqrt())


# ------------------------------------------------------------------------------------------------
# matrices
# ------------------------------------------------------------------------------------------------
def test_cv_matrices_hand_derived():
    dt = 0.2
    F = transition("cv", dt, dtype=torch.float64)
    expected_F = torch.tensor([[1, 0, dt, 0],
                               [0, 1, 0, dt],
                               [0, 0, 1, 0],
                               [0, 0, 0, 1]], dtype=torch.float64)
    assert F.shape == (4, 4) and F.dtype == torch.float64
    torch.testing.assert_close(F, expected_F)

    std = 1.5
    Q = process_noise("cv", dt, std, dtype=torch.float64)
    q = std ** 2 * torch.tensor([[dt ** 4 / 4, dt ** 3 / 2], [dt ** 3 / 2, dt ** 2]], dtype=torch.float64)
    expected_Q = torch.zeros(4, 4, dtype=torch.float64)
    for axis in range(2):
        idx = [axis, 2 + axis]
        expected_Q[idx[0], idx[0]], expected_Q[idx[0], idx[1]] = q[0, 0], q[0, 1]
        expected_Q[idx[1], idx[0]], expected_Q[idx[1], idx[1]] = q[1, 0], q[1, 1]
    torch.testing.assert_close(Q, expected_Q)
    assert Q[0, 1] == 0 and Q[0, 3] == 0 and Q[2, 3] == 0  # axes independent

    H = measurement_matrix("cv")
    assert H.shape == (2, 4) and H.dtype == torch.float32
    torch.testing.assert_close(H, torch.tensor([[1.0, 0, 0, 0], [0, 1.0, 0, 0]]))


def test_ca_matrices_hand_derived():
    dt = 0.1
    F = transition("ca", dt, dtype=torch.float64)
    assert F.shape == (6, 6)
    f1 = torch.tensor([[1, dt, dt * dt / 2], [0, 1, dt], [0, 0, 1]], dtype=torch.float64)
    for axis in range(2):
        idx = torch.tensor([axis, 2 + axis, 4 + axis])
        torch.testing.assert_close(F[idx][:, idx], f1)
    assert F[0, 1] == 0 and F[0, 3] == 0 and F[0, 5] == 0 and F[2, 5] == 0
    torch.testing.assert_close(F[0, 4], torch.tensor(0.005, dtype=torch.float64))

    std = 2.0
    Q = process_noise("ca", dt, std, dtype=torch.float64)
    g = torch.tensor([dt ** 3 / 6, dt ** 2 / 2, dt], dtype=torch.float64)
    q1 = std ** 2 * torch.outer(g, g)
    for axis in range(2):
        idx = torch.tensor([axis, 2 + axis, 4 + axis])
        torch.testing.assert_close(Q[idx][:, idx], q1)
    torch.testing.assert_close(Q[4, 4], torch.tensor(std ** 2 * dt ** 2, dtype=torch.float64))
    torch.testing.assert_close(Q[0, 0], torch.tensor(std ** 2 * dt ** 6 / 36, dtype=torch.float64))
    assert Q[0, 1] == 0 and Q[4, 5] == 0
    torch.testing.assert_close(Q, Q.T)
    assert torch.linalg.eigvalsh(Q).min() > -1e-15  # PSD, rank 2
    assert torch.linalg.matrix_rank(Q) == 2

    H = measurement_matrix("ca", dtype=torch.float64)
    assert H.shape == (2, 6)
    expected = torch.zeros(2, 6, dtype=torch.float64)
    expected[0, 0] = expected[1, 1] = 1
    torch.testing.assert_close(H, expected)


@pytest.mark.parametrize("model", MODELS)
def test_process_noise_matches_noise_gain(model):
    Q = process_noise(model, 0.05, 0.7, dtype=torch.float64)
    G = _noise_gain(model, 0.05)
    torch.testing.assert_close(Q, G @ G.T * 0.49)


def test_initial_state():
    z = torch.tensor([[1.0, -2.0], [3.0, 4.0], [0.0, 0.5]])
    x, P = initial_state(z, "ca", pos_std=0.5, vel_std=2.0, acc_std=3.0)
    assert x.shape == (3, 6) and P.shape == (3, 6, 6) and x.dtype == torch.float32
    torch.testing.assert_close(x[:, :2], z)
    assert torch.all(x[:, 2:] == 0)
    expected = torch.diag(torch.tensor([0.25, 0.25, 4.0, 4.0, 9.0, 9.0]))
    torch.testing.assert_close(P, expected.expand(3, 6, 6))
    x, P = initial_state(z.double(), "cv", pos_std=0.5, vel_std=2.0)
    assert x.shape == (3, 4) and x.dtype == torch.float64
    torch.testing.assert_close(P[1], torch.diag(torch.tensor([0.25, 0.25, 4.0, 4.0], dtype=torch.float64)))


# ------------------------------------------------------------------------------------------------
# predict / update
# ------------------------------------------------------------------------------------------------
def _random_spd(B, n, gen, dtype=torch.float64):
    A = torch.randn(B, n, n, generator=gen, dtype=dtype)
    return A @ A.transpose(-1, -2) + 0.5 * torch.eye(n, dtype=dtype)


def test_predict_matches_formula():
    gen = torch.Generator().manual_seed(0)
    x = torch.randn(5, 4, generator=gen, dtype=torch.float64)
    P = _random_spd(5, 4, gen)
    F = transition("cv", 0.3, dtype=torch.float64)
    Q = process_noise("cv", 0.3, 1.0, dtype=torch.float64)
    xp, Pp = predict(x, P, F, Q)
    for b in range(5):
        torch.testing.assert_close(xp[b], F @ x[b])
        torch.testing.assert_close(Pp[b], F @ P[b] @ F.T + Q)
    # CV prediction: position advances by v dt, velocity kept
    torch.testing.assert_close(xp[:, :2], x[:, :2] + 0.3 * x[:, 2:])
    torch.testing.assert_close(xp[:, 2:], x[:, 2:])


@pytest.mark.parametrize("batched_R", [False, True])
def test_update_matches_textbook_formula(batched_R):
    gen = torch.Generator().manual_seed(1)
    B, n = 6, 6
    x = torch.randn(B, n, generator=gen, dtype=torch.float64)
    P = _random_spd(B, n, gen)
    z = torch.randn(B, 2, generator=gen, dtype=torch.float64)
    H = measurement_matrix("ca", dtype=torch.float64)
    R = _random_spd(B, 2, gen) if batched_R else torch.tensor([[0.3, 0.1], [0.1, 0.2]], dtype=torch.float64)
    xu, Pu = update(x, P, z, H, R)
    for b in range(B):
        Rb = R[b] if batched_R else R
        S = H @ P[b] @ H.T + Rb
        K = P[b] @ H.T @ torch.inverse(S)
        torch.testing.assert_close(xu[b], x[b] + K @ (z[b] - H @ x[b]))
        torch.testing.assert_close(Pu[b], (torch.eye(n, dtype=torch.float64) - K @ H) @ P[b])
    torch.testing.assert_close(Pu, Pu.transpose(-1, -2), rtol=0, atol=0)  # exactly symmetric
    # the update never increases uncertainty
    assert torch.all(torch.diagonal(Pu, dim1=-2, dim2=-1) <= torch.diagonal(P, dim1=-2, dim2=-1) + 1e-12)


def test_update_mask_false_rows_unchanged():
    gen = torch.Generator().manual_seed(2)
    B = 8
    x = torch.randn(B, 4, generator=gen)
    P = _random_spd(B, 4, gen, torch.float32)
    z = torch.randn(B, 2, generator=gen)
    mask = torch.tensor([True, False] * 4)
    z[~mask] = float("nan")  # junk where there is no measurement must not leak
    H = measurement_matrix("cv")
    R = 0.25 * torch.eye(2)
    xu, Pu = update(x, P, z, H, R, mask)
    assert torch.equal(xu[~mask], x[~mask]) and torch.equal(Pu[~mask], P[~mask])
    assert torch.isfinite(xu).all() and torch.isfinite(Pu).all()
    assert not torch.allclose(xu[mask], x[mask])
    xa, Pa = update(x[mask], P[mask], z[mask], H, R)
    torch.testing.assert_close(xu[mask], xa)
    torch.testing.assert_close(Pu[mask], Pa)


# ------------------------------------------------------------------------------------------------
# KalmanFilter.step
# ------------------------------------------------------------------------------------------------
def test_step_initialises_at_measurement_and_leaves_idle_rows():
    kf = KalmanFilter("ca", dt=DT, accel_std=1.0, meas_std=0.4, init_vel_std=3.0, init_acc_std=2.0)
    assert kf.n == 6
    x, P, init = kf.empty(4)
    x_prev, P_prev = x.clone(), P.clone()
    z = torch.tensor([[1.0, 2.0], [float("nan"), float("nan")], [-3.0, 0.5], [7.0, 7.0]])
    has_z = torch.tensor([True, False, True, False])
    x, P, init = kf.step(x, P, init, z, has_z)
    assert init.tolist() == [True, False, True, False]
    torch.testing.assert_close(kf.position(x)[has_z], z[has_z])
    assert torch.all(kf.velocity(x)[has_z] == 0) and torch.all(kf.acceleration(x)[has_z] == 0)
    P0 = torch.diag(torch.tensor([0.16, 0.16, 9.0, 9.0, 4.0, 4.0]))
    torch.testing.assert_close(P[has_z], P0.expand(2, 6, 6))
    assert torch.equal(x[~has_z], x_prev[~has_z]) and torch.equal(P[~has_z], P_prev[~has_z])
    # a second step: initialised rows predict + update, row 1 initialises now
    z2 = torch.tensor([[1.1, 2.0], [5.0, 5.0], [-3.0, 0.6], [float("nan"), 0.0]])
    has_z2 = torch.tensor([True, True, True, False])
    x2, P2, init2 = kf.step(x, P, init, z2, has_z2)
    assert init2.tolist() == [True, True, True, False]
    torch.testing.assert_close(x2[1, :2], z2[1])
    assert x2[0, 2] > 0 and x2[2, 3] > 0  # velocity picked up from the position change
    assert torch.isfinite(x2).all() and torch.isfinite(P2).all()


def test_gap_in_measurements():
    kf = KalmanFilter("cv", dt=DT, accel_std=0.5, meas_std=0.3, init_vel_std=2.0, init_acc_std=1.0)
    gen = torch.Generator().manual_seed(3)
    B = 16
    v = torch.randn(B, 2, generator=gen)
    p = torch.zeros(B, 2)
    x, P, init = kf.empty(B)
    on = torch.ones(B, dtype=torch.bool)
    for _ in range(40):
        x, P, init = kf.step(x, P, init, p + 0.3 * torch.randn(B, 2, generator=gen), on)
        p = p + v * DT
    x_gap, traces = x.clone(), [torch.diagonal(P, dim1=-2, dim2=-1).sum(-1)]
    # rows 0..7 lose the target; rows 8..15 keep measuring
    has_z = torch.arange(B) >= 8
    for k in range(1, 16):
        z = torch.where(has_z[:, None], p + 0.3 * torch.randn(B, 2, generator=gen), torch.nan)
        x, P, init = kf.step(x, P, init, z, has_z)
        p = p + v * DT
        traces.append(torch.diagonal(P, dim1=-2, dim2=-1).sum(-1))
        gap = ~has_z
        # open-loop CV prediction: x + v t, velocity held
        torch.testing.assert_close(kf.position(x)[gap],
                                   kf.position(x_gap)[gap] + kf.velocity(x_gap)[gap] * k * DT)
        torch.testing.assert_close(kf.velocity(x)[gap], kf.velocity(x_gap)[gap])
    traces = torch.stack(traces)  # [T, B]
    growth = traces[1:] - traces[:-1]
    assert torch.all(growth[:, :8] > 0)  # grows strictly every gap step
    assert traces[-1, :8].min() > 2 * traces[0, :8].max()
    assert torch.all(traces[-1, 8:] < traces[-1, :8].min())
    # back in view: one measurement pulls the covariance down again
    z = p + 0.3 * torch.randn(B, 2, generator=gen)
    x, P, init = kf.step(x, P, init, z, on)
    assert torch.all(torch.diagonal(P, dim1=-2, dim2=-1).sum(-1)[:8] < traces[-1, :8])


def test_cv_accuracy_beats_finite_difference():
    gen = torch.Generator().manual_seed(4)
    B, steps, meas_std = 2000, 100, 0.5
    kf = KalmanFilter("cv", dt=DT, accel_std=0.3, meas_std=meas_std, init_vel_std=2.0, init_acc_std=1.0)
    truth0 = torch.zeros(B, 4)
    truth0[:, :2] = 20 * torch.rand(B, 2, generator=gen) - 10
    truth0[:, 2:] = 2.0 * torch.randn(B, 2, generator=gen)
    out = _simulate(kf, truth0, steps, gen)
    truth, x, P, z = out[-1]
    z_prev = out[-2][3]
    assert x.dtype == torch.float32 and P.dtype == torch.float32
    vel_err = _rms(kf.velocity(x) - truth[:, 2:])
    fd_err = _rms((z - z_prev) / DT - truth[:, 2:])
    pos_err = _rms(kf.position(x) - truth[:, :2])
    assert fd_err > 8.0  # sqrt(2 * 2) * 0.5 / 0.1 ~ 10 m/s
    assert vel_err < 0.05 * fd_err
    assert vel_err < 0.2  # ~0.09 m/s in practice
    assert pos_err / math.sqrt(2) < 0.5 * meas_std  # per-axis position RMS well below the noise


def test_zero_velocity_target_converges():
    gen = torch.Generator().manual_seed(5)
    B = 500
    kf = KalmanFilter("cv", dt=DT, accel_std=0.3, meas_std=0.5, init_vel_std=2.0, init_acc_std=1.0)
    truth0 = torch.zeros(B, 4, dtype=torch.float64)
    truth0[:, :2] = torch.randn(B, 2, generator=gen, dtype=torch.float64) * 5
    out = _simulate(kf, truth0, 100, gen)
    _, x, _, _ = out[-1]
    speed = kf.velocity(x).norm(dim=-1)
    assert float(speed.pow(2).mean().sqrt()) < 0.15  # ~0.09 m/s in practice
    assert abs(float(kf.velocity(x).mean())) < 0.05  # no bias
    _, x20, _, _ = out[20]
    assert float(speed.pow(2).mean()) < float(kf.velocity(x20).norm(dim=-1).pow(2).mean())


@pytest.mark.parametrize("model", MODELS)
def test_nees_consistent_when_truth_follows_model(model):
    """Mean NEES ~ n (chi-square, n dof) when the truth is drawn from the filter's own model."""
    gen = torch.Generator().manual_seed(6)
    B, steps, burn_in = 2000, 100, 20
    kf = KalmanFilter(model, dt=DT, accel_std=1.0, meas_std=0.5, init_vel_std=2.0, init_acc_std=1.0)
    n = kf.n
    dtype = torch.float64
    truth0 = torch.zeros(B, n, dtype=dtype)
    # truth drawn from the prior the filter starts with (around the first measurement)
    truth0[:, :2] = 10 * torch.randn(B, 2, generator=gen, dtype=dtype)
    truth0[:, 2:4] = kf.init_vel_std * torch.randn(B, 2, generator=gen, dtype=dtype)
    if n == 6:
        truth0[:, 4:6] = kf.init_acc_std * torch.randn(B, 2, generator=gen, dtype=dtype)
    out = _simulate(kf, truth0, steps, gen, process_std=kf.accel_std, burn_in=burn_in)
    per_step = torch.stack([nees(x, P, truth) for truth, x, P, _ in out])  # [T, B]
    mean_nees = float(per_step.mean())
    assert 0.8 * n < mean_nees < 1.25 * n, mean_nees
    # per-step batch mean: chi-square(n B) / B band (very loose 6-sigma), every step
    sigma = math.sqrt(2 * n / B)
    assert torch.all((per_step.mean(1) - n).abs() < 6 * sigma), per_step.mean(1)
    # an overconfident filter (process noise 100x too small) is detected by the same statistic
    kf_bad = KalmanFilter(model, dt=DT, accel_std=0.01, meas_std=0.5, init_vel_std=2.0, init_acc_std=1.0)
    gen.manual_seed(6)
    out_bad = _simulate(kf_bad, truth0, steps, gen, process_std=kf.accel_std, burn_in=burn_in)
    bad = float(torch.stack([nees(x, P, truth) for truth, x, P, _ in out_bad]).mean())
    assert bad > 2 * n


def test_ca_estimates_acceleration_and_beats_cv_lag():
    gen = torch.Generator().manual_seed(7)
    B, steps = 1000, 100
    a_mag = 1.5
    ang = 2 * math.pi * torch.rand(B, generator=gen)
    truth_ca = torch.zeros(B, 6)
    truth_ca[:, 2:4] = torch.randn(B, 2, generator=gen)
    truth_ca[:, 4] = a_mag * torch.cos(ang)
    truth_ca[:, 5] = a_mag * torch.sin(ang)
    ca = KalmanFilter("ca", dt=DT, accel_std=0.2, meas_std=0.5, init_vel_std=2.0, init_acc_std=2.0)
    cv = KalmanFilter("cv", dt=DT, accel_std=0.3, meas_std=0.5, init_vel_std=2.0, init_acc_std=1.0)

    gen_ca = torch.Generator().manual_seed(8)
    out_ca = _simulate(ca, truth_ca, steps, gen_ca, burn_in=70)
    acc_err = torch.stack([ca.acceleration(x) - t[:, 4:6] for t, x, _, _ in out_ca])
    acc_rms = float(acc_err.pow(2).sum(-1).mean().sqrt())
    assert acc_rms < 0.1 * a_mag, acc_rms  # ~0.06 m/s^2 in practice

    # the same trajectories and measurement noise seen by a CV filter (truth in CV state + accel)
    F_ca = transition("ca", DT)
    gen_cv = torch.Generator().manual_seed(8)
    x, P, init = cv.empty(B)
    truth = truth_ca.clone()
    cv_pos_err = []
    for k in range(steps):
        if k > 0:
            truth = truth @ F_ca.T
        z = truth[:, :2] + 0.5 * torch.randn(B, 2, generator=gen_cv)
        x, P, init = cv.step(x, P, init, z, torch.ones(B, dtype=torch.bool))
        if k >= 70:
            cv_pos_err.append(cv.position(x) - truth[:, :2])
    assert torch.all(cv.acceleration(x) == 0) and cv.acceleration(x).shape == (B, 2)
    torch.testing.assert_close(out_ca[-1][0], truth)  # identical truth in both runs
    ca_pos_rms = float(torch.stack([ca.position(x) - t[:, :2] for t, x, _, _ in out_ca])
                       .pow(2).sum(-1).mean().sqrt())
    cv_pos_rms = float(torch.stack(cv_pos_err).pow(2).sum(-1).mean().sqrt())
    assert ca_pos_rms < 0.5 * cv_pos_rms, (ca_pos_rms, cv_pos_rms)  # ~0.24 vs ~2.5 m


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_dtypes_and_devices(dtype):
    devices = ["cpu"] + (["cuda"] if torch.cuda.is_available() else [])
    for device in devices:
        kf = KalmanFilter(**dict(KF, model="ca"))
        x, P, init = kf.empty(3, dtype=dtype, device=device)
        z = torch.ones(3, 2, dtype=dtype, device=device)
        for _ in range(3):
            x, P, init = kf.step(x, P, init, z, torch.ones(3, dtype=torch.bool, device=device))
        assert x.dtype == dtype and P.dtype == dtype and x.device.type == device
        assert init.dtype == torch.bool and bool(init.all())
        torch.testing.assert_close(kf.position(x), z, atol=1e-4, rtol=0)


# ------------------------------------------------------------------------------------------------
# validation
# ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("kwargs, name", [
    ({"model": "cj"}, "model"),
    ({"dt": 0.0}, "dt"),
    ({"dt": -0.1}, "dt"),
    ({"dt": float("nan")}, "dt"),
    ({"dt": "0.1"}, "dt"),
    ({"accel_std": 0.0}, "accel_std"),
    ({"meas_std": -1.0}, "meas_std"),
    ({"init_vel_std": 0}, "init_vel_std"),
    ({"init_acc_std": float("inf")}, "init_acc_std"),
])
def test_bad_parameters_raise(kwargs, name):
    with pytest.raises(ValueError, match=rf"^{name} must be"):
        KalmanFilter(**dict(KF, **kwargs))


def test_bad_parameters_raise_in_functions():
    with pytest.raises(ValueError, match="model must be one of"):
        transition("constant", 0.1)
    with pytest.raises(ValueError, match="^dt must be"):
        transition("cv", 0.0)
    with pytest.raises(ValueError, match="^std must be"):
        process_noise("ca", 0.1, -2.0)
    with pytest.raises(ValueError, match="model must be"):
        measurement_matrix("xy")
    with pytest.raises(ValueError, match="acc_std"):
        initial_state(torch.zeros(2, 2), "ca", 0.5, 1.0)
    with pytest.raises(ValueError, match="vel_std"):
        initial_state(torch.zeros(2, 2), "cv", 0.5, 0.0)
