"""Plain-torch reference updates (the update section's yardstick, not library code): TD3, double DQN and PPO."""
from __future__ import annotations

import copy

import torch
from torch import nn
from torchrl.modules import MLP

from tracking_rl.agents.networks import QCritic, actor_trunk, q_net


def _clip(params, bound: float) -> None:
    """``algo.grad_clip`` as the library reads it: a gradient norm bound, 0 for none."""
    if bound:
        torch.nn.utils.clip_grad_norm_(params, bound)


class PlainTD3:
    """The reference for the TD3 update: the same networks (fresh copies of the agent's architecture) updated in
    plain torch, CleanRL-style: a tensor replay of the same transitions, indexed by ``torch.randint``; twin critics,
    target-policy smoothing, a Huber critic loss, the actor and the Polyak targets every ``policy_delay`` updates,
    gradient clipping (``algo.grad_clip``; 0: none), Adam. Nothing of it is in the library: it is only the
    yardstick."""

    def __init__(self, cfg, obs_dim: int, act_dim: int, data: dict):
        hidden = list(cfg.hidden)
        self.cfg, self.data, self.n = cfg, data, 0
        self.actor = actor_trunk(obs_dim, act_dim, hidden)
        self.critics = torch.nn.ModuleList([QCritic(obs_dim, act_dim, hidden) for _ in range(2)])
        self.actor_t, self.critics_t = copy.deepcopy(self.actor), copy.deepcopy(self.critics)
        self.opt_a = torch.optim.Adam(self.actor.parameters(), lr=float(cfg.actor_lr))
        self.opt_c = torch.optim.Adam(self.critics.parameters(), lr=float(cfg.critic_lr))
        self.pairs = list(zip([*self.actor_t.parameters(), *self.critics_t.parameters()],
                              [*self.actor.parameters(), *self.critics.parameters()]))

    def update(self, batch_size: int) -> float:
        cfg, d = self.cfg, self.data
        idx = torch.randint(d["obs"].shape[0], (batch_size,))
        obs, act, nobs, rew, term = d["obs"][idx], d["act"][idx], d["nobs"][idx], d["rew"][idx], d["term"][idx]
        with torch.no_grad():
            noise = (torch.randn_like(act) * float(cfg.policy_noise)).clamp(-float(cfg.noise_clip), float(cfg.noise_clip))
            nact = (torch.tanh(self.actor_t(nobs)) + noise).clamp(-1.0, 1.0)
            q_next = torch.min(self.critics_t[0](nobs, nact), self.critics_t[1](nobs, nact))
            target = rew + float(cfg.gamma) * (1.0 - term) * q_next
        loss_c = sum(torch.nn.functional.smooth_l1_loss(q(obs, act), target) for q in self.critics)
        self.opt_c.zero_grad(set_to_none=True)
        loss_c.backward()
        _clip(self.critics.parameters(), float(cfg.grad_clip))
        self.opt_c.step()
        if self.n % int(cfg.policy_delay) == 0:
            loss_a = -self.critics[0](obs, torch.tanh(self.actor(obs))).mean()
            self.opt_a.zero_grad(set_to_none=True)
            loss_a.backward()
            _clip(self.actor.parameters(), float(cfg.grad_clip))
            self.opt_a.step()
            with torch.no_grad():
                torch._foreach_lerp_([t for t, _ in self.pairs], [s for _, s in self.pairs], float(cfg.target.tau))
        self.n += 1
        return loss_c.item()


class PlainDDQN:
    """The reference for the DQN-family update (double DQN, the dueling head of ``algo=dddqn``): plain torch as
    :class:`PlainTD3`; the target network copied every ``algo.target.interval`` updates."""

    def __init__(self, cfg, obs_dim: int, num_actions: int, data: dict):
        self.cfg, self.data, self.n = cfg, data, 0
        self.q = q_net(obs_dim, num_actions, list(cfg.hidden), bool(cfg.dueling))
        self.q_t = copy.deepcopy(self.q)
        self.opt = torch.optim.Adam(self.q.parameters(), lr=float(cfg.lr))

    def update(self, batch_size: int) -> float:
        cfg, d = self.cfg, self.data
        idx = torch.randint(d["obs"].shape[0], (batch_size,))
        obs, act, nobs, rew, term = d["obs"][idx], d["act"][idx], d["nobs"][idx], d["rew"][idx], d["term"][idx]
        with torch.no_grad():
            best = self.q(nobs).argmax(-1, keepdim=True)
            target = rew + float(cfg.gamma) * (1.0 - term) * self.q_t(nobs).gather(-1, best)
        loss = torch.nn.functional.smooth_l1_loss(self.q(obs).gather(-1, act), target)
        self.opt.zero_grad(set_to_none=True)
        loss.backward()
        _clip(self.q.parameters(), float(cfg.grad_clip))
        self.opt.step()
        self.n += 1
        if self.n % int(cfg.target.interval) == 0:
            self.q_t.load_state_dict(self.q.state_dict())
        return loss.item()


class PlainPPO:
    """The reference for the PPO update (``algo=ppo`` on a bounded action): the same networks (tanh MLPs, a learned
    state-independent log std, a ``tanh`` Gaussian onto the action bounds, a value MLP) updated in plain torch on
    minibatches of a rollout's tensors: the clipped surrogate on per-minibatch normalised advantages, the squared
    value error times ``critic_coef``, one Adam (``eps=1e-5``) over both, the gradient norm clipped
    (``algo.grad_clip``). No entropy bonus (``entropy_coef`` 0, as the IBVS experiments train)."""

    def __init__(self, cfg, obs_dim: int, low: torch.Tensor, high: torch.Tensor, data: dict):
        hidden = list(cfg.hidden)
        self.cfg, self.data = cfg, data
        self.low, self.half = low, (high - low) / 2
        self.actor = MLP(in_features=obs_dim, out_features=low.shape[-1], num_cells=hidden, activation_class=nn.Tanh)
        self.log_std = nn.Parameter(torch.full(low.shape, float(cfg.init_log_std)))
        self.critic = MLP(in_features=obs_dim, out_features=1, num_cells=hidden, activation_class=nn.Tanh)
        self.params = [*self.actor.parameters(), self.log_std, *self.critic.parameters()]
        self.opt = torch.optim.Adam(self.params, lr=float(cfg.lr), eps=1e-5)

    def log_prob(self, obs: torch.Tensor, act: torch.Tensor) -> torch.Tensor:
        """log pi(a | s) of ``a = low + (tanh(u) + 1) (high - low) / 2``, ``u ~ N(mu(s), exp(log_std))``."""
        y = ((act - self.low) / self.half - 1).clamp(-1 + 1e-6, 1 - 1e-6)
        u = torch.atanh(y)
        base = torch.distributions.Normal(self.actor(obs), self.log_std.exp()).log_prob(u)
        return (base - torch.log(self.half * (1 - y.pow(2)))).sum(-1)

    def update(self, batch_size: int) -> float:
        cfg, d = self.cfg, self.data
        idx = torch.randint(d["obs"].shape[0], (batch_size,))
        obs, act, old, adv, target = d["obs"][idx], d["act"][idx], d["logp"][idx], d["adv"][idx], d["target"][idx]
        adv = adv.reshape(-1)  # [batch]: one advantage and one log-prob per frame
        adv = (adv - adv.mean()) / adv.std().clamp_min(1e-6)
        ratio = (self.log_prob(obs, act) - old.reshape(-1)).exp()
        eps = float(cfg.clip_epsilon)
        surrogate = torch.min(ratio * adv, ratio.clamp(1 - eps, 1 + eps) * adv).mean()
        loss = -surrogate + float(cfg.critic_coef) * (self.critic(obs) - target).pow(2).mean()
        self.opt.zero_grad(set_to_none=True)
        loss.backward()
        _clip(self.params, float(cfg.grad_clip))
        self.opt.step()
        return loss.item()
