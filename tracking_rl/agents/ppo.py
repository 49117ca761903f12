"""``PPOAgent``: proximal policy optimisation on a bounded continuous or a categorical action (``algo=ppo``).

PPO (Schulman et al., 2017, arXiv 1707.06347) with the clipped surrogate of its eq. (7): a Gaussian policy squashed by
``tanh`` onto ``[-1, 1]`` (TorchRL's ``TanhNormal``; a state-independent, learned scale), or on a task whose action
is categorical (gymnasium's ``Discrete``: CartPole-v1) a softmax over its actions (``torch.distributions.Categorical``
on the network's logits), and a value network, trained by TorchRL's ``ClipPPOLoss`` on advantages from ``GAE``
(Schulman et al., 2016, arXiv 1506.02438: ``gamma``, ``gae_lambda``). The family owns its data: each collected batch
(``env.num_envs x T`` frames) is the rollout it learns from, ``algo.epochs`` passes of ``algo.minibatches``
minibatches, then discarded. Options: advantage normalisation per minibatch, the learning rate annealed linearly to
zero over the run (``algo.lr_anneal``), the clip range likewise (``algo.clip_anneal``), and an early stop of a
batch's epochs once the approximate KL divergence from the collecting policy exceeds ``algo.target_kl`` (as
Stable-Baselines3 and CleanRL do; ``null``: off). On a continuous action the agent acts in ``[-1, 1]`` per axis;
``NormalizedActionTransform`` scales that to the task's physical bounds. Evaluation takes the distribution's
deterministic action (``tanh`` of the mean; a categorical policy's most probable action). With
``algo.privileged_critic`` the value network reads ``[observation, ("privileged", "state")]`` (GAE also the next
ones the collector writes), the actor the observation.
"""
from __future__ import annotations

import torch
from omegaconf import DictConfig
from tensordict import TensorDictBase
from tensordict.nn import AddStateIndependentNormalScale, TensorDictModule
from torch import nn
from torchrl.data import Categorical
from torchrl.envs import EnvBase
from torchrl.modules import MLP, ProbabilisticActor, TanhNormal, ValueOperator
from torchrl.objectives import ClipPPOLoss
from torchrl.objectives.value import GAE

from tracking_rl.agents.base import Agent, bounded_action_spec, check_grad_clip, critic_in_keys, observation_dim
from tracking_rl.agents.normalization import RunningNorm, SharedNormInput
from tracking_rl.core import config as C
from tracking_rl.transforms.scale_action import NormalizedActionTransform


class NoExploration:
    """PPO explores by sampling its own stochastic policy: no schedule for the loop to step."""

    def step(self, frames: int) -> None:
        pass


class PPOAgent(Agent):
    """The actor (``policy`` samples, ``actor`` is the same module, deterministic at evaluation), the value network,
    one optimizer over both (``"ppo"``), and ``GAE``."""

    on_policy = True

    def __init__(self, cfg, policy, actor, loss, optimizers, advantage):
        self.cfg = cfg
        self.policy, self.actor, self.loss = policy, actor, loss
        self.optimizers, self.exploration = optimizers, NoExploration()
        self.target_updater = None  # no target networks
        self.grad_clip = float(cfg.grad_clip)
        self.num_updates = 0
        self.advantage = advantage
        self.base_lr = float(cfg.lr)
        self.base_clip = float(cfg.clip_epsilon)

    @classmethod
    def from_env(cls, cfg: DictConfig, env: EnvBase) -> "PPOAgent":
        action_spec = env.full_action_spec_unbatched["action"]
        categorical = isinstance(action_spec, Categorical)  # a softmax over the actions, else the tanh Gaussian
        if not categorical:
            action_spec = bounded_action_spec(cfg, env)
        obs_dim, hidden = observation_dim(env), list(cfg.hidden)
        out_dim = int(action_spec.space.n) if categorical else int(action_spec.shape[-1])
        loc = MLP(in_features=obs_dim, out_features=out_dim, num_cells=hidden, activation_class=nn.Tanh)
        last = [m for m in loc.modules() if isinstance(m, nn.Linear)][-1]
        # a near-zero first output: the Gaussian's mean starts mid-range, the softmax near uniform
        nn.init.orthogonal_(last.weight, gain=0.01)
        nn.init.zeros_(last.bias)
        # algo.normalize_obs: one RunningNorm read by the actor and the critic, held by the agent (Agent.obs_norm)
        norm = RunningNorm(obs_dim).to(env.device) if cfg.normalize_obs else None
        if categorical:
            policy_net, params = loc, ["logits"]
            dist = {"distribution_class": torch.distributions.Categorical}
        else:
            scale = AddStateIndependentNormalScale(out_dim, scale_mapping="exp", init_value=float(cfg.init_log_std))
            policy_net, params = nn.Sequential(loc, scale), ["loc", "scale"]
            dist = {"distribution_class": TanhNormal,
                    "distribution_kwargs": {"low": action_spec.space.low, "high": action_spec.space.high}}
        actor = ProbabilisticActor(
            TensorDictModule(policy_net if norm is None else SharedNormInput(norm, policy_net), in_keys=["observation"],
                             out_keys=params),
            in_keys=params, spec=action_spec, return_log_prob=True, **dist,
        )
        privileged = bool(cfg.privileged_critic)  # the value net also reads ("privileged", "state")
        value = MLP(in_features=observation_dim(env, privileged), out_features=1, num_cells=hidden,
                    activation_class=nn.Tanh)  # MLP concatenates its inputs
        critic = ValueOperator(value if norm is None else SharedNormInput(norm, value),
                               in_keys=critic_in_keys(privileged))
        actor, critic = actor.to(env.device), critic.to(env.device)
        loss = ClipPPOLoss(actor, critic, clip_epsilon=float(cfg.clip_epsilon), entropy_bonus=cfg.entropy_coef > 0,
                           entropy_coeff=float(cfg.entropy_coef), critic_coeff=float(cfg.critic_coef),
                           loss_critic_type=cfg.loss_function, normalize_advantage=bool(cfg.normalize_advantage))
        advantage = GAE(gamma=float(cfg.gamma), lmbda=float(cfg.gae_lambda), value_network=critic,
                        average_gae=False, device=env.device)
        optimizers = {"ppo": torch.optim.Adam(loss.parameters(), lr=float(cfg.lr), eps=1e-5)}
        agent = cls(cfg, actor, actor, loss, optimizers, advantage)
        agent.obs_norm = norm
        return agent

    @staticmethod
    def action_adapter(levels) -> NormalizedActionTransform:
        return NormalizedActionTransform()

    @staticmethod
    def check(cfg: DictConfig) -> None:
        C.in_unit(cfg, "algo.gamma", what="a discount in [0, 1]")
        C.in_unit(cfg, "algo.gae_lambda", what="a GAE lambda in [0, 1]")
        C.choice(cfg, "algo.loss_function", ("l1", "l2", "smooth_l1"))
        C.greater_zero(cfg, "algo.lr", "algo.clip_epsilon")
        check_grad_clip(cfg)
        C.at_least_zero(cfg, "algo.entropy_coef", "algo.critic_coef")
        C.positive(cfg, "algo.epochs", "algo.minibatches")
        hidden = C.get(cfg, "algo.hidden")
        C.need(len(hidden) >= 1 and all(h >= 1 for h in hidden), "algo.hidden", "a list of positive layer widths", hidden)
        kl = cfg.algo.target_kl
        C.need(kl is None or kl > 0, "algo.target_kl", "null (no early stop) or a KL divergence > 0", kl)
        C.need(cfg.buffer.kind == "uniform", "buffer", "uniform (the default: algo=ppo learns from its rollouts and "
               "keeps no replay buffer to prioritise)", cfg.buffer.kind)
        fpb = int(cfg.collector.frames_per_batch)
        C.need(fpb % int(cfg.algo.minibatches) == 0, "algo.minibatches",
               f"a divisor of collector.frames_per_batch={fpb} (the rollout splits into equal minibatches)",
               cfg.algo.minibatches)

    # ------------------------------------------------------------------ learning
    def init_storage(self, cfg: DictConfig, device) -> None:
        """None: each rollout is learned from once, then dropped."""

    def storage_state_dict(self) -> None:
        return None

    def load_storage_state_dict(self, state) -> None:
        pass

    def learn(self, batch: TensorDictBase, frames: int, total_frames: int) -> dict[str, list[float]]:
        """Learn from one rollout ``batch`` (``[num_envs, T]``, time last) collected after ``frames`` of
        ``total_frames``: GAE, then ``epochs`` x ``minibatches`` clipped-surrogate steps. ``algo.lr_anneal`` and
        ``algo.clip_anneal``: the rate and the clip range are their configured values times the share of the run not
        collected before this rollout."""
        remaining = max(1.0 - (frames - batch.numel()) / total_frames, 0.0)
        if self.cfg.lr_anneal:
            for group in self.optimizers["ppo"].param_groups:
                self._set_lr(group, self.base_lr * remaining)
        if self.cfg.clip_anneal:  # ClipPPOLoss's clip_epsilon is a buffer, read at every loss call
            self.loss.clip_epsilon.fill_(self.base_clip * remaining)
        with torch.no_grad():
            self.advantage(batch)
        flat = batch.select(*self.loss_keys()).reshape(-1)  # a minibatch copies only what the loss reads
        n, k = flat.numel(), int(self.cfg.minibatches)
        size = n // k
        logs: dict[str, list[float]] = {}
        target_kl = self.cfg.target_kl
        for _ in range(int(self.cfg.epochs)):
            order = torch.randperm(n, device=flat.device)
            stop = False
            for i in range(k):
                out = self.update(flat[order[i * size:(i + 1) * size]])
                for key, value in out.items():
                    logs.setdefault(key, []).append(value)
                if target_kl is not None and out["kl_approx"] > 1.5 * float(target_kl):
                    stop = True
                    break
            if stop:
                break
        if self.obs_norm is not None:  # the next rollout's statistics (RunningNorm: after this one is learned from)
            self.obs_norm.update(batch.get("observation"))
        return logs

    def loss_keys(self) -> list:
        """What ``ClipPPOLoss`` reads of a rollout: the actor's and the critic's inputs, the action, its log-prob
        under the collecting policy, and GAE's advantage and value target."""
        keys = self.loss.tensor_keys
        modules = (self.loss.actor_network, self.loss.critic_network)
        return list(dict.fromkeys([*(k for m in modules for k in m.in_keys), keys.action, keys.sample_log_prob,
                                   keys.advantage, keys.value_target]))

    def update(self, minibatch: TensorDictBase) -> dict[str, float]:
        """One gradient step of the clipped surrogate, the value loss and the entropy bonus on ``minibatch``."""
        out = self._ppo_step(minibatch)
        self.num_updates += 1
        return {key: value.item() for key, value in out.items()}

    COMPILED = ("_ppo_step",)

    def _ppo_step(self, minibatch: TensorDictBase) -> dict[str, torch.Tensor]:
        out = self.loss(minibatch)
        total = out["loss_objective"] + out["loss_critic"]
        logs = {"loss_objective": out["loss_objective"].detach(), "loss_critic": out["loss_critic"].detach()}
        if "loss_entropy" in out.keys():
            total = total + out["loss_entropy"]
            logs["loss_entropy"] = out["loss_entropy"].detach()
        self._step(["ppo"], total)
        logs["kl_approx"] = out["kl_approx"].detach() if "kl_approx" in out.keys() else torch.zeros(())
        return logs

    def compile(self) -> None:
        """``optim.compile=true``, as every family's (:meth:`Agent.compile`: the loss, backward, clipping and Adam's
        step in one compiled call), with the learning rate held in a tensor: ``algo.lr_anneal`` changes it every
        rollout, and a Python float is a constant of the compiled code (a recompilation at every change)."""
        self._tensor_lr = True
        for group in self.optimizers["ppo"].param_groups:
            self._set_lr(group, float(group["lr"]))
        super().compile()

    _tensor_lr = False

    def _set_lr(self, group: dict, lr: float) -> None:
        """Set a parameter group's rate; compiled, in place in its tensor (a checkpoint's float becomes one)."""
        if isinstance(group["lr"], torch.Tensor):
            group["lr"].fill_(lr)
        elif self._tensor_lr:
            group["lr"] = torch.tensor(lr, device=group["params"][0].device)
            # Adam's foreach kernels (CUDA) take a tensor rate only in capturable mode
            group["capturable"] = group["capturable"] or group["params"][0].device.type != "cpu"
        else:
            group["lr"] = lr
