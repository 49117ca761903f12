"""``OcclusionRewardTransform``: the IBVS reward (eq. 9) minus a penalty for every step the target is hidden.

"Hidden" is the simulator's truth: ``("truth", "visible")`` of the tracked target (the fraction of it in view and
not behind an occluder) below ``visible_threshold``. The episode goes on through occlusions; it still ends, with
the IBVS ``lost_reward``, when the target's centre leaves the image (``IBVSRewardTransform``, which must come
first; a lost step gets no extra penalty). Writes ``("occlusion", "hidden")`` ``[1]``.
"""
from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torchrl.data import Categorical

from tracking_rl.transforms.base import ChainTransform
from tracking_rl.transforms.detections import ensure_group


def hidden_penalty(visible: torch.Tensor, threshold: float, penalty: float) -> torch.Tensor:
    """``-penalty`` where the visible fraction is below ``threshold``, else 0."""
    return torch.where(visible < threshold, torch.full_like(visible, -penalty), torch.zeros_like(visible))


class OcclusionRewardTransform(ChainTransform):
    def __init__(self, penalty: float = 1.0, visible_threshold: float = 0.5, target_index: int = 0):
        super().__init__(in_keys=["reward", ("truth", "visible")], out_keys=["reward"])
        if penalty < 0:
            raise ValueError(f"task.hidden_penalty: expected a penalty >= 0 (subtracted), got {penalty}")
        if not 0.0 < visible_threshold <= 1.0:
            raise ValueError(f"task.visible_threshold: expected a fraction in (0, 1], got {visible_threshold}")
        self.penalty, self.threshold, self.target_index = float(penalty), float(visible_threshold), target_index

    def transform_observation_spec(self, observation_spec):
        b, dev = observation_spec.shape, observation_spec.device
        ensure_group(observation_spec, "occlusion")["hidden"] = Categorical(2, shape=(*b, 1), dtype=torch.bool, device=dev)
        return observation_spec

    def compute(self, td: TensorDictBase, prev_td: TensorDictBase | None) -> TensorDictBase:
        visible = td.get(("truth", "visible"))[:, self.target_index]
        td.set(("occlusion", "hidden"), (visible < self.threshold).unsqueeze(-1))
        if prev_td is None:
            return td
        extra = hidden_penalty(visible, self.threshold, self.penalty)
        extra = torch.where(td.get(("ibvs", "lost")).squeeze(-1), torch.zeros_like(extra), extra)
        td.set("reward", td.get("reward") + extra.unsqueeze(-1))
        return td
