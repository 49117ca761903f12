"""``ValueAgent``: the DQN family on a categorical action (``algo=dqn | ddqn | dddqn``).

DQN (Mnih et al., 2015: a target network), DDQN (``double: true``: the online network picks the next action, the
target network values it) and DDDQN (``double: true, dueling: true``: the dueling head,
``tracking_rl.agents.networks.DuelingQNet``), all with TorchRL's ``DQNLoss`` and annealed epsilon-greedy
exploration. On a task with a continuous action the agent acts on a grid of commands
(``DiscreteVelocityTransform``, ``task.action_levels`` per axis). ``algo.n_step``: the target is the n-step
return ``sum_{i<k} gamma^i r_{t+i} + gamma^k (1 - terminated) max_a Q'(s_{t+k}, a)``, ``k <= n`` cut at a done
(``tracking_rl.agents.buffers.n_step_transitions``; ``DQNLoss``'s ``TD0Estimator`` reads ``k`` from
``steps_to_next_obs``). ``algo.normalize_obs``: the Q network (and its target) reads the observation over running
statistics (``tracking_rl.agents.normalization``).
"""
from __future__ import annotations

import torch
from omegaconf import DictConfig
from tensordict import TensorDictBase
from tensordict.nn import TensorDictSequential
from torchrl.data import Categorical
from torchrl.envs import EnvBase
from torchrl.modules import EGreedyModule, QValueActor
from torchrl.objectives import DQNLoss

from tracking_rl.agents.base import Agent, check_common, check_n_step, observation_dim
from tracking_rl.agents.networks import q_net
from tracking_rl.agents.normalization import RunningNorm, SharedNormInput
from tracking_rl.core import config as C
from tracking_rl.transforms.discrete_action import DiscreteVelocityTransform


class ValueAgent(Agent):
    """A Q network, its target copy and epsilon-greedy exploration; one optimizer, ``"value"``."""

    @classmethod
    def from_env(cls, cfg: DictConfig, env: EnvBase) -> "ValueAgent":
        action_spec = env.full_action_spec_unbatched["action"]
        if not isinstance(action_spec, Categorical):
            raise ValueError(
                f"algo={cfg.name} needs a categorical action; the task gives {type(action_spec).__name__} "
                "(set task.discrete_actions=true to act on a grid of velocity commands)"
            )
        obs_dim = observation_dim(env)
        net = q_net(obs_dim, int(action_spec.space.n), list(cfg.hidden), bool(cfg.dueling)).to(env.device)
        norm = RunningNorm(obs_dim).to(env.device) if cfg.normalize_obs else None
        if norm is not None:  # the Q network and its target read the one norm (outside their weights)
            net = SharedNormInput(norm, net)
        actor = QValueActor(net, in_keys=["observation"], spec=action_spec)
        loss = DQNLoss(actor, delay_value=True, double_dqn=bool(cfg.double), action_space=action_spec,
                       loss_function=cfg.loss_function)
        loss.make_value_estimator(gamma=float(cfg.gamma))
        exploration = EGreedyModule(action_spec, eps_init=float(cfg.eps_init), eps_end=float(cfg.eps_end),
                                    annealing_num_steps=int(cfg.eps_anneal_frames))
        optimizers = {"value": torch.optim.Adam(loss.value_network_params.flatten_keys().values(), lr=float(cfg.lr))}
        agent = cls(cfg, TensorDictSequential(actor, exploration), actor, loss, optimizers, exploration)
        agent.obs_norm = norm
        return agent

    @staticmethod
    def action_adapter(levels) -> DiscreteVelocityTransform:
        return DiscreteVelocityTransform(levels)

    @staticmethod
    def check(cfg: DictConfig) -> None:
        check_common(cfg)
        C.greater_zero(cfg, "algo.lr")
        C.in_unit(cfg, "algo.eps_init", "algo.eps_end", what="a probability in [0, 1]")
        C.at_least_zero(cfg, "algo.eps_anneal_frames")
        check_n_step(cfg)
        privileged = cfg.algo.privileged_critic
        C.need(not privileged, "algo.privileged_critic", f"false for algo={cfg.algo.name} (the DQN family's Q network "
               "is its policy: there is no separate critic to give the privileged state)", privileged)

    COMPILED = ("_value_step",)

    def _value_step(self, batch: TensorDictBase) -> torch.Tensor:
        loss = self.loss(batch)["loss"]
        self._step(["value"], loss)
        return loss.detach()

    def update(self, batch: TensorDictBase) -> dict[str, float]:
        """One step of the TD loss; the target network follows ``algo.target`` (a copy every ``interval``
        updates by default). With a prioritized buffer ``|delta|`` goes back to ``td_error``."""
        self._fresh(batch)
        loss = self._value_step(batch)
        self._priorities(batch)
        self.target_updater.step()
        self.num_updates += 1
        return {"loss_value": loss.item()}
