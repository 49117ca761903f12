"""``ResidualActionTransform``: the agent's action corrects a fixed law's command (residual RL).

Residual reinforcement learning (Johannink et al., 2019; Silver et al., 2018): the environment receives
``u = clip(u_law(s) + k a, -u_max, u_max)`` per axis, in the env's units (m/s for the UAV), with ``u_law`` a fixed
controller reading the current state (here the ``ibvs`` law, :mod:`tracking_rl.agents.classical`), ``a`` the
agent's action after its own adapter (the DDPG family's ``[-1, 1]`` scaled to m/s, or the DQN family's velocity
grid) and ``k = task.residual_scale``. With ``a = 0`` the agent is the law; the clip is the actuator's saturation,
as the law's own output limits are. The action spec is unchanged (the env's bounds), so exploration noise and the
agent's bounds are those of a plain agent, scaled by ``k`` in what they do to the command.

The law reads the state the step starts from (the keys of the tensordict given to ``step``: the chain's
``("ibvs", ...)`` state and the altitude), so the transform sits in the inverse (action) path, after the agent's
adapter; the applied command is the env's ``("uav", "command")``, which the metrics (``control_effort``) read.
"""
from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torchrl.envs import Transform

from tracking_rl.transforms.scale_action import from_unit


class ResidualActionTransform(Transform):
    def __init__(self, law: TensorDictModuleBase, v_max: tuple[float, float, float], scale: float):
        super().__init__(in_keys_inv=["action"], out_keys_inv=["action"])
        if not 0 < float(scale) <= 1:
            raise ValueError(f"task.residual_scale: expected a factor in (0, 1], got {scale}")
        self.law, self.scale = law, float(scale)
        self.register_buffer("v_max", torch.as_tensor(v_max, dtype=torch.float32).reshape(3))

    def _inv_call(self, tensordict: TensorDictBase) -> TensorDictBase:
        agent = tensordict.get("action")
        v_max = self.v_max.to(agent)
        law_in = tensordict.select(*self.law.in_keys, strict=True).clone(False)
        a_law = self.law(law_in).get("action").to(agent)  # the law writes the normalised [-1, 1] action
        law = from_unit(a_law, -v_max, v_max)  # to m/s as NormalizedActionTransform does
        command = torch.clamp(law + self.scale * agent, -v_max, v_max)
        return tensordict.set("action", command)
