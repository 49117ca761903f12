"""Classical controllers (tracking_rl.agents.classical): the interaction matrix against the projection, the IBVS
law's exponential decay, the PID's anti-windup and its integrator carried and reset by the environment, the
evaluate app, and the config checks."""
import json
import math

import pytest
import torch
from torchrl.envs.utils import step_mdp

from envs.config import ConfigError
from tests.test_train import run_app
from tracking_rl.agents import classical
from tracking_rl.experiment.policies import classical_policy
from tracking_rl.experiment.validate import validate
from tracking_rl.geometry.camera import Camera, footprint_corners, project, rotation_xyz
from tracking_rl.tasks import make_task

CAM = Camera()
K = CAM.intrinsics().double()


def features(cam_pos, rot, corners):
    """``(x, y, sqrt(a))`` of a ground rectangle: its box centre and the sqrt of its box area, in normalised
    image coordinates."""
    uv, _ = project(corners, cam_pos, rot, K)
    x = (uv[..., 0] - K[0, 2]) / K[0, 0]
    y = (uv[..., 1] - K[1, 2]) / K[1, 1]
    lo_x, hi_x, lo_y, hi_y = x.amin(-1), x.amax(-1), y.amin(-1), y.amax(-1)
    return torch.stack([(lo_x + hi_x) / 2, (lo_y + hi_y) / 2, ((hi_x - lo_x) * (hi_y - lo_y)).sqrt()], -1)


def hat(w):
    return torch.tensor([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]], dtype=torch.float64)


def test_interaction_matrix_matches_finite_differences_of_the_projection():
    """Translate the nadir camera by small steps along its own axes, re-project a ground rectangle (its box centre
    and sqrt box area, the features the chain measures) and compare d(features)/dt with L v; then the point rows,
    rotations and an oblique view included, for a single ground point."""
    rot, h = CAM.rotation().double(), 1e-5
    c = torch.tensor([0.7, -1.1, 9.0], dtype=torch.float64)
    corners = footprint_corners(torch.tensor([1.5, 0.4], dtype=torch.float64),
                                torch.tensor([4.0, 1.8], dtype=torch.float64), torch.tensor(0.3, dtype=torch.float64))
    f0 = features(c, rot, corners)
    L = classical.interaction_matrix(f0[0], f0[1], f0[2], c[2])  # nadir: Z is the altitude
    for i in range(3):  # the box of a rotated rectangle is not its moments: rotations only for the point below
        v = torch.zeros(3, dtype=torch.float64)
        v[i] = 1.0
        numeric = (features(c + rot @ v * h, rot, corners) - features(c - rot @ v * h, rot, corners)) / (2 * h)
        torch.testing.assert_close(numeric, L[:, i], rtol=1e-5, atol=1e-8)
    p = torch.tensor([[1.5, 0.4, 0.0]], dtype=torch.float64)
    for rot in (CAM.rotation().double(), Camera(pitch_deg=20.0, roll_deg=-10.0).rotation().double()):
        uv, z = project(p, c, rot, K)
        x, y = (uv[0, 0] - K[0, 2]) / K[0, 0], (uv[0, 1] - K[1, 2]) / K[1, 1]
        L = classical.interaction_matrix(x, y, torch.ones_like(x), z[0])
        for i in range(6):
            v = torch.zeros(6, dtype=torch.float64)
            v[i] = 1.0
            pts = []
            for s in (1, -1):  # the camera moves with (v, w) in its own frame: C' = C + R v h, R' = R exp([w] h)
                uv, _ = project(p, c + rot @ v[:3] * h * s, rot @ torch.matrix_exp(hat(v[3:] * h * s)), K)
                pts.append(torch.stack([(uv[0, 0] - K[0, 2]) / K[0, 0], (uv[0, 1] - K[1, 2]) / K[1, 1]]))
            torch.testing.assert_close((pts[0] - pts[1]) / (2 * h), L[:2, i], rtol=1e-5, atol=1e-8)
    # a wrong sign anywhere would fail: the matrix is not symmetric under v -> -v
    assert L[0, 0] < 0 and L[1, 1] < 0


IDEAL = ["scene=static", "perception.miss_prob=0", "perception.box_jitter=0", "perception.false_positives=0",
         "env.uav.a_max_xy=0", "env.uav.a_max_z=0", "env.uav.v_max_xy=100", "env.uav.v_max_z=100"]


def classical_rollout(compose, name, steps, *overrides, num_envs=16, seed=3):
    cfg = compose(f"policy={name}", *overrides)
    validate(cfg)
    task = make_task(cfg, action_adapter=classical.action_adapter)
    policy = classical_policy(cfg, task)
    env = task.make_env(num_envs=num_envs, seed=seed)
    with torch.no_grad():
        td = env.rollout(steps, policy, break_when_any_done=False)
    return td, policy, env


def test_ibvs_law_decays_the_error_of_a_static_target_at_rate_lambda(compose):
    """Ideal task (static target, exact boxes, no speed or acceleration limit, omega = 0, Z = altitude exact): the
    features obey de/dt = L v = -lambda e. The command is held over a step (zero-order hold): on the lateral
    rows with Z fixed, x_{k+1} = (1 - lambda dt) x_k <= exp(-lambda dt) x_k; the area row is the logistic map
    Z_{k+1} = Z_k (1 + lambda dt (1 - Z_k / Z*)), whose decay is (1 - lambda dt) near Z*. So ||e_k|| <=
    ||e_0|| exp(-lambda k dt) up to the second-order coupling of the rows, which the 10% margin covers."""
    lam, dt = 2.0, 0.1
    td, policy, _ = classical_rollout(compose, "ibvs", 40, *IDEAL, f"controller.ibvs.gain={lam}")
    scale = torch.cat([policy.module.camera.scale.float(), torch.ones(1)])
    e = td.get(("ibvs", "error")) * scale  # the features' error (x, y, s_a - 1), [envs, steps, 3]
    assert td.get(("ibvs", "found")).all()
    norm = e.norm(dim=-1)
    t = torch.arange(norm.shape[1]) * dt
    bound = norm[:, :1] * torch.exp(-lam * t) * 1.1 + 1e-4
    assert (norm <= bound).all(), (norm / bound).max()
    assert (norm[:, 0] > 0.05).all() and (norm[:, -1] < 1e-3).all()  # it starts off and ends at ~0
    # ... and not much faster than lambda either: the law does what it says, no more
    assert (norm[:, 10] > norm[:, 0] * math.exp(-lam * 1.0) * 0.5).all()


def pid(kp=(1.0, 1.0, 1.0), ki=(1.0, 1.0, 1.0), kd=(0.0, 0.0, 0.0), i_limit=0.3, v_max=(3.0, 3.0, 1.5)):
    cam = classical.Camera(640, 480, CAM.intrinsics(), CAM.rotation())
    return classical.PIDPolicy(cam, v_max, 0.1, kp, ki, kd, i_limit)


def test_pid_anti_windup_bounds_the_integrator():
    e = torch.tensor([[0.2, -0.2, 0.1]])
    rate, found, pos = torch.zeros(1, 3), torch.ones(1, 1, dtype=torch.bool), torch.tensor([[0.0, 0.0, 1.0]])
    # unsaturated (z = 1 m, small gains): I grows by e dt a step, then stops at i_limit
    policy, integral = pid(), torch.zeros(1, 3)
    history = []
    for _ in range(50):
        _, integral = policy(e, rate, found, pos, integral)
        history.append(integral.clone())
    scale = policy.camera.scale
    feat = e * torch.cat([scale.float(), torch.ones(1)])
    torch.testing.assert_close(history[0], feat * 0.1)
    torch.testing.assert_close(history[-1], torch.tensor([[0.3, -0.3, 0.3]]))
    assert max(float(h.abs().max()) for h in history) <= 0.3 + 1e-7
    # saturated with the error pushing further (z = 10 m, kp = 10: |u| = 20 m/s > 3): no integration at all
    action, integral = pid(kp=(10.0,) * 3)(e, rate, found, torch.tensor([[0.0, 0.0, 10.0]]), torch.zeros(1, 3))
    assert torch.equal(integral, torch.zeros(1, 3))
    assert torch.equal(action, torch.tensor([[1.0, 1.0, 1.0]]))  # right of centre: +x; above (e_y < 0): +y; too low: up
    # the target not found: the integral is held
    held = torch.tensor([[0.1, 0.1, 0.1]])
    _, integral = pid()(e, rate, torch.zeros(1, 1, dtype=torch.bool), pos, held)
    assert torch.equal(integral, held)


def test_pid_signs_follow_the_camera_convention():
    """Nadir camera: image right = world +x, image top = world +y; a box too large means too low."""
    rate, found = torch.zeros(1, 3), torch.ones(1, 1, dtype=torch.bool)
    pos = torch.tensor([[0.0, 0.0, 1.0]])
    policy = pid(ki=(0.0,) * 3)
    a, _ = policy(torch.tensor([[0.3, 0.0, 0.0]]), rate, found, pos, torch.zeros(1, 3))
    assert a[0, 0] > 0 and a[0, 1] == 0 and a[0, 2] == 0  # target right of centre: fly east
    a, _ = policy(torch.tensor([[0.0, 0.3, 0.0]]), rate, found, pos, torch.zeros(1, 3))
    assert a[0, 1] < 0 and a[0, 0] == 0  # target below centre (image +y): fly south
    a, _ = policy(torch.tensor([[0.0, 0.0, 0.3]]), rate, found, pos, torch.zeros(1, 3))
    assert a[0, 2] > 0  # box too large: too low, climb


def test_the_integrator_is_carried_per_env_and_reset_at_staggered_resets(compose):
    """Zero gains: the UAV hovers, fast targets leave the image at different steps (terminated, reset by the
    rollout one env at a time) and the integral is the plain sum of e dt since each env's last reset."""
    over = ["scene.targets.speed=[1.5,3.0]", "controller.pid.i_limit=100"]
    over += [f"controller.pid.{a}.{k}=0" for a in "xyz" for k in ("kp", "ki", "kd")]
    td, policy, env = classical_rollout(compose, "pid", 80, *over, num_envs=8)
    scale = torch.cat([policy.module.camera.scale.float(), torch.ones(1)])
    step = td.get(("ibvs", "error")) * scale * 0.1 * td.get(("ibvs", "found"))
    integral = td.get(classical.INTEGRAL)
    done = td.get(("next", "done")).squeeze(-1)
    resets = done[:, :-1].sum(-1)
    assert (resets >= 1).all() and len(set(done[:, :-1].float().argmax(-1).tolist())) > 2  # staggered
    prev = torch.zeros_like(integral[:, 0])
    for t in range(integral.shape[1]):
        if t:
            prev = torch.where(done[:, t - 1, None], torch.zeros_like(prev), integral[:, t - 1])
        torch.testing.assert_close(integral[:, t], prev + step[:, t], rtol=1e-5, atol=1e-6)
    # a partial reset by hand: only the masked envs start again from zero
    last = step_mdp(td[:, -1])
    before = last.get(classical.INTEGRAL).clone()
    mask = torch.tensor([True, False] * 4)
    last.set("_reset", mask.unsqueeze(-1))
    out = env.reset(last)
    assert torch.equal(out.get(classical.INTEGRAL)[mask], torch.zeros(4, 3))
    assert torch.equal(out.get(classical.INTEGRAL)[~mask], before[~mask]) and before[~mask].abs().sum() > 0


def plain_law(cam, err, rate, found, pos):
    return classical.IBVSPolicy(cam, (3.0, 3.0, 1.5), 2.0)(err, rate, found, pos)


def test_derotation_reprojects_the_features_into_the_level_camera():
    level = CAM.rotation().double()
    tilted = level @ rotation_xyz(math.radians(8.0), math.radians(-12.0), math.radians(5.0)).double()
    c = torch.tensor([0.5, 0.2, 10.0], dtype=torch.float64)
    p = torch.tensor([[2.0, -1.0, 0.0]], dtype=torch.float64)
    (uv_t, z_t), (uv_l, z_l) = project(p, c, tilted, K), project(p, c, level, K)
    norm = lambda uv: ((uv[0, 0] - K[0, 2]) / K[0, 0], (uv[0, 1] - K[1, 2]) / K[1, 1])
    x, y, s = classical.derotate(*norm(uv_t), 1.0 / z_t[0], tilted, level)  # s_a proportional to 1 / Z
    torch.testing.assert_close(torch.stack([x, y, s]), torch.stack([*norm(uv_l), 1.0 / z_l[0]]))
    # the hook on, with the level attitude: the same action as without it
    cam = classical.Camera(640, 480, CAM.intrinsics(), CAM.rotation())
    err, rate = torch.tensor([[0.3, -0.2, 0.1]]), torch.zeros(1, 3)
    found, pos = torch.ones(1, 1, dtype=torch.bool), torch.tensor([[0.0, 0.0, 10.0]])
    plain = classical.IBVSPolicy(cam, (3.0, 3.0, 1.5), 2.0)(err, rate, found, pos)
    hooked = classical.IBVSPolicy(cam, (3.0, 3.0, 1.5), 2.0, derotate=True)
    torch.testing.assert_close(plain, hooked(err, rate, found, pos, torch.zeros(1, 3)))  # level: the same action
    # tilted by the estimate: the features it sees are those re-projected into the level camera
    att = torch.tensor([[math.radians(8.0), math.radians(-12.0), math.radians(5.0)]])
    body = rotation_xyz(*att[0].tolist()) @ CAM.rotation()
    e = err * torch.tensor([320 / K[0, 0], 240 / K[1, 1], 1.0]).float()
    x, y, s_a = classical.derotate(e[:, 0], e[:, 1], e[:, 2] + 1.0, body, CAM.rotation())
    level_err = torch.stack([x * K[0, 0] / 320, y * K[1, 1] / 240, s_a - 1.0], -1).float()
    torch.testing.assert_close(hooked(err, rate, found, pos, att), plain_law(cam, level_err, rate, found, pos),
                               rtol=1e-4, atol=1e-5)


@pytest.mark.parametrize("preset", ["realistic", "hard"])
def test_each_preset_gives_the_same_eval_json_for_the_same_seed(tmp_path, preset):
    """The presets' random parts (gusts, burst dropouts, the attitude estimate's noise and bias) all draw from the
    env's seeded generator: the same command twice writes the same eval.json."""
    saved = []
    for run in ("a", "b"):
        run_app("tracking_rl.evaluate", "policy=ibvs", f"preset={preset}", "eval.episodes=3", "env.max_steps=30",
                f"hydra.run.dir={tmp_path / run}")
        saved.append((tmp_path / run / "eval.json").read_bytes())
    assert saved[0] == saved[1]
    assert json.loads(saved[0])["episodes"] == 3


@pytest.mark.parametrize("name", ["pid", "ibvs"])
def test_the_evaluate_app_runs_them_and_the_same_seed_gives_the_same_eval_json(tmp_path, name):
    saved = []
    for run in ("a", "b"):
        run_app("tracking_rl.evaluate", f"policy={name}", "eval.episodes=3", "env.max_steps=30",
                f"hydra.run.dir={tmp_path / run}")
        saved.append(json.loads((tmp_path / run / "eval.json").read_text()))
    assert saved[0] == saved[1]
    assert saved[0]["episodes"] == 3 and saved[0]["lost_rate"] == 0.0 and saved[0]["mean_error"] < 0.3


@pytest.mark.parametrize("override,message", [
    ("controller.pid.x.kp=-1", "controller.pid.x.kp: expected a value >= 0, got -1.0"),
    ("controller.pid.z.kd=-0.1", "controller.pid.z.kd: expected a value >= 0, got -0.1"),
    ("controller.pid.i_limit=-0.5", "controller.pid.i_limit: expected a value >= 0, got -0.5"),
    ("controller.ibvs.gain=-2", "controller.ibvs.gain: expected a value > 0, got -2.0"),
    ("controller.ibvs.gain=0", "controller.ibvs.gain: expected a value > 0, got 0.0"),
    ("policy=pd", "policy: expected one of follow | dodge | pid | ibvs | dodge_kf, got 'pd'"),
])
def test_bad_values_are_rejected_naming_the_key(compose, override, message):
    with pytest.raises(ConfigError) as err:
        validate(compose("policy=pid", override) if not override.startswith("policy") else compose(override))
    assert str(err.value) == message


def test_a_task_without_the_ibvs_state_is_rejected(compose):
    with pytest.raises(ConfigError, match="^task: expected a task with the IBVS state"):
        validate(compose("policy=ibvs", "task=gym", "algo=dqn"))
