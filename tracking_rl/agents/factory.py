"""Agents: one object per algorithm family with the same face for the training loop.

``make_agent(algo_cfg, env)`` returns an ``Agent`` whose ``policy`` explores (for the collector), whose
``actor`` acts greedily (for evaluation), and whose ``update(batch)`` does one gradient step. The family
is picked by ``algo.family`` alone:

* ``dqn``: DQN (``double: false``), DDQN (``double: true``), DDDQN (``double: true, dueling: true``) on a
  categorical action, TorchRL's ``DQNLoss``, annealed epsilon-greedy exploration.
* ``ddpg``: DDPG (``DDPGLoss``) and TD3 (``algo.td3: true``, ``TD3Loss``: twin critics, target policy
  smoothing, delayed actor and target updates) on a continuous action, Gaussian or Ornstein-Uhlenbeck
  exploration noise.

With a prioritized buffer the losses weight each sample by its importance weight (``priority_weight``,
read automatically by TorchRL's losses) and the agent writes ``|delta|`` back as its new priority.
"""
from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModule, TensorDictSequential
from torchrl.data import Bounded, Categorical
from torchrl.modules import (
    AdditiveGaussianModule,
    EGreedyModule,
    OrnsteinUhlenbeckProcessModule,
    QValueActor,
    TanhModule,
)
from torchrl.objectives import DDPGLoss, DQNLoss, HardUpdate, SoftUpdate, TD3Loss

from tracking_rl.agents.networks import QCritic, actor_trunk, q_net



class Agent:
    def __init__(self, cfg, policy, actor, loss, optimizers, target_updater, exploration):
        self.cfg = cfg
        self.policy, self.actor, self.loss = policy, actor, loss
        self.optimizers, self.target_updater, self.exploration = optimizers, target_updater, exploration
        self.num_updates = 0

    # ------------------------------------------------------------------ one gradient step
    def update(self, batch: TensorDictBase) -> dict[str, float]:
        """One gradient step on ``batch``; returns the losses it computed.

        DQN family and DDPG: one loss, every optimizer stepped, the target networks updated every call.
        TD3 (Fujimoto et al., 2018, and TorchRL's ``sota-implementations/td3``): every call steps the critics;
        only every ``policy_delay``-th call (the first, then every ``policy_delay``) also computes the actor
        loss, steps the actor and updates the target networks (actor and critics; with ``algo.target.kind=hard``
        the copy interval therefore counts these delayed calls). The other calls compute
        the critic loss alone (``TD3Loss.value_loss``), so their logs hold ``loss_value`` only: ``loss_actor``
        is logged on the calls that update the actor, and a log row averages the actor losses of its window.
        With a prioritized buffer every call writes ``|delta|`` of the critic loss back to ``td_error``.
        """
        cfg = self.cfg
        if "td_error" in batch.keys():  # a batch seen before: the loss writes a fresh one
            del batch["td_error"]
        logs = {}
        td3 = cfg.family != "dqn" and cfg.get("td3", False)
        update_targets = True
        if cfg.family == "dqn":
            out = self.loss(batch)
            self._step(["value"], out["loss"])
            logs["loss_value"] = out["loss"].item()
        elif td3 and self.num_updates % int(cfg.policy_delay) != 0:
            # a critic-only step: no actor loss, no actor step, no target update
            value, meta = self.loss.value_loss(batch)
            batch.set(self.loss.tensor_keys.priority, meta["td_error"].detach().max(0)[0])  # as TD3Loss.forward
            self._step(["critic"], value)
            logs["loss_value"] = value.item()
            update_targets = False
        else:
            out = self.loss(batch)
            value = out["loss_qvalue"] if td3 else out["loss_value"]
            # the actor's loss reads the critic through detached parameters, so one backward serves both
            self._step(["critic", "actor"], value + out["loss_actor"])
            logs["loss_value"], logs["loss_actor"] = value.item(), out["loss_actor"].item()
        if "td_error" in batch.keys():
            # TorchRL's losses write the squared TD error; PER (Schaul et al., 2016) prioritises by |delta|
            batch.set("td_error", batch.get("td_error").detach().clamp(min=0).sqrt().reshape(batch.shape))
        if update_targets:
            self.target_updater.step()
        self.num_updates += 1
        return logs

    def _step(self, names: list[str], loss: torch.Tensor) -> None:
        opts = [self.optimizers[n] for n in names]
        for opt in self.optimizers.values():
            opt.zero_grad(set_to_none=True)
        loss.backward()
        for opt in opts:
            if self.cfg.grad_clip:
                params = [p for g in opt.param_groups for p in g["params"]]
                torch.nn.utils.clip_grad_norm_(params, float(self.cfg.grad_clip))
            opt.step()

    # ------------------------------------------------------------------ checkpoints
    def state_dict(self) -> dict:
        return {
            "loss": self.loss.state_dict(),
            "policy": self.policy.state_dict(),
            "optimizers": {k: o.state_dict() for k, o in self.optimizers.items()},
            "num_updates": self.num_updates,
        }

    def load_state_dict(self, state: dict) -> None:
        self.loss.load_state_dict(state["loss"])
        self.policy.load_state_dict(state["policy"])
        for k, o in self.optimizers.items():
            o.load_state_dict(state["optimizers"][k])
        self.num_updates = int(state["num_updates"])


def _target_updater(cfg, loss):
    target = cfg.target
    if target.kind == "soft":
        return SoftUpdate(loss, tau=float(target.tau))
    if target.kind == "hard":
        return HardUpdate(loss, value_network_update_interval=int(target.interval))
    raise ValueError(f"algo.target.kind: expected 'soft' or 'hard', got {target.kind!r}")


def _obs_dim(env) -> int:
    spec = env.observation_spec.get("observation", None)
    if spec is None or spec.ndim - len(env.batch_size) != 1:
        raise ValueError("the task must write a flat 'observation' vector for the agent")
    return int(spec.shape[-1])


def make_agent(cfg, env) -> Agent:
    """Build the agent named by ``cfg`` (an ``algo`` config node) for ``env``'s specs."""
    obs_dim = _obs_dim(env)
    action_spec = env.full_action_spec_unbatched["action"]
    hidden = list(cfg.hidden)
    if cfg.family == "dqn":
        if not isinstance(action_spec, Categorical):
            raise ValueError(
                f"algo={cfg.name} needs a categorical action; the task gives {type(action_spec).__name__} "
                "(set task.discrete_actions=true to act on a grid of velocity commands)"
            )
        net = q_net(obs_dim, int(action_spec.space.n), hidden, bool(cfg.dueling))
        actor = QValueActor(net, in_keys=["observation"], spec=action_spec)
        loss = DQNLoss(actor, delay_value=True, double_dqn=bool(cfg.double), action_space=action_spec,
                       loss_function=cfg.loss_function)
        loss.make_value_estimator(gamma=float(cfg.gamma))
        exploration = EGreedyModule(action_spec, eps_init=float(cfg.eps_init), eps_end=float(cfg.eps_end),
                                    annealing_num_steps=int(cfg.eps_anneal_frames))
        optimizers = {"value": torch.optim.Adam(loss.value_network_params.flatten_keys().values(), lr=float(cfg.lr))}
    else:
        if not isinstance(action_spec, Bounded):
            raise ValueError(f"algo={cfg.name} needs a bounded continuous action; the task gives {type(action_spec).__name__}")
        act_dim = int(action_spec.shape[-1])
        actor = TensorDictSequential(
            TensorDictModule(actor_trunk(obs_dim, act_dim, hidden), in_keys=["observation"], out_keys=["param"]),
            TanhModule(in_keys=["param"], out_keys=["action"], spec=action_spec),
        )
        critic = TensorDictModule(QCritic(obs_dim, act_dim, hidden), in_keys=["observation", "action"],
                                  out_keys=["state_action_value"])
        if cfg.get("td3", False):
            loss = TD3Loss(actor, critic, action_spec=action_spec, num_qvalue_nets=2, policy_noise=float(cfg.policy_noise),
                           noise_clip=float(cfg.noise_clip), loss_function=cfg.loss_function)
            critic_params = loss.qvalue_network_params
        else:
            loss = DDPGLoss(actor, critic, delay_actor=True, delay_value=True, loss_function=cfg.loss_function)
            critic_params = loss.value_network_params
        loss.make_value_estimator(gamma=float(cfg.gamma))
        noise = cfg.noise
        if noise.kind == "gaussian":
            exploration = AdditiveGaussianModule(action_spec, sigma_init=float(noise.sigma_init), sigma_end=float(noise.sigma_end),
                                                 annealing_num_steps=int(noise.anneal_frames), std=float(noise.scale), safe=True)
        elif noise.kind == "ou":
            exploration = OrnsteinUhlenbeckProcessModule(action_spec, eps_init=float(noise.sigma_init), eps_end=float(noise.sigma_end),
                                                         annealing_num_steps=int(noise.anneal_frames), sigma=float(noise.scale),
                                                         theta=float(noise.theta), safe=True)
        else:
            raise ValueError(f"algo.noise.kind: expected 'gaussian' or 'ou', got {noise.kind!r}")
        optimizers = {
            "actor": torch.optim.Adam(loss.actor_network_params.flatten_keys().values(), lr=float(cfg.actor_lr)),
            "critic": torch.optim.Adam(critic_params.flatten_keys().values(), lr=float(cfg.critic_lr)),
        }
    policy = TensorDictSequential(actor, exploration)
    return Agent(cfg, policy, actor, loss, optimizers, _target_updater(cfg, loss), exploration)
