"""``algo.privileged_critic=true`` (issue 27, item 3): the critic of the DDPG family and of PPO also reads the
simulator's truth, ``("privileged", "state")`` (tracking_rl/transforms/privileged.py); the actor never does, so an
evaluation does not depend on it. The DQN family, and the tasks without the state, refuse the key."""
import json

import pytest
import torch
from tensordict.nn import TensorDictModuleBase
from torchrl.envs import Transform

from tracking_rl.agents import make_agent
from tracking_rl.agents.buffers import TRANSITION_KEYS, transition_keys
from tracking_rl.core.config import ConfigError
from tracking_rl.experiment.policies import load_agent
from tracking_rl.experiment.training import train
from tracking_rl.experiment.validate import validate
from tracking_rl.tasks import make_task
from tracking_rl.tasks.ibvs import IBVSTask
from tracking_rl.transforms.ibvs_state import ibvs_errors

from test_ppo import PPO_TINY
from test_train import TINY

PRIVILEGED = ("privileged", "state")
ON = "algo.privileged_critic=true"


def _keys_of(module) -> set:
    """Every in_key of ``module`` and of each TensorDict module inside it."""
    keys = set()
    for m in module.modules():
        if isinstance(m, TensorDictModuleBase):
            keys |= {k if isinstance(k, tuple) else (k,) for k in m.in_keys}
    return keys


def _under_privileged(keys) -> set:
    return {k for k in keys if "privileged" in k}


def _built(compose, *overrides):
    cfg = compose(*overrides)
    validate(cfg)
    env = make_task(cfg).make_env(num_envs=2, seed=0)
    return cfg, env, make_agent(cfg.algo, env)


@pytest.mark.parametrize("algo,task", [("td3", "ibvs"), ("ddpg", "ibvs"), ("ppo", "ibvs"), ("td3", "occlusion")])
def test_the_actor_reads_no_privileged_key_and_the_critic_does(compose, algo, task):
    scene = ["scene=occluders"] if task == "occlusion" else []
    _, env, agent = _built(compose, f"algo={algo}", f"task={task}", *scene, ON)
    assert _under_privileged(_keys_of(agent.actor)) == set()
    assert _under_privileged(_keys_of(agent.policy)) == set()
    assert "observation" in agent.actor.in_keys
    critic = agent.loss.critic_network if algo == "ppo" else (
        agent.loss.qvalue_network if algo == "td3" else agent.loss.value_network)
    assert list(critic.in_keys)[:2] == ["observation", PRIVILEGED]
    width = env.observation_spec["observation"].shape[-1] + env.observation_spec[PRIVILEGED].shape[-1]
    first = next(m for m in critic.modules() if isinstance(m, torch.nn.Linear))
    assert first.in_features == width + (0 if algo == "ppo" else 3)  # DDPG / TD3: the action follows


@pytest.mark.parametrize("algo", ["td3", "ddpg"])
def test_an_update_moves_the_evaluated_actor_on_stored_privileged_transitions(compose, algo):
    """The buffer's transitions hold the privileged state and its next; the loss's actor is the agent's."""
    cfg, env, agent = _built(compose, f"algo={algo}", ON, "optim.batch_size=32")
    agent.init_storage(cfg, env.device)
    torch.manual_seed(0)
    with torch.no_grad():
        agent.learn(env.rollout(20, agent.policy, break_when_any_done=False), 0, 400)  # stored, no update yet
    batch = agent.buffer.sample()
    assert batch.get(PRIVILEGED).shape == (32, 14) == batch.get(("next", *PRIVILEGED)).shape
    before = [p.detach().clone() for p in agent.actor.parameters()]
    logs = agent.update(batch)
    assert "loss_actor" in logs and all(v == v for v in logs.values())
    assert any(not torch.equal(a, b) for a, b in zip(before, agent.actor.parameters()))


def test_the_privileged_state_is_the_truth(compose):
    """On the realistic preset (quadrotor attitude, wind, latency, dropouts, attitude noise): the error is eq. 8 of
    the tracked target's true box, the rate its backward difference (zero after the reset), the rest the env's."""
    cfg, env, agent = _built(compose, "algo=td3", ON, "preset=realistic")
    torch.manual_seed(0)
    td = env.rollout(6, agent.policy, break_when_any_done=False)
    cam, dt = env.base_env.camera, env.base_env.cfg.dt
    state = td.get(PRIVILEGED)
    assert state.shape == (2, 6, 14)
    area = float(cfg.task.desired_area_frac) * cam.width * cam.height
    error = ibvs_errors(td.get(("truth", "boxes"))[..., 0, :], cam.width, cam.height, area)
    torch.testing.assert_close(state[..., 0:3], error)
    assert torch.equal(state[:, 0, 3:6], torch.zeros(2, 3))
    torch.testing.assert_close(state[:, 1:, 3:6], (error[:, 1:] - error[:, :-1]) / dt)
    uav = td.get("uav")
    assert torch.equal(state[..., 6:9], uav.get("attitude")) and uav.get("attitude").abs().max() > 0
    assert torch.equal(state[..., 9:11], uav.get("wind")) and uav.get("wind").abs().max() > 0
    rel = td.get(("targets", "velocity"))[..., 0, :] - uav.get("velocity")[..., :2]
    assert torch.equal(state[..., 11:13], rel)
    assert torch.equal(state[..., 13], uav.get("position")[..., 2])
    # the next state the critic's target reads is the next step's own
    assert torch.equal(td.get(("next", *PRIVILEGED))[:, :-1], state[:, 1:])


class NaNPrivileged(Transform):
    """Overwrites every entry under ``"privileged"`` with NaN, after the whole chain."""

    def _call(self, td):
        group = td.get("privileged")
        for key in list(group.keys()):
            group.set(key, torch.full_like(group.get(key), float("nan")))
        return td

    def _reset(self, td, td_reset):
        return self._call(td_reset)


class NaNPrivilegedTask(IBVSTask):
    def _make_env(self, num_envs, seed):
        return super()._make_env(num_envs, seed).append_transform(NaNPrivileged())


@pytest.mark.parametrize("algo,tiny", [("td3", TINY), ("ppo", PPO_TINY)])
def test_the_evaluation_does_not_read_the_privileged_state(compose, tmp_path, algo, tiny):
    """A TINY privileged run, its final.pt evaluated as the evaluate app rebuilds it, and again on an env whose
    privileged entries are all NaN: the same eval results, to the byte."""
    cfg = compose(f"algo={algo}", ON, *tiny)
    results = train(cfg, tmp_path)
    assert all(v == v for v in results.values() if isinstance(v, float))  # trained without NaN
    agent, cfg = load_agent(tmp_path / "checkpoints" / "final.pt")
    plain, _ = IBVSTask(cfg).evaluate(agent.actor)
    nan, traces = NaNPrivilegedTask(cfg).evaluate(agent.actor)
    assert traces["rollout"].get(PRIVILEGED).isnan().all()
    assert json.dumps(plain, sort_keys=True) == json.dumps(nan, sort_keys=True)


@pytest.mark.parametrize("overrides", [["algo=dddqn", ON], ["algo=dqn", ON, "task=gym"],
                                       ["task=gym", "task.env_id=Pendulum-v1", "algo=td3", ON],
                                       ["task=gym", "task.env_id=Pendulum-v1", "algo=ppo", ON]])
def test_privileged_critic_is_refused_where_there_is_none(compose, overrides):
    with pytest.raises(ConfigError) as err:
        validate(compose(*overrides))
    assert str(err.value).startswith("algo.privileged_critic: expected false") and "\n" not in str(err.value)


@pytest.mark.parametrize("algo", ["td3", "ppo", "dddqn"])
def test_off_by_default_leaves_the_env_and_the_transitions_as_they_were(compose, algo):
    cfg, env, agent = _built(compose, f"algo={algo}")
    assert cfg.algo.privileged_critic is False
    assert "privileged" not in env.observation_spec.keys()
    assert "privileged" not in env.reset().keys()
    assert TRANSITION_KEYS == ("observation", "action", ("next", "observation"), ("next", "reward"),
                               ("next", "done"), ("next", "terminated"))
    assert transition_keys(False) == TRANSITION_KEYS and transition_keys(agent.privileged) == TRANSITION_KEYS
    assert transition_keys(True) == TRANSITION_KEYS + (PRIVILEGED, ("next", *PRIVILEGED))
    assert _under_privileged(_keys_of(agent.loss)) == set()
