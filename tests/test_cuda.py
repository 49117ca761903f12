"""The GPU path (``device=cuda``): the simulator, the chain, the replay buffer and the agent on the device.

These run only where CUDA exists; elsewhere (this project's CI: 2 cores, no GPU) they are skipped, with the reason.
"""
import json

import pytest
import torch

from tests.test_train import TINY
from tracking_rl.agents import make_agent
from tracking_rl.agents.buffers import TRANSITION_KEYS, make_buffer
from tracking_rl.experiment.training import train
from tracking_rl.tasks import make_env

pytestmark = pytest.mark.skipif(not torch.cuda.is_available(),
                                reason="needs CUDA, and this machine has none (the GPU path is tested where one is)")

RUNS = [("algo=td3",), ("algo=dddqn",), ("algo=per_ddpg",), ("task=occlusion", "scene=occluders"),
        ("algo=dddqn", "perception=classical", "camera=small"), ("task=mot",)]


@pytest.mark.parametrize("algo", ["dddqn", "td3", "per_ddpg"])
def test_agent_and_buffer_live_on_the_device(compose, algo):
    cfg = compose(f"algo={algo}", "device=cuda")
    env = make_env(cfg, num_envs=4)
    agent = make_agent(cfg.algo, env)
    assert all(p.is_cuda for p in agent.loss.parameters())
    buffer = make_buffer(cfg.buffer, 16, device=env.device)
    buffer.extend(env.rollout(8, agent.policy, break_when_any_done=False).select(*TRANSITION_KEYS).reshape(-1))
    batch = buffer.sample()
    assert batch["observation"].is_cuda
    logs = agent.update(batch)
    assert all(isinstance(v, float) for v in logs.values())


@pytest.mark.parametrize("overrides", RUNS, ids=lambda o: " ".join(o))
def test_training_runs_on_the_device(compose, tmp_path, overrides):
    cfg = compose(*overrides, "device=cuda", *TINY)
    results = train(cfg, tmp_path)
    assert json.loads((tmp_path / "eval.json").read_text()) == results
