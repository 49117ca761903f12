"""``Agent``: what the training loop needs from an algorithm, whatever its family.

An agent has a ``policy`` that explores (for the collector), an ``actor`` that acts greedily (for evaluation),
its TorchRL ``loss`` (which owns the networks and their target copies), one optimizer per parameter group, a
target updater and the exploration module whose schedule the loop steps. ``update(batch)`` is one gradient step.

A family is chosen by the algo config's ``_target_`` (``tracking_rl/core/schema.py``: ``DQNAlgo`` ->
:class:`~tracking_rl.agents.value.ValueAgent`, ``DDPGAlgo`` -> :class:`~tracking_rl.agents.actor_critic.ActorCriticAgent`);
:func:`tracking_rl.agents.make_agent` builds it. A family also says how its action reaches a continuous-action
task (:meth:`Agent.action_adapter`) and checks its own config keys (:meth:`Agent.check`).
"""
from __future__ import annotations

import torch
from omegaconf import DictConfig
from tensordict import TensorDictBase
from torchrl.data import Bounded
from torchrl.envs import EnvBase, Transform
from torchrl.objectives import HardUpdate, SoftUpdate

from tracking_rl.agents.buffers import make_buffer, n_step_postproc, n_step_transitions, transition_keys
from tracking_rl.core import config as C
from tracking_rl.core import schema as S
from tracking_rl.transforms.privileged import STATE as PRIVILEGED_STATE  # the critic's input with algo.privileged_critic


class Agent:
    """The common part of every family: optimizer steps, PER priorities, checkpoints."""

    def __init__(self, cfg: DictConfig, policy, actor, loss, optimizers: dict, exploration):
        self.cfg = cfg
        self.policy, self.actor, self.loss = policy, actor, loss
        self.optimizers, self.exploration = optimizers, exploration
        self.target_updater = target_updater(cfg, loss)
        self.grad_clip = float(cfg.grad_clip)
        self.num_updates = 0

    # ------------------------------------------------------------------ the family's part
    @classmethod
    def from_env(cls, cfg: DictConfig, env: EnvBase) -> "Agent":
        """Build the agent for ``env``'s observation and action specs."""
        raise NotImplementedError

    @staticmethod
    def action_adapter(levels) -> Transform:
        """The transform by which this family's action reaches a task with a continuous (bounded) action;
        ``levels`` is the task's ``action_levels`` (per action axis)."""
        raise NotImplementedError

    @staticmethod
    def check(cfg: DictConfig) -> None:
        """Check the family's keys of ``cfg.algo`` (``ConfigError`` naming the key)."""

    def update(self, batch: TensorDictBase) -> dict[str, float]:
        """One gradient step on ``batch``; returns the losses it computed."""
        raise NotImplementedError

    @property
    def privileged(self) -> bool:
        """``algo.privileged_critic``: whether the critic also reads ``("privileged", "state")``."""
        return bool(self.cfg.privileged_critic)

    # ------------------------------------------------------------------ the family's data
    #: whether the family learns from its own fresh rollouts only (no random warm-up frames, no replay)
    on_policy = False

    #: ``algo.normalize_obs``: the one :class:`~tracking_rl.agents.normalization.RunningNorm`
    #: that every network reading the observation and every target copy of one reads
    #: (:class:`~tracking_rl.agents.normalization.SharedNormInput`, outside their parameters and buffers, so it lives
    #: in the agent's state here); ``from_env`` sets it. ``None``: off
    obs_norm = None

    def init_storage(self, cfg: DictConfig, device) -> None:
        """The data the family learns from; off-policy (this default): ``buffer=``'s replay buffer, sampled
        ``optim.updates_per_batch`` times a batch of ``optim.batch_size`` once ``collector.learning_starts``
        frames are in. With ``algo.n_step`` = n > 1 each collected batch enters it as n-step transitions
        (TorchRL's ``MultiStep``, :func:`~tracking_rl.agents.buffers.n_step_transitions`)."""
        n_step = int(self.cfg.n_step)
        self.multi_step = n_step_postproc(float(self.cfg.gamma), n_step) if n_step > 1 else None
        self.buffer = make_buffer(cfg.buffer, int(cfg.optim.batch_size), device=device)
        self.prioritized = cfg.buffer.kind == "prioritized"
        self.learning_starts = int(cfg.collector.learning_starts)
        self.updates_per_batch = int(cfg.optim.updates_per_batch)

    def learn(self, batch: TensorDictBase, frames: int, total_frames: int) -> dict[str, list[float]]:
        """Learn from a collected ``batch``, ``frames`` frames into a run of ``total_frames``; returns each loss
        of each gradient step. Off-policy: the transitions (n-step ones with ``algo.n_step`` > 1) into the replay
        buffer, then the updates. With ``algo.normalize_obs`` the batch's observations first enter the running
        statistics (also before ``collector.learning_starts``: they count every collected frame), so that this
        batch's updates train the networks on the statistics the next batch is collected with; the buffer keeps
        the raw observations, which the networks normalise as they read them (every stored transition under the
        current statistics)."""
        if self.obs_norm is not None:
            self.obs_norm.update(batch.get("observation"))
        transitions = batch.select(*transition_keys(self.privileged))
        if self.multi_step is not None:
            transitions = n_step_transitions(self.multi_step, transitions)
        self.buffer.extend(transitions.reshape(-1))
        logs: dict[str, list[float]] = {}
        if frames >= self.learning_starts:
            for _ in range(self.updates_per_batch):
                sample = self.buffer.sample()
                for k, v in self.update(sample).items():
                    logs.setdefault(k, []).append(v)
                if self.prioritized:
                    self.buffer.update_tensordict_priority(sample)
        return logs

    def storage_state_dict(self) -> dict | None:
        """The family's data for a full-state checkpoint (the replay buffer; ``None`` for none)."""
        return self.buffer.state_dict()

    def load_storage_state_dict(self, state: dict | None) -> None:
        self.buffer.load_state_dict(state)

    def compile(self) -> None:
        """``optim.compile=true``: ``torch.compile`` each of the family's gradient steps (``COMPILED``: loss,
        backward, clipping and optimizer step in one graph each), as TorchRL's ``sota-implementations`` do. The
        first call of each step compiles it (tens of seconds on a small CPU); later calls run the compiled code."""
        if not self.COMPILED:  # a family that names no step would train eagerly under optim.compile=true, in silence
            raise C.ConfigError(f"optim.compile: expected false for {type(self).__name__}, which has no compiled step")
        for name in self.COMPILED:
            setattr(self, name, torch.compile(getattr(self, name)))

    #: the methods :meth:`compile` wraps
    COMPILED: tuple[str, ...] = ()

    # ------------------------------------------------------------------ shared steps
    def _step(self, names: list[str], loss: torch.Tensor) -> None:
        """Zero every optimizer, back-propagate ``loss``, clip (``algo.grad_clip``; 0: not) and step the optimizers
        ``names``."""
        for opt in self.optimizers.values():
            opt.zero_grad(set_to_none=True)
        loss.backward()
        for name in names:
            opt = self.optimizers[name]
            if self.grad_clip:
                params = [p for g in opt.param_groups for p in g["params"]]
                torch.nn.utils.clip_grad_norm_(params, self.grad_clip)
            opt.step()

    @staticmethod
    def _fresh(batch: TensorDictBase) -> None:
        """A sampled batch may carry the ``td_error`` of an earlier update: the loss writes a fresh one."""
        if "td_error" in batch.keys():
            del batch["td_error"]

    @staticmethod
    def _priorities(batch: TensorDictBase) -> None:
        """TorchRL's losses write the squared TD error; PER (Schaul et al., 2016) prioritises by ``|delta|``."""
        if "td_error" in batch.keys():
            batch.set("td_error", batch.get("td_error").detach().clamp(min=0).sqrt().reshape(batch.shape))

    # ------------------------------------------------------------------ checkpoints
    def policy_state_dict(self) -> dict:
        """What an evaluation needs (``final.pt``, ``best.pt``): the networks with their targets, the policy's
        state, and with ``obs_norm`` (``algo.normalize_obs``) its statistics."""
        state = {"loss": self.loss.state_dict(), "policy": self.policy.state_dict()}
        if self.obs_norm is not None:
            state["obs_norm"] = self.obs_norm.state_dict()
        return state

    def load_policy_state_dict(self, state: dict) -> None:
        self.loss.load_state_dict(state["loss"])
        self.policy.load_state_dict(state["policy"])
        if self.obs_norm is not None:
            self.obs_norm.load_state_dict(state["obs_norm"])

    def state_dict(self) -> dict:
        return {
            **self.policy_state_dict(),
            "optimizers": {k: o.state_dict() for k, o in self.optimizers.items()},
            "num_updates": self.num_updates,
        }

    def load_state_dict(self, state: dict) -> None:
        self.load_policy_state_dict(state)
        for k, o in self.optimizers.items():
            o.load_state_dict(state["optimizers"][k])
        self.num_updates = int(state["num_updates"])


def target_updater(cfg: DictConfig, loss):
    """``algo.target``: Polyak averaging (``soft``, rate ``tau``) or a copy every ``interval`` calls (``hard``)."""
    target = cfg.target
    if target.kind == "soft":
        return SoftUpdate(loss, tau=float(target.tau))
    if target.kind == "hard":
        return HardUpdate(loss, value_network_update_interval=int(target.interval))
    raise C.ConfigError(f"algo.target.kind: expected 'soft' or 'hard', got {target.kind!r}")


def bounded_action_spec(cfg: DictConfig, env: EnvBase) -> Bounded:
    """The env's action spec, which a continuous-action family (``cfg``: its algo node) needs bounded."""
    spec = env.full_action_spec_unbatched["action"]
    if not isinstance(spec, Bounded):
        raise ValueError(f"algo={cfg.name} needs a bounded continuous action; the task gives {type(spec).__name__}")
    return spec


def observation_dim(env: EnvBase, privileged: bool = False) -> int:
    """The length of the task's flat ``observation`` vector; with ``privileged`` (a privileged critic's input) plus
    that of ``("privileged", "state")``."""
    spec = env.observation_spec.get("observation", None)
    if spec is None or spec.ndim - len(env.batch_size) != 1:
        raise ValueError("the task must write a flat 'observation' vector for the agent")
    return int(spec.shape[-1]) + (privileged_dim(env) if privileged else 0)


def privileged_dim(env: EnvBase) -> int:
    """The length of the env's ``("privileged", "state")`` vector."""
    spec = env.observation_spec.get(PRIVILEGED_STATE, None)
    if spec is None or spec.ndim - len(env.batch_size) != 1:
        raise ValueError("algo.privileged_critic: expected an env that writes a flat ('privileged', 'state') vector "
                         "(task=ibvs | occlusion with algo.privileged_critic=true)")
    return int(spec.shape[-1])


def critic_in_keys(privileged: bool) -> list:
    """The observation keys a critic reads: ``observation``, then ``("privileged", "state")`` where privileged."""
    return ["observation"] + ([PRIVILEGED_STATE] if privileged else [])


def check_n_step(cfg: DictConfig) -> None:
    """``algo.n_step``: a positive integer; n > 1 needs ``algo.gamma > 0`` (TorchRL's ``MultiStep``)."""
    C.positive(cfg, "algo.n_step")
    if cfg.algo.n_step > 1:
        C.need(cfg.algo.gamma > 0, "algo.gamma", f"a discount > 0 with algo.n_step={cfg.algo.n_step}", cfg.algo.gamma)


def check_grad_clip(cfg: DictConfig) -> None:
    """``algo.grad_clip``: a gradient norm bound > 0, or 0: no clipping (:meth:`Agent._step`)."""
    bound = C.get(cfg, "algo.grad_clip")
    C.need(bound >= 0, "algo.grad_clip", "a gradient norm bound > 0, or 0 (no clipping)", bound)


def check_common(cfg: DictConfig) -> None:
    """The keys every family has."""
    C.in_unit(cfg, "algo.gamma", what="a discount in [0, 1]")
    C.choice(cfg, "algo.loss_function", S.LOSS_FUNCTIONS)
    check_grad_clip(cfg)
    hidden = C.get(cfg, "algo.hidden")
    C.need(len(hidden) >= 1 and all(h >= 1 for h in hidden), "algo.hidden", "a list of positive layer widths", hidden)
    a = cfg.algo
    C.choice(cfg, "algo.target.kind", S.TARGET_KINDS)
    C.need(0.0 < a.target.tau <= 1.0, "algo.target.tau", "a Polyak rate in (0, 1]", a.target.tau)
    C.positive(cfg, "algo.target.interval")
