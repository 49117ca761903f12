"""Adding a task and an algorithm: one module and one YAML file each, nothing else (issue 12).

The test writes, outside the package, ``toy_ext.py`` (a 1-D "drive x to the goal" task as a ``Task`` subclass
with its own TorchRL environment, and an agent: the DQN family's loss on a linear Q function, a ``ValueAgent``
subclass with an update of its own) and two YAML files, ``conf/task/toy.yaml`` and ``conf/algo/toy.yaml``, found
through ``hydra.searchpath``. Then the unchanged ``python -m tracking_rl.train`` trains the toy task with a
built-in algorithm of each family and the toy algorithm on the toy task and on a built-in task.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests import apps  # python -m commands from a fork server of pre-imported libraries (tests/apps.py)

ROOT = Path(__file__).resolve().parents[1]

TOY_MODULE = '''
"""A toy task and a toy algorithm, as a user would write them."""
import torch
from tensordict import TensorDict
from torchrl.data import Bounded, Composite, Unbounded
from torchrl.envs import Compose, EnvBase, InitTracker, RewardSum, TransformedEnv

from tracking_rl.agents.value import ValueAgent
from tracking_rl.core import config as C
from tracking_rl.tasks.base import Task, episode_metrics


class DriveEnv(EnvBase):
    """x' = x + v dt with v in [-1, 1]; reward -|x - goal|; observation x - goal."""

    def __init__(self, num_envs, goal, max_steps, seed):
        super().__init__(batch_size=torch.Size([num_envs]))
        self.goal, self.max_steps = float(goal), int(max_steps)
        self.observation_spec = Composite(observation=Unbounded((num_envs, 1)), shape=(num_envs,))
        self.action_spec = Bounded(-1.0, 1.0, (num_envs, 1))
        self.reward_spec = Unbounded((num_envs, 1))
        self.gen = torch.Generator().manual_seed(int(seed))

    def _reset(self, td=None, **kw):
        n = self.batch_size[0]
        self.x = torch.rand(n, 1, generator=self.gen) * 4 - 2
        self.t = torch.zeros(n, 1, dtype=torch.long)
        return TensorDict(observation=self.x - self.goal, done=torch.zeros(n, 1, dtype=torch.bool),
                          terminated=torch.zeros(n, 1, dtype=torch.bool), batch_size=self.batch_size)

    def _step(self, td):
        self.x = self.x + 0.1 * td["action"]
        self.t = self.t + 1
        done = self.t >= self.max_steps
        return TensorDict(observation=self.x - self.goal, reward=-(self.x - self.goal).abs(), done=done,
                          terminated=torch.zeros_like(done), truncated=done, batch_size=self.batch_size)

    def _set_seed(self, seed):
        self.gen.manual_seed(int(seed or 0))


class ToyTask(Task):
    report_metrics = ("mean_return", "final_distance")

    def check(self):
        C.positive(self.cfg, "task.max_steps")
        C.need(len(self.cfg.task.action_levels) == 1, "task.action_levels", "one level count", self.cfg.task.action_levels)

    def _make_env(self, num_envs, seed):
        t = self.cfg.task
        base = DriveEnv(num_envs, t.goal, t.max_steps, seed)
        return TransformedEnv(base, Compose(self.action_adapter(list(t.action_levels)), RewardSum(), InitTracker()))

    def horizon(self, env):
        return int(self.cfg.task.max_steps)

    def evaluate(self, actor, episodes=None, seed=None):
        td, _ = self.rollout(actor, *self._eval_counts(episodes, seed))
        metrics, traces, alive = episode_metrics(td)
        metrics["final_distance"] = float(td["next", "observation"][:, -1].abs().mean())
        return metrics, traces


class LinearQAgent(ValueAgent):
    """The DQN family's loss on a linear Q function, one Adam step per update, the target copied every call."""

    @classmethod
    def from_env(cls, cfg, env):
        agent = super().from_env(cfg, env)
        agent.updates_seen = 0
        return agent

    def update(self, batch):
        logs = super().update(batch)
        self.updates_seen += 1
        logs["toy_updates"] = float(self.updates_seen)
        return logs
'''

TOY_TASK_YAML = """\
# a user's task: no schema of its own, the class checks its keys
name: toy
_target_: toy_ext.ToyTask
goal: 0.5
max_steps: 20
action_levels: [5]
"""

TOY_ALGO_YAML = """\
# a user's algorithm: the DQN family's keys, its own Agent class
defaults: [/schema/algo/dqn@_here_, _self_]
name: linear_q
_target_: toy_ext.LinearQAgent
hidden: [16]
"""

TINY = ["env.num_envs=4", "collector.total_frames=400", "collector.frames_per_batch=40",
        "collector.init_random_frames=80", "collector.learning_starts=80", "optim.updates_per_batch=2",
        "optim.batch_size=32", "eval.episodes=3", "eval.train_episodes=2", "eval.every_frames=200",
        "checkpointing.every_frames=200", "log.every_batches=2", "progress=false"]


@pytest.fixture(scope="module")
def extension(tmp_path_factory):
    root = tmp_path_factory.mktemp("user_extension")
    (root / "toy_ext.py").write_text(TOY_MODULE)
    (root / "conf" / "task").mkdir(parents=True)
    (root / "conf" / "algo").mkdir(parents=True)
    (root / "conf" / "task" / "toy.yaml").write_text(TOY_TASK_YAML)
    (root / "conf" / "algo" / "linear_q.yaml").write_text(TOY_ALGO_YAML)
    return root


def train(extension: Path, out: Path, *overrides: str) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}  # the one-line errors of a user's run
    env["PYTHONPATH"] = os.pathsep.join([str(extension), os.environ.get("PYTHONPATH", "")])
    return apps.run([sys.executable, "-m", "tracking_rl.train", *overrides, *TINY,
                           f"hydra.searchpath=[file://{extension / 'conf'}]", f"hydra.run.dir={out}"],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)


@pytest.mark.parametrize("overrides", [
    ["task=toy", "algo=td3"],          # the toy task with the actor-critic family: [-1, 1] scaled to the action
    ["task=toy", "algo=dddqn"],        # ... with the value family: a 5-level grid over the same action
    ["task=toy", "algo=linear_q"],     # the toy algorithm on the toy task
    ["algo=linear_q"],                 # the toy algorithm on a built-in task (ibvs, its 5 x 5 x 3 grid)
], ids=lambda o: " ".join(o))
def test_a_task_and_an_algorithm_of_ones_own_train_through_the_unchanged_loop(extension, tmp_path, overrides):
    proc = train(extension, tmp_path, *overrides, *(["env.max_steps=30"] if "task=toy" not in overrides else []))
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "warn" not in (proc.stdout + proc.stderr).lower()
    results = json.loads((tmp_path / "eval.json").read_text())
    assert results["episodes"] == 3 and results["train_frames"] == 400
    if "task=toy" in overrides:
        assert results["mean_episode_steps"] == 20.0 and 0.0 <= results["final_distance"] < 3.0
    rows = (tmp_path / "metrics.csv").read_text()
    if "algo=linear_q" in overrides:
        assert "toy_updates" in rows.splitlines()[0]  # the toy agent's own update ran


def test_a_users_task_still_gets_its_keys_checked(extension, tmp_path):
    proc = train(extension, tmp_path, "task=toy", "algo=td3", "task.max_steps=0")
    assert proc.returncode == 2
    assert "error: task.max_steps: expected a positive integer, got 0" in proc.stderr
    proc = train(extension, tmp_path / "b", "task=toy", "algo=td3", "task._target_=toy_ext.Nope")
    assert proc.returncode == 2 and "task._target_: expected the import path of a Task class" in proc.stderr
