"""``ActorCriticAgent``: the DDPG family on a bounded continuous action (``algo=ddpg | td3 | per_ddpg``).

A deterministic actor (``tanh`` onto the action bounds) and a Q critic with target copies. DDPG (Lillicrap et
al., 2016) uses TorchRL's ``DDPGLoss``; TD3 (``algo.td3: true``, Fujimoto et al., 2018) its ``TD3Loss``: twin
critics, target policy smoothing (``policy_noise``, ``noise_clip``) and delayed actor and target updates
(``policy_delay``). ``critic_warmup``: the first updates step the critic alone (a critic burn-in, for a
residual agent that starts as the law it corrects, ``zero_init``). Exploration adds Gaussian or
Ornstein-Uhlenbeck noise (``algo.noise``); with ``algo.noise.scale_range`` the Gaussian std is drawn per environment
and episode (``tracking_rl.agents.exploration``). ``algo.n_step``: the critic's target is the n-step return,
``sum_{i<k} gamma^i r_{t+i} + gamma^k (1 - terminated) Q'(s_{t+k}, pi'(s_{t+k}))``, ``k <= n`` cut at a done
(``tracking_rl.agents.buffers.n_step_transitions``; the losses' ``TD0Estimator`` reads ``k`` from
``steps_to_next_obs``). With ``algo.privileged_critic`` the critics read
``[observation, ("privileged", "state"), action]`` (the simulator's truth, ``tracking_rl.transforms.privileged``;
the replay buffer stores it and its next), the actor the observation alone. ``algo.normalize_obs``: the actor
and the critics (and their targets) read the observation over running statistics, a privileged critic the
privileged state as it is (``tracking_rl.agents.normalization``). The agent acts in ``[-1, 1]`` per
axis; ``NormalizedActionTransform`` scales that to the task's physical bounds.
"""
from __future__ import annotations

import torch
from torch import nn
from omegaconf import DictConfig
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModule, TensorDictSequential
from torchrl.data import Bounded
from torchrl.envs import EnvBase
from torchrl.modules import (
    AdditiveGaussianModule,
    OrnsteinUhlenbeckProcessModule,
    TanhModule,
)
from torchrl.objectives import DDPGLoss, TD3Loss

from tracking_rl.agents.base import (
    PRIVILEGED_STATE,
    Agent,
    bounded_action_spec,
    check_common,
    check_n_step,
    critic_in_keys,
    observation_dim,
)
from tracking_rl.agents.exploration import PerEnvGaussianModule
from tracking_rl.agents.networks import QCritic, actor_trunk
from tracking_rl.agents.normalization import RunningNorm, SharedNormInput
from tracking_rl.core import config as C
from tracking_rl.core import schema as S
from tracking_rl.transforms.scale_action import NormalizedActionTransform


class ActorCriticAgent(Agent):
    """Actor, critic(s), their targets and exploration noise; two optimizers, ``"actor"`` and ``"critic"``.

    ``policy_delay``: the actor and the target networks are updated on every ``policy_delay``-th call (the
    first, then every ``policy_delay``); 1 for DDPG, ``algo.policy_delay`` for TD3. ``critic_warmup``: the number
    of first calls that step the critic alone (the targets still follow on the delayed ones).
    """

    def __init__(self, cfg, policy, actor, loss, optimizers, exploration, *, policy_delay: int, value_key: str,
                 critic_loss, critic_warmup: int = 0):
        super().__init__(cfg, policy, actor, loss, optimizers, exploration)
        self.policy_delay, self.value_key, self.critic_loss = int(policy_delay), value_key, critic_loss
        self.critic_warmup = int(critic_warmup)

    @classmethod
    def from_env(cls, cfg: DictConfig, env: EnvBase) -> "ActorCriticAgent":
        action_spec = bounded_action_spec(cfg, env)
        obs_dim, act_dim, hidden = observation_dim(env), int(action_spec.shape[-1]), list(cfg.hidden)
        trunk = actor_trunk(obs_dim, act_dim, hidden)
        if cfg.zero_init:  # tanh(0) = 0, the middle of the [-1, 1] action (NormalizedActionTransform: 0 m/s)
            last = [m for m in trunk.modules() if isinstance(m, nn.Linear)][-1]
            nn.init.zeros_(last.weight)
            nn.init.zeros_(last.bias)
        # algo.normalize_obs: one norm read by the actor, the critic(s) and their targets (outside their weights)
        norm = RunningNorm(obs_dim).to(env.device) if cfg.normalize_obs else None
        actor = TensorDictSequential(
            TensorDictModule(trunk if norm is None else SharedNormInput(norm, trunk), in_keys=["observation"],
                             out_keys=["param"]),
            TanhModule(in_keys=["param"], out_keys=["action"], spec=action_spec),
        )
        privileged = bool(cfg.privileged_critic)  # the critic also reads ("privileged", "state")
        q = QCritic(observation_dim(env, privileged), act_dim, hidden)
        critic = TensorDictModule(q if norm is None else SharedNormInput(norm, q),  # the observation only
                                  in_keys=critic_in_keys(privileged) + ["action"], out_keys=["state_action_value"])
        actor, critic = actor.to(env.device), critic.to(env.device)  # before the loss copies them into targets
        if cfg.td3:
            loss = TD3Loss(td3_actor(actor, privileged), critic, action_spec=action_spec, num_qvalue_nets=2,
                           policy_noise=float(cfg.policy_noise), noise_clip=float(cfg.noise_clip),
                           loss_function=cfg.loss_function)
            critic_params, delay, value_key = loss.qvalue_network_params, int(cfg.policy_delay), "loss_qvalue"
            critic_loss = td3_critic_loss
        else:
            loss = DDPGLoss(actor, critic, delay_actor=True, delay_value=True, loss_function=cfg.loss_function)
            critic_params, delay, value_key = loss.value_network_params, 1, "loss_value"
            critic_loss = ddpg_critic_loss
        loss.make_value_estimator(gamma=float(cfg.gamma))
        exploration = exploration_noise(cfg.noise, action_spec)
        optimizers = {
            "actor": torch.optim.Adam(loss.actor_network_params.flatten_keys().values(), lr=float(cfg.actor_lr)),
            "critic": torch.optim.Adam(critic_params.flatten_keys().values(), lr=float(cfg.critic_lr)),
        }
        agent = cls(cfg, TensorDictSequential(actor, exploration), actor, loss, optimizers, exploration,
                    policy_delay=delay, value_key=value_key, critic_loss=critic_loss,
                    critic_warmup=int(cfg.critic_warmup))
        agent.obs_norm = norm
        return agent

    @staticmethod
    def action_adapter(levels) -> NormalizedActionTransform:
        return NormalizedActionTransform()

    @staticmethod
    def check(cfg: DictConfig) -> None:
        check_common(cfg)
        C.greater_zero(cfg, "algo.actor_lr", "algo.critic_lr")
        C.at_least_zero(cfg, "algo.policy_noise", "algo.noise_clip", "algo.noise.scale", "algo.noise.sigma_init",
                        "algo.noise.sigma_end", "algo.noise.anneal_frames", "algo.noise.theta")
        C.positive(cfg, "algo.policy_delay")
        C.at_least_zero(cfg, "algo.critic_warmup")
        C.choice(cfg, "algo.noise.kind", S.NOISE_KINDS)
        check_n_step(cfg)
        scale_range = C.get(cfg, "algo.noise.scale_range")
        if scale_range is not None:
            C.pair(cfg, "algo.noise.scale_range", low=0.0)
            C.need(cfg.algo.noise.kind == "gaussian", "algo.noise.scale_range", "null with algo.noise.kind="
                   f"{cfg.algo.noise.kind} (per-env scales are drawn for the gaussian noise only)", scale_range)

    def update(self, batch: TensorDictBase) -> dict[str, float]:
        """One critic step; on a delayed call (every ``policy_delay``-th) also the actor step and the target update.

        As TorchRL's ``sota-implementations/td3``: a critic-only call computes the critic loss alone
        (``value_loss``), so its log holds ``loss_value`` only. On the delayed calls the actor's loss reads the
        critic through detached parameters, so one backward serves both. With ``algo.target.kind=hard`` the copy
        interval counts the delayed calls. A prioritized buffer gets ``|delta|`` of the critic loss every call.
        During the first ``critic_warmup`` calls every call is critic-only (the targets still follow).
        """
        self._fresh(batch)
        delayed = self.num_updates % self.policy_delay == 0
        if delayed and self.num_updates >= self.critic_warmup:
            value, actor = self._both_step(batch)
            logs = {"loss_value": value.item(), "loss_actor": actor.item()}
        else:
            logs = {"loss_value": self._critic_step(batch).item()}
        self._priorities(batch)
        if delayed:
            self.target_updater.step()
        self.num_updates += 1
        return logs

    COMPILED = ("_both_step", "_critic_step")

    def _both_step(self, batch: TensorDictBase) -> tuple[torch.Tensor, torch.Tensor]:
        out = self.loss(batch)
        value, actor = out[self.value_key], out["loss_actor"]
        self._step(["critic", "actor"], value + actor)
        return value.detach(), actor.detach()

    def _critic_step(self, batch: TensorDictBase) -> torch.Tensor:
        value = self.critic_loss(self.loss, batch)
        self._step(["critic"], value)
        return value.detach()


def td3_actor(actor: TensorDictSequential, privileged: bool) -> TensorDictSequential:
    """The actor as ``TD3Loss`` gets it. Its losses hand the critics only what they select of the actor's
    in_keys and outputs (DDPGLoss keeps the critic's other keys, TD3Loss does not), so for a privileged critic the
    privileged state passes through it unchanged; the agent's ``actor`` (evaluation) and ``policy`` (collection)
    are ``actor`` itself, whose in_keys hold the observation alone. The parameters are ``actor``'s."""
    if not privileged:
        return actor
    return TensorDictSequential(TensorDictModule(nn.Identity(), in_keys=[PRIVILEGED_STATE], out_keys=[PRIVILEGED_STATE]),
                                actor)


def td3_critic_loss(loss: TD3Loss, batch: TensorDictBase) -> torch.Tensor:
    """TD3's critic loss alone (``TD3Loss.value_loss``), with the priority written as ``TD3Loss.forward`` does."""
    value, meta = loss.value_loss(batch)
    batch.set(loss.tensor_keys.priority, meta["td_error"].detach().max(0)[0])
    return value


def ddpg_critic_loss(loss: DDPGLoss, batch: TensorDictBase) -> torch.Tensor:
    """DDPG's critic loss alone (``DDPGLoss.loss_value``, which writes the priority itself, as its forward does);
    only called during ``algo.critic_warmup``."""
    value, _ = loss.loss_value(batch)
    return value


def exploration_noise(noise: DictConfig, action_spec: Bounded):
    """``algo.noise``: Gaussian or Ornstein-Uhlenbeck noise on the actor's action, annealed over ``anneal_frames``
    (the factor ``sigma_init -> sigma_end``). Gaussian: std ``scale``, or with ``scale_range`` a std per
    environment drawn from ``U[low, high]`` at the start of each of its episodes (:class:`PerEnvGaussianModule`)."""
    scale_range = noise.scale_range
    if noise.kind == "gaussian" and scale_range is not None:
        low, high = (float(v) for v in scale_range)
        return PerEnvGaussianModule(action_spec, low, high, sigma_init=float(noise.sigma_init),
                                    sigma_end=float(noise.sigma_end), annealing_num_steps=int(noise.anneal_frames))
    if noise.kind == "gaussian":
        return AdditiveGaussianModule(action_spec, sigma_init=float(noise.sigma_init), sigma_end=float(noise.sigma_end),
                                      annealing_num_steps=int(noise.anneal_frames), std=float(noise.scale), safe=True)
    if noise.kind == "ou":
        return OrnsteinUhlenbeckProcessModule(action_spec, eps_init=float(noise.sigma_init), eps_end=float(noise.sigma_end),
                                              annealing_num_steps=int(noise.anneal_frames), sigma=float(noise.scale),
                                              theta=float(noise.theta), safe=True)
    raise C.ConfigError(f"algo.noise.kind: expected 'gaussian' or 'ou', got {noise.kind!r}")
