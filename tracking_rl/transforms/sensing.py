"""Sensing between the detector and the state: burst dropouts of whole frames and perception latency.

Both sit after perception (detections, masks, fusion) and before the IBVS state, and act on the whole
``"detections"`` group, whatever the backend wrote into it (``sensing.*``, ``tracking_rl/core/schema.py``). Their
state travels in the tensordict (``("sensing", ...)``), so batched envs with staggered resets need no care.

``BurstDropoutTransform``: a two-state Gilbert-Elliott channel per env. The channel is *good* or *bad*; every
frame it moves good -> bad with probability ``p_enter`` and bad -> good with ``p_exit``. A frame captured in the
bad state loses all its detections with probability ``miss_bad`` (a video-link drop, motion blur, glare); in the
good state nothing is lost here (the detector's own independent misses, ``perception.miss_prob``, still apply).
The chain is stationary from the first frame: at reset the channel is bad with probability
``pi_bad = p_enter / (p_enter + p_exit)``. A bad spell lasts ``L`` frames with ``P(L = l) = (1 - p_exit)^(l-1) p_exit``
(mean ``1 / p_exit``), and a frame's detections are lost with probability ``pi_bad * miss_bad`` overall:
losses come in bursts, unlike independent misses at the same rate. Draws come from the env's generator, and
only when the transform is in the chain (``p_enter > 0``), so a chain without it keeps its random stream.

``AttitudeEstimateTransform``: what the onboard attitude estimator reports, ``("sensing", "attitude")`` ``[3]``
(roll, pitch, yaw in radians, as ``("uav", "attitude")``): the true attitude plus a bias drawn per episode
(``N(0, attitude_bias_deg^2)`` per axis, an uncalibrated IMU) plus white noise per frame
(``N(0, attitude_noise_deg^2)``). A controller may use it to de-rotate image features on a body-fixed camera.
It is written at the frame's capture, so with a perception latency it is delayed with the detections: the
estimate the state is built with belongs to the same frame as the detections. Draws only where a standard
deviation is non-zero.

``DetectionDelayTransform``: the detections the state is built from at frame ``t`` are those of frame ``t - k``
(``sensing.latency = k`` frames: capture, inference and transmission time), and so is the attitude estimate. A
first-in first-out queue of the last ``k`` detection groups (and estimates) lives in ``("sensing", "delay")``
(leaves ``[B, k, ...]``, oldest first). After a reset the queue holds ``k`` empty groups (no valid detection;
a zero attitude): the pipeline has seen nothing of the new episode yet.

Randomised (``env.randomize``, the training env only): each env draws its own parameters at its resets, from the
env's generator, and keeps them in the tensordict for the episode (the partial-reset merge keeps the others'):
``env.randomize.latency = [k_lo, k_hi]`` gives env ``i`` a latency ``k_i`` uniform over the integers in
``[k_lo, k_hi]`` (``("sensing", "latency")`` ``[1]``): the queue holds ``k_hi`` frames and env ``i`` reads the
one ``k_i`` frames old (``k_i = 0``: the frame itself); ``env.randomize.dropout.*`` give it its own channel
rates ``("sensing", "dropout")`` ``[3]`` (``p_enter, p_exit, miss_bad``, each uniform in its range, the
preset's value where the range is null), drawn before the channel's first state. Without ranges the stages draw
nothing more and write neither key.
"""
from __future__ import annotations

import math

import torch
from tensordict import TensorDictBase
from torchrl.data import Categorical, Composite, Unbounded

from tracking_rl.transforms.base import ChainTransform
from tracking_rl.transforms.detections import ensure_group


def _leaf_keys(group) -> list:
    return list(group.keys(include_nested=True, leaves_only=True))


def _tuple(key) -> tuple:
    return (key,) if isinstance(key, str) else tuple(key)


def _drop(value: torch.Tensor, lost: torch.Tensor) -> torch.Tensor:
    """``value`` with the rows of ``lost`` (``[B]`` bool) emptied: zeros, ``False``."""
    keep = ~lost.view(-1, *([1] * (value.ndim - 1)))
    return value & keep if value.dtype == torch.bool else value * keep.to(value.dtype)


def _uniform(gen, n: int, low: float, high: float, device) -> torch.Tensor:
    return low + (high - low) * torch.rand(n, generator=gen, device=device)


class BurstDropoutTransform(ChainTransform):
    """Writes ``("sensing", "bad")`` ``[1]`` (the channel's state at this frame) and empties the ``"detections"``
    group of the frames it loses. ``ranges``: ``{name: (low, high)}`` for the rates drawn per env at reset
    (``env.randomize.dropout``; the others keep their value), then also ``("sensing", "dropout")`` ``[3]``."""

    RATES = ("p_enter", "p_exit", "miss_bad")

    def __init__(self, p_enter: float, p_exit: float, miss_bad: float = 1.0, ranges: dict | None = None):
        super().__init__(in_keys=[("detections", "valid")], out_keys=[("sensing", "bad")])
        for name, p in (("p_enter", p_enter), ("p_exit", p_exit), ("miss_bad", miss_bad)):
            if not 0.0 <= p <= 1.0:
                raise ValueError(f"sensing.dropout.{name}: expected a probability in [0, 1], got {p}")
        if p_enter > 0 and p_exit <= 0:
            raise ValueError(f"sensing.dropout.p_exit: expected a probability in (0, 1] when p_enter > 0 (else the "
                             f"channel never leaves the bad state), got {p_exit}")
        self.p_enter, self.p_exit, self.miss_bad = float(p_enter), float(p_exit), float(miss_bad)
        self.ranges = {k: tuple(map(float, v)) for k, v in (ranges or {}).items() if v is not None} or None
        if self.ranges and self.ranges.get("p_enter", (0.0, self.p_enter))[1] > 0 and "p_exit" not in self.ranges \
                and self.p_exit <= 0:
            raise ValueError(f"sensing.dropout.p_exit: expected a probability in (0, 1] with env.randomize.dropout."
                             f"p_enter={list(self.ranges['p_enter'])} (else the channel never leaves the bad state), "
                             f"got {p_exit}")

    @property
    def pi_bad(self) -> float:
        """The stationary probability of the bad state."""
        return self.p_enter / (self.p_enter + self.p_exit) if self.p_enter > 0 else 0.0

    def transform_observation_spec(self, observation_spec):
        b, dev = observation_spec.shape, observation_spec.device
        group = ensure_group(observation_spec, "sensing")
        group["bad"] = Categorical(2, shape=(*b, 1), dtype=torch.bool, device=dev)
        if self.ranges is not None:
            group["dropout"] = Unbounded(shape=(*b, 3), device=dev)
        return observation_spec

    def _rates(self, td: TensorDictBase, prev_td: TensorDictBase | None, n: int, dev):
        """``(p_enter, p_exit, miss_bad, pi_bad)``: the fixed floats, or ``[B]`` tensors drawn at reset (``ranges``)."""
        if self.ranges is None:
            return self.p_enter, self.p_exit, self.miss_bad, self.pi_bad
        if prev_td is None:
            rates = torch.stack([_uniform(self.generator, n, *self.ranges[k], dev) if k in self.ranges
                                 else torch.full((n,), getattr(self, k), device=dev) for k in self.RATES], -1)
        else:
            rates = prev_td.get(("sensing", "dropout"))
        td.set(("sensing", "dropout"), rates)
        p_enter, p_exit, miss_bad = rates.unbind(-1)
        pi_bad = torch.where(p_enter > 0, p_enter / (p_enter + p_exit).clamp(min=1e-12), torch.zeros_like(p_enter))
        return p_enter, p_exit, miss_bad, pi_bad

    def compute(self, td: TensorDictBase, prev_td: TensorDictBase | None) -> TensorDictBase:
        gen, det = self.generator, td.get("detections")
        n, dev = det.batch_size[0], det.device
        p_enter, p_exit, miss_bad, pi_bad = self._rates(td, prev_td, n, dev)
        u = torch.rand(n, 2, generator=gen, device=dev)
        if prev_td is None:
            bad = u[:, 0] < pi_bad
        else:
            was = prev_td.get(("sensing", "bad")).squeeze(-1)
            bad = torch.where(was, u[:, 0] >= p_exit, u[:, 0] < p_enter)
        lost = bad & (u[:, 1] < miss_bad)
        for key in _leaf_keys(det):
            det.set(key, _drop(det.get(key), lost))
        td.set(("sensing", "bad"), bad.unsqueeze(-1))
        return td


class AttitudeEstimateTransform(ChainTransform):
    """Writes ``("sensing", "attitude")`` ``[3]`` and, with a bias, ``("sensing", "attitude_bias")`` ``[3]``."""

    def __init__(self, noise_deg: float = 0.0, bias_deg: float = 0.0):
        super().__init__(in_keys=[("uav", "attitude")], out_keys=[("sensing", "attitude")])
        for name, v in (("attitude_noise_deg", noise_deg), ("attitude_bias_deg", bias_deg)):
            if not v >= 0:
                raise ValueError(f"sensing.{name}: expected a standard deviation >= 0 (degrees), got {v}")
        self.noise, self.bias = math.radians(noise_deg), math.radians(bias_deg)

    def transform_observation_spec(self, observation_spec):
        b, dev = observation_spec.shape, observation_spec.device
        group = ensure_group(observation_spec, "sensing")
        group["attitude"] = Unbounded(shape=(*b, 3), device=dev)
        if self.bias > 0:
            group["attitude_bias"] = Unbounded(shape=(*b, 3), device=dev)
        return observation_spec

    def compute(self, td: TensorDictBase, prev_td: TensorDictBase | None) -> TensorDictBase:
        att = td.get(("uav", "attitude"))
        estimate = att
        if self.bias > 0:
            bias = (self.bias * torch.randn(att.shape, generator=self.generator, device=att.device) if prev_td is None
                    else prev_td.get(("sensing", "attitude_bias")))
            td.set(("sensing", "attitude_bias"), bias)
            estimate = estimate + bias
        if self.noise > 0:
            estimate = estimate + self.noise * torch.randn(att.shape, generator=self.generator, device=att.device)
        td.set(("sensing", "attitude"), estimate.clone() if estimate is att else estimate)
        return td


class DetectionDelayTransform(ChainTransform):
    """Replaces the ``"detections"`` group by the one of ``latency`` frames ago; the queue is ``("sensing", "delay")``.

    ``latency_range = (k_lo, k_hi)`` (``env.randomize.latency``): each env draws its latency in it at reset
    (``("sensing", "latency")`` ``[1]``), over a queue of ``k_hi`` frames; ``latency`` is then unused."""

    def __init__(self, latency: int, latency_range: tuple[int, int] | None = None):
        super().__init__(in_keys=[("detections", "valid")], out_keys=[("sensing", "delay")])
        if latency_range is not None:
            lo, latency = (int(k) for k in latency_range)
            if not 0 <= lo <= latency:
                raise ValueError(f"env.randomize.latency: expected [low, high] integers with 0 <= low <= high, got "
                                 f"{list(latency_range)}")
            latency_range = (lo, latency)
        if not isinstance(latency, int) or latency < 1:
            raise ValueError(f"sensing.latency: expected an integer >= 1 frame for a delay stage, got {latency!r}")
        self.latency, self.latency_range = latency, latency_range
        self._keys: list | None = None

    def transform_observation_spec(self, observation_spec):
        b, dev = observation_spec.shape, observation_spec.device
        queue = Composite(shape=b, device=dev)
        self._keys = [("detections", *_tuple(k)) for k in _leaf_keys(observation_spec["detections"])]
        if ("sensing", "attitude") in observation_spec.keys(include_nested=True):
            self._keys.append(("sensing", "attitude"))
        for key in self._keys:
            leaf = observation_spec[key]
            shape = (*b, self.latency, *leaf.shape[len(b):])
            queue[key] = Unbounded(shape=shape, dtype=leaf.dtype, device=dev)
        group = ensure_group(observation_spec, "sensing")
        group["delay"] = queue
        if self.latency_range is not None:
            group["latency"] = Unbounded(shape=(*b, 1), dtype=torch.long, device=dev)
        return observation_spec

    def _read_index(self, td: TensorDictBase, prev_td: TensorDictBase | None, n: int, dev) -> torch.Tensor | None:
        """Where each env reads in ``[queue, now]`` (``latency - k_i``), or ``None`` with one fixed latency."""
        if self.latency_range is None:
            return None
        if prev_td is None:
            lo, hi = self.latency_range
            k = torch.randint(lo, hi + 1, (n, 1), generator=self.generator, device=dev)
        else:
            k = prev_td.get(("sensing", "latency"))
        td.set(("sensing", "latency"), k)
        return self.latency - k.squeeze(-1)

    def compute(self, td: TensorDictBase, prev_td: TensorDictBase | None) -> TensorDictBase:
        if self._keys is None:  # outside an env: the detections (and the estimate) the tensordict holds
            self._keys = [("detections", *_tuple(k)) for k in _leaf_keys(td.get("detections"))]
            if ("sensing", "attitude") in td.keys(include_nested=True):
                self._keys.append(("sensing", "attitude"))
        queue = None if prev_td is None else prev_td.get(("sensing", "delay"), None)
        new_queue = {}
        first = td.get(self._keys[0])
        index = self._read_index(td, prev_td, first.shape[0], first.device)
        for key in self._keys:
            now = td.get(key)
            old = (torch.zeros(now.shape[0], self.latency, *now.shape[1:], dtype=now.dtype, device=now.device)
                   if queue is None else queue.get(key))
            frames = torch.cat([old, now.unsqueeze(1)], dim=1)  # oldest first, then this frame
            td.set(key, old[:, 0] if index is None else frames[torch.arange(now.shape[0], device=now.device), index])
            new_queue[key] = frames[:, 1:]
        for key, value in new_queue.items():
            td.set(("sensing", "delay", *key), value)
        return td


def sensing_transforms(sensing, randomize=None) -> list:
    """The stages ``sensing`` asks for, in capture order: the attitude estimate, the dropout channel, then the delay.

    The estimate is always there (the truth, drawing nothing, when its deviations are 0); the others only when on.
    ``randomize`` (``envs.config.RandomizeConfig``, the training env's; ``None``: fixed values): its ``latency``
    range replaces ``sensing.latency`` (a delay stage when its high end is >= 1), its ``dropout`` ranges the
    channel's rates (a dropout stage whenever one is set)."""
    stages = [AttitudeEstimateTransform(float(sensing.attitude_noise_deg), float(sensing.attitude_bias_deg))]
    d = sensing.dropout
    ranges = {k: getattr(randomize.dropout, k) for k in BurstDropoutTransform.RATES} if randomize is not None else {}
    ranges = {k: v for k, v in ranges.items() if v is not None}
    if d.p_enter > 0 or ranges:
        stages.append(BurstDropoutTransform(float(d.p_enter), float(d.p_exit), float(d.miss_bad), ranges=ranges))
    k_range = None if randomize is None else randomize.latency
    if k_range is not None:
        if int(k_range[1]) > 0:
            stages.append(DetectionDelayTransform(int(k_range[1]), latency_range=tuple(k_range)))
    elif int(sensing.latency) > 0:
        stages.append(DetectionDelayTransform(int(sensing.latency)))
    return stages
