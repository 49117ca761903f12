"""Network builders: MLP trunks, the dueling Q head, deterministic actors and Q critics."""
from __future__ import annotations

import torch
from torch import nn
from torchrl.modules import MLP


def dueling_q(value: torch.Tensor, advantage: torch.Tensor) -> torch.Tensor:
    """Seed ``nisd_yolov8_nis_dddqn_uav_mot`` eq. (5)/(6): ``Q(s, a) = V(s) + (A(s, a) - mean_a' A(s, a'))``.

    Subtracting the mean advantage makes the split into ``V`` and ``A`` identifiable (Wang et al., 2016).
    """
    return value + advantage - advantage.mean(dim=-1, keepdim=True)


class DuelingQNet(nn.Module):
    """A shared trunk, then a value stream ``V(s)`` and an advantage stream ``A(s, .)`` combined by ``dueling_q``."""

    def __init__(self, in_dim: int, num_actions: int, hidden: list[int]):
        super().__init__()
        self.trunk = MLP(in_features=in_dim, out_features=hidden[-1], num_cells=hidden[:-1], activation_class=nn.ReLU,
                         activate_last_layer=True)
        self.value = MLP(in_features=hidden[-1], out_features=1, num_cells=[hidden[-1]], activation_class=nn.ReLU)
        self.advantage = MLP(in_features=hidden[-1], out_features=num_actions, num_cells=[hidden[-1]], activation_class=nn.ReLU)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        h = self.trunk(obs)
        return dueling_q(self.value(h), self.advantage(h))


def q_net(in_dim: int, num_actions: int, hidden: list[int], dueling: bool) -> nn.Module:
    if dueling:
        return DuelingQNet(in_dim, num_actions, hidden)
    return MLP(in_features=in_dim, out_features=num_actions, num_cells=list(hidden), activation_class=nn.ReLU)


class QCritic(nn.Module):
    """``Q(s, a)`` from its inputs concatenated in order: the observation (``obs_dim`` wide, with a privileged
    critic the observation and then the privileged state), then the action (``act_dim``)."""

    def __init__(self, obs_dim: int, act_dim: int, hidden: list[int]):
        super().__init__()
        self.net = MLP(in_features=obs_dim + act_dim, out_features=1, num_cells=list(hidden), activation_class=nn.ReLU)

    def forward(self, *inputs: torch.Tensor) -> torch.Tensor:
        return self.net(torch.cat(inputs, dim=-1))


def actor_trunk(obs_dim: int, act_dim: int, hidden: list[int]) -> nn.Module:
    return MLP(in_features=obs_dim, out_features=act_dim, num_cells=list(hidden), activation_class=nn.ReLU)
