"""What the agents observe, by config: ``task.state_found``, ``task.state_altitude`` and ``task.history`` on the
``ibvs`` and ``occlusion`` tasks (``tracking_rl.transforms.ibvs_state``, ``tracking_rl.transforms.history``)."""
import json

import pytest
import torch
from omegaconf import OmegaConf
from torchrl.envs.utils import check_env_specs

from envs.config import ConfigError
from tests.test_ppo import PPO_TINY
from tests.test_train import TINY
from tracking_rl.agents import classical
from tracking_rl.experiment import checkpoint as ckpt
from tracking_rl.experiment.policies import load_agent
from tracking_rl.experiment.training import train
from tracking_rl.experiment.validate import validate
from tracking_rl.tasks import make_env
from tracking_rl.transforms.ibvs_state import ALTITUDE_SCALE_M

TASKS = {"ibvs": ("task=ibvs",), "occlusion": ("task=occlusion", "scene=occluders")}
BOUNDS = torch.tensor([3.0, 3.0, 1.5])  # env.uav.v_max_xy, v_max_xy, v_max_z: the default action bounds


def width(compose, task: str, *overrides: str) -> int:
    env = make_env(compose(*TASKS[task], *overrides), num_envs=1, seed=0)
    return int(env.observation_spec["observation"].shape[-1])


@pytest.mark.parametrize("task", list(TASKS))
def test_each_switch_widens_the_observation_by_its_entries(compose, task):
    plain = width(compose, task)
    assert width(compose, task, "task.state_found=true") == plain + 1
    assert width(compose, task, "task.state_altitude=true") == plain + 1
    assert width(compose, task, "task.history=3") == plain + 7 * 3
    both = width(compose, task, "task.state_found=true", "task.state_altitude=true", "task.history=2")
    assert both == plain + 2 + 14
    assert width(compose, task, "preset=realistic") == plain + 2 + 2  # roll, pitch, found, altitude


@pytest.mark.parametrize("task", list(TASKS))
def test_the_found_flag_and_the_altitude_are_what_the_laws_read(compose, task):
    """After eq. 8's six entries: the found flag (1.0 / 0.0) and the altitude over ALTITUDE_SCALE_M, the position
    key the classical laws read their depth from; the rest of the observation is unchanged."""
    misses = ("perception.miss_prob=0.4",)
    on = make_env(compose(*TASKS[task], *misses, "task.state_found=true", "task.state_altitude=true"), 4, seed=3)
    off = make_env(compose(*TASKS[task], *misses), 4, seed=3)
    assert classical.IN_KEYS[2:] == [("ibvs", "found"), ("uav", "position")]
    td, ref = on.reset(), off.reset()
    found = []
    for _ in range(6):
        action = on.action_spec.rand()
        td, ref = on.step(td.set("action", action))["next"], off.step(ref.set("action", action))["next"]
        obs = td["observation"]
        assert obs.shape == on.observation_spec["observation"].shape
        assert torch.equal(obs[:, 6], td["ibvs", "found"].squeeze(-1).float())
        torch.testing.assert_close(obs[:, 7], td["uav", "position"][:, 2] / ALTITUDE_SCALE_M, rtol=0, atol=0)
        assert torch.equal(obs[:, :6], ref["observation"][:, :6]) and torch.equal(obs[:, 8:], ref["observation"][:, 6:])
        found.append(obs[:, 6])
    assert set(torch.cat(found).tolist()) == {0.0, 1.0}  # both values seen: the entry is not a constant
    assert 0.5 < float(obs[:, 7].min()) and float(obs[:, 7].max()) < 1.5  # about 1 at the initial 8-12 m


def history_env(compose, task: str, steps: int = 3):
    """A 4-env chain with ``task.history=steps`` and one step of actuation latency (the applied command is the one
    issued a step earlier, so the history's commands are not the agent's actions)."""
    return make_env(compose(*TASKS[task], f"task.history={steps}", "env.uav.action_latency=1",
                            "perception.miss_prob=0.3"), num_envs=4, seed=1)


def expected_frames(trace: list, k: int) -> torch.Tensor:
    """``[B, k, 7]``: per step, the applied command over the bounds and the error and flag it started from."""
    frames = [torch.cat([nxt["uav", "command"] / BOUNDS, prev["ibvs", "error"], prev["ibvs", "found"].float()], -1)
              for prev, nxt in trace[-k:]]
    return torch.stack(frames, 1)


@pytest.mark.parametrize("task", list(TASKS))
def test_the_history_holds_the_last_steps_oldest_first(compose, task):
    env = history_env(compose, task)
    td = env.reset()
    assert td["observation"].shape == env.observation_spec["observation"].shape
    assert torch.equal(td["observation"][:, -21:], torch.zeros(4, 21))  # zero-filled at reset
    trace = []
    for n in range(5):
        action = env.action_spec.rand()
        prev = td.clone().set("action", action)
        nxt = env.step(prev)["next"]
        trace.append((prev, nxt))
        td = nxt
        got = td["observation"][:, -21:].reshape(4, 3, 7)
        k = min(n + 1, 3)
        torch.testing.assert_close(got[:, 3 - k:], expected_frames(trace, k), rtol=0, atol=1e-6)
        assert torch.equal(got[:, :3 - k], torch.zeros(4, 3 - k, 7))
        hist = torch.cat([td["history", "command"], td["history", "error"], td["history", "found"]], -1)
        assert torch.equal(hist, got)
    # applied, not issued: under one step of latency the newest command is the action of the step before
    actions = [prev["action"] for prev, _ in trace]
    torch.testing.assert_close(td["history", "command"][:, -1], actions[-2], rtol=0, atol=1e-6)
    assert not torch.allclose(td["history", "command"][:, -1], actions[-1])
    assert set(td["history", "found"].flatten().tolist()) == {0.0, 1.0}  # misses among the frames


@pytest.mark.parametrize("task", list(TASKS))
def test_a_partial_reset_zeroes_only_the_reset_envs_history(compose, task):
    env = history_env(compose, task)
    td = env.reset()
    for _ in range(4):
        td = env.step(td.set("action", env.action_spec.rand()))["next"]
    before = {k: td["history", k].clone() for k in ("command", "error", "found")}
    obs = td["observation"].clone()
    assert before["command"][1:].abs().sum() > 0
    mask = torch.tensor([[True], [False], [False], [False]])
    out = env.reset(td.clone().set("_reset", mask))
    for key, value in before.items():
        assert torch.equal(out["history", key][0], torch.zeros_like(value[0])), key
        assert torch.equal(out["history", key][1:], value[1:]), key
    assert torch.equal(out["observation"][0, -21:], torch.zeros(21))
    assert torch.equal(out["observation"][1:], obs[1:])
    # and the next step pushes onto the kept frames
    nxt = env.step(out.set("action", env.action_spec.rand()))["next"]
    assert torch.equal(nxt["history", "error"][1:, :2], before["error"][1:, 1:])
    assert torch.equal(nxt["history", "error"][0, :2], torch.zeros(2, 3))


def test_the_history_specs_match_the_data(compose):
    check_env_specs(history_env(compose, "occlusion", steps=2))


@pytest.mark.parametrize("value", ["-1", "1.5"])
@pytest.mark.parametrize("task", list(TASKS))
def test_a_bad_history_is_one_line_naming_the_key(compose, task, value):
    with pytest.raises(ConfigError) as err:
        validate(compose(*TASKS[task], f"task.history={value}"))
    msg = str(err.value)
    assert msg == f"task.history: expected an integer >= 0 (steps; 0: no history), got {value}" and "\n" not in msg


def test_older_checkpoints_get_the_defaults():
    old = {"task": {"name": "occlusion", "state_attitude": True}, "algo": {"_target_": "x"}}
    task = ckpt.upgrade_config(old)["task"]
    assert (task["state_found"], task["state_altitude"], task["history"]) == (False, False, 0)
    assert task["state_attitude"] is True


@pytest.mark.parametrize("algo", ["dddqn", "td3", "ppo"])  # the value, actor-critic and on-policy families
def test_a_tiny_realistic_run_with_history_trains_and_evaluates(compose, tmp_path, algo):
    tiny = PPO_TINY if algo == "ppo" else TINY
    results = train(compose(f"algo={algo}", "preset=realistic", "task.history=2", *tiny), tmp_path)
    saved = json.loads((tmp_path / "eval.json").read_text())
    assert saved == results and saved["episodes"] == 3 and saved["train_frames"] == 400
    payload = ckpt.load(tmp_path / "checkpoints" / "final.pt")
    assert payload["config"]["task"]["history"] == 2 and payload["config"]["task"]["state_altitude"] is True
    cfg = OmegaConf.create(payload["config"])
    cfg.task.history = 0
    with pytest.raises(ValueError, match=r"this evaluation changes task\.history \(2 -> 0\)"):
        load_agent(tmp_path / "checkpoints" / "final.pt", cfg, payload)
