"""``IBVSRewardTransform``: seed ``drl_ibvs_uav_ddpg_td3_per`` eq. (9), and loss of the target.

``r = 1 - w1 ||[e_x, e_y]_t|| + s2 ||[de_x, de_y]_t|| - w3 |e_a|_t + s4 |de_a|_t - w5 ||[a_x, a_y]_t||`` with
``s2 = sign(||[e_x, e_y]_{t-1}|| - ||[e_x, e_y]_t||) w2`` and ``s4 = sign(|e_a|_{t-1} - |e_a|_t) w4``: the rate
terms reward an error that shrinks and punish one that grows. The action term uses the horizontal velocity
command divided by ``v_max_xy``. When the tracked target's true box centre leaves the image the step's reward
is ``lost_reward`` (the seed's -100) and the episode terminates.
"""
from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torchrl.data import Categorical

from tracking_rl.transforms.base import ChainTransform


def ibvs_reward(error, prev_error, rate, action_xy, w1, w2, w3, w4, w5) -> torch.Tensor:
    """Seed eq. (9) for batched ``error``/``prev_error``/``rate`` ``[..., 3]`` and ``action_xy`` ``[..., 2]``."""
    e_xy, e_xy_prev = error[..., :2].norm(dim=-1), prev_error[..., :2].norm(dim=-1)
    e_a, e_a_prev = error[..., 2].abs(), prev_error[..., 2].abs()
    s2 = torch.sign(e_xy_prev - e_xy) * w2
    s4 = torch.sign(e_a_prev - e_a) * w4
    return 1.0 - w1 * e_xy + s2 * rate[..., :2].norm(dim=-1) - w3 * e_a + s4 * rate[..., 2].abs() - w5 * action_xy.norm(dim=-1)


def target_lost(centre: torch.Tensor, width: int, height: int) -> torch.Tensor:
    """True where the box centre ``[..., 2]`` lies outside the image ``[0, W) x [0, H)``."""
    u, v = centre[..., 0], centre[..., 1]
    return (u < 0) | (u >= width) | (v < 0) | (v >= height) | ~torch.isfinite(u) | ~torch.isfinite(v)


class IBVSRewardTransform(ChainTransform):
    def __init__(self, width: int, height: int, v_max_xy: float, *, w1: float, w2: float, w3: float, w4: float,
                 w5: float, lost_reward: float, target_index: int = 0):
        super().__init__(in_keys=[("ibvs", "error")], out_keys=["reward"])
        self.width, self.height, self.v_max_xy = width, height, v_max_xy
        self.w = (w1, w2, w3, w4, w5)
        self.lost_reward, self.target_index = lost_reward, target_index

    def compute(self, td: TensorDictBase, prev_td: TensorDictBase | None) -> TensorDictBase:
        if prev_td is None:  # after a reset there is no reward to compute
            return td
        error, rate = td.get(("ibvs", "error")), td.get(("ibvs", "rate"))
        prev = prev_td.get(("ibvs", "error"))
        action_xy = td.get(("uav", "command"))[..., :2] / self.v_max_xy
        reward = ibvs_reward(error, prev, rate, action_xy, *self.w)
        lost = target_lost(td.get(("truth", "centre"))[:, self.target_index], self.width, self.height)
        reward = torch.where(lost, torch.full_like(reward, self.lost_reward), reward)
        terminated = td.get("terminated") | lost.unsqueeze(-1)
        td.set("reward", reward.unsqueeze(-1))
        td.set("terminated", terminated)
        td.set("done", td.get("done") | terminated)
        td.set(("ibvs", "lost"), lost.unsqueeze(-1))
        return td

    def transform_observation_spec(self, observation_spec):
        b, dev = observation_spec.shape, observation_spec.device
        observation_spec["ibvs"]["lost"] = Categorical(2, shape=(*b, 1), dtype=torch.bool, device=dev)
        return observation_spec

    def _reset(self, tensordict, tensordict_reset):
        b = tensordict_reset.batch_size
        tensordict_reset.set(("ibvs", "lost"), torch.zeros(*b, 1, dtype=torch.bool, device=tensordict_reset.device))
        return tensordict_reset
