"""``tracking_rl.tasks.gymnasium.UAVTrackingGymEnv`` (gymnasium id ``TrackingRL/IBVS-v0``) over the real TorchRL chain."""
import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import tracking_rl.tasks  # noqa: F401  (registers TrackingRL/IBVS-v0)
from tracking_rl.tasks.gymnasium import ENV_ID, UAVTrackingGymEnv

# gymnasium's own advice, not API violations: the action is a physical velocity (m/s, not [-1, 1]) and the
# IBVS state is unbounded (box jitter and false positives can put a box partly outside the image)
_ADVICE = (r".*symmetric and normalized space", r".*Box observation space (minimum|maximum) value is")


@pytest.fixture(scope="module")
def env():
    e = gymnasium.make(ENV_ID)
    yield e
    e.close()


def rollout(env, seed, actions):
    obs, _ = env.reset(seed=seed)
    out = [obs]
    rewards = []
    for a in actions:
        obs, r, term, trunc, _ = env.step(a)
        out.append(obs)
        rewards.append(r)
        if term or trunc:
            break
    return np.stack(out), np.array(rewards)


def test_registered_and_reimport_does_not_warn():
    import importlib

    assert ENV_ID in gymnasium.registry
    assert gymnasium.registry[ENV_ID].entry_point == "tracking_rl.tasks.gymnasium:UAVTrackingGymEnv"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        importlib.reload(tracking_rl.tasks)


def test_check_env_passes(env):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for msg in _ADVICE:
            warnings.filterwarnings("ignore", message=msg)
        check_env(env.unwrapped)


def test_spaces(env):
    u = env.unwrapped
    assert isinstance(u, UAVTrackingGymEnv)
    assert u.observation_space.shape == (6,) and u.observation_space.dtype == np.float32
    assert u.action_space.shape == (3,) and u.action_space.dtype == np.float32
    np.testing.assert_allclose(u.action_space.high, [3.0, 3.0, 1.5])
    np.testing.assert_allclose(u.action_space.low, [-3.0, -3.0, -1.5])
    obs, info = env.reset(seed=0)
    assert obs.shape == (6,) and obs.dtype == np.float32
    np.testing.assert_array_equal(obs[3:], 0.0)  # no rate right after a reset
    assert info["step"] == 0 and info["found"] and not info["lost"]


def test_same_seed_same_trajectory_different_seed_differs(env):
    rng = np.random.default_rng(0)
    actions = rng.uniform(env.action_space.low, env.action_space.high, size=(30, 3)).astype(np.float32)
    o1, r1 = rollout(env, 7, actions)
    o2, r2 = rollout(env, 7, actions)
    o3, r3 = rollout(env, 8, actions)
    assert len(o1) > 5
    np.testing.assert_array_equal(o1, o2)
    np.testing.assert_array_equal(r1, r2)
    assert o1[0].tolist() != o3[0].tolist()
    n = min(len(o1), len(o3))
    assert not np.allclose(o1[:n], o3[:n])


def test_matches_the_torchrl_chain():
    """The wrapper's numbers are the chain's: one env of make_env with the same seed and actions."""
    import torch
    from torchrl.envs.utils import step_mdp

    from tracking_rl.tasks.gymnasium import compose_config
    from tracking_rl.tasks import make_env

    genv = UAVTrackingGymEnv(seed=3)
    chain = make_env(compose_config([]), num_envs=1, seed=3)
    obs, _ = genv.reset()
    td = chain.reset()
    np.testing.assert_array_equal(obs, td["observation"][0].numpy())
    for k in range(5):
        a = np.array([0.5, -0.3, 0.1 * k], dtype=np.float32)
        obs, r, *_ = genv.step(a)
        td["action"] = (torch.from_numpy(a) / torch.tensor([3.0, 3.0, 1.5]))[None]  # the agents' [-1, 1] action
        td = chain.step(td)
        assert torch.allclose(td["next", "uav", "command"][0], torch.from_numpy(a))
        np.testing.assert_array_equal(obs, td["next", "observation"][0].numpy())
        assert r == pytest.approx(float(td["next", "reward"]))
        td = step_mdp(td)
    genv.close()


@pytest.mark.parametrize("bad", [[10.0, 0.0, 0.0], [0.0, 0.0, -2.0], [np.nan, 0.0, 0.0], [0.0, 0.0]])
def test_bad_action_raises_value_error(env, bad):
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(np.array(bad, dtype=np.float32))


def test_hovering_loses_a_moving_target():
    # the target moves at exactly 1 m/s in a straight line; the UAV hovers (zero command) 8-12 m up with a
    # 90-degree view, so the target's centre leaves the image within ~25 m (250 steps) of travel
    e = gymnasium.make(ENV_ID, overrides=["scene=moving", "scene.targets.speed=[1.0,1.0]", "env.max_steps=1000"])
    assert e.unwrapped.max_steps == 1000
    for seed in (0, 1, 2):
        e.reset(seed=seed)
        for step in range(1, 1001):
            obs, reward, terminated, truncated, info = e.step(np.zeros(3, dtype=np.float32))
            if terminated or truncated:
                break
        assert terminated and not truncated, f"seed {seed}: still tracked after {step} steps"
        assert reward == -100.0
        assert info["lost"] and step < 400
    e.close()


def test_truncates_at_max_steps():
    e = gymnasium.make(ENV_ID, overrides=["scene=static", "env.max_steps=5", "env.uav.init_offset=0.0"])
    e.reset(seed=0)
    flags = [e.step(np.zeros(3, dtype=np.float32))[2:4] for _ in range(5)]
    assert flags[:4] == [(False, False)] * 4
    assert flags[4] == (False, True)
    e.close()


def test_the_config_algo_does_not_change_the_env_and_other_tasks_are_rejected():
    # the wrapper always feeds the velocity command the actor-critic way: algo=dddqn gives the same env
    a, b = UAVTrackingGymEnv(overrides=["algo=dddqn"], seed=4), UAVTrackingGymEnv(overrides=["algo=td3"], seed=4)
    assert a.action_space == b.action_space
    oa, ob = rollout(a, 4, [np.full(3, 0.5, np.float32)] * 3), rollout(b, 4, [np.full(3, 0.5, np.float32)] * 3)
    np.testing.assert_array_equal(oa[0], ob[0])
    np.testing.assert_array_equal(oa[1], ob[1])
    a.close(), b.close()
    with pytest.raises(ValueError, match="task: UAVTrackingGymEnv wraps"):
        UAVTrackingGymEnv(overrides=["task=gym"])
    with pytest.raises(ValueError, match="render_mode"):
        UAVTrackingGymEnv(render_mode="human")
