"""``MOTDecisionEnv``: the tracker's life-cycle decisions as a TorchRL environment, one decision per step.

Each of the ``num_envs`` copies plays one :class:`~tracking_rl.data.sequence.Sequence` at a time through its
own :class:`~tracking_rl.tracking.tracker.Tracker`, driven by ``Tracker.decisions`` (the generator form of
``Tracker.step``). A step answers the pending decision row; when a kind's batch is answered it goes to the
tracker, which moves on to the next batch or the next frame. Frames with no decision (no tracks and no
detections) pass without a step. An episode is one sequence: it ends (``terminated``) with the last decision
of its last frame, and the copy starts the next sequence of its source.

* ``observation`` ``[B, OBS_DIM]``: :func:`~tracking_rl.mot.policy.encode` of the pending row;
* ``action``: ``Categorical(2)``, the row's action (``tracking_rl.tracking.policy``: 0 keeps, 1 discards); any
  other value (negative, > 1, fractional, NaN) raises ``ValueError`` naming the copies and values
  (:func:`~tracking_rl.transforms.discrete_action.check_categorical_action`);
* ``reward``: :class:`~tracking_rl.mot.rewards.RewardBook` (per-frame ground-truth matching at IoU >= 0.5);
* ``("mot", "kind")``: index of the row's kind in ``DECISION_KINDS``; ``("mot", "sequence")`` the sequence
  index in the source.

Only the tracker bookkeeping runs per copy in Python (each copy has its own variable-size track table); the
decision rows, features and rewards are computed batch-wise per frame.

This is where the two data types meet: the tracker, its pending decisions, the encoded observations and the
reward bookkeeping are numpy; a step turns the pending rows into the ``observation`` tensor once, and the
agent's ``action`` tensor into numpy once, after checking it (the tracker checks the numpy actions it is
sent, as it does any policy's).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from tracking_rl.mot.policy import OBS_DIM, encode_numpy
from tracking_rl.mot.rewards import RewardBook, RewardConfig
from tracking_rl.data.sequence import Sequence
from tracking_rl.tracking.policy import DECISION_KINDS, ConstantPolicy
from tracking_rl.tracking.tracker import Tracker, TrackerConfig
from tracking_rl.transforms.discrete_action import check_categorical_action


@dataclass
class _Play:
    """One copy's position: the sequence, its tracker and frame generator, the pending batch (numpy, as the
    tracker yields it), its encoded rows ``obs`` (float32 ``[n, OBS_DIM]``) and the row to answer next."""

    index: int
    sequence: Sequence
    frames: list
    tracker: Tracker
    book: RewardBook
    cameras: list = field(default_factory=list)  # per frame: the camera transform or None (cmc=truth)
    frame: int = 0
    gen: object = None
    pending: object = None
    obs: np.ndarray | None = None
    row: int = 0
    actions: list = field(default_factory=list)
    rewards: list = field(default_factory=list)


class MOTDecisionEnv(EnvBase):
    """``num_envs`` copies; ``next_sequence(i)`` gives the ``i``-th sequence of the source (a stream
    counter shared by the copies, so the run is a function of the seed); ``tracker_config`` the association."""

    def __init__(self, next_sequence: Callable[[int], Sequence], num_envs: int = 1,
                 *, tracker_config: TrackerConfig, reward: RewardConfig,
                 max_empty_sequences: int = 100, device="cpu"):
        super().__init__(batch_size=torch.Size([int(num_envs)]), device=device)
        self.next_sequence = next_sequence
        self.tracker_config = tracker_config
        self.reward_cfg = reward
        self.max_empty_sequences = int(max_empty_sequences)
        self._counter = 0
        self._plays: list[_Play | None] = [None] * int(num_envs)
        b = self.batch_size
        self.observation_spec = Composite(
            observation=Unbounded(shape=(*b, OBS_DIM), dtype=torch.float32, device=device),
            mot=Composite(kind=Unbounded(shape=(*b,), dtype=torch.int64, device=device),
                          sequence=Unbounded(shape=(*b,), dtype=torch.int64, device=device), shape=b),
            shape=b)
        self.action_spec = Categorical(2, shape=b, dtype=torch.int64, device=device)
        self.reward_spec = Unbounded(shape=(*b, 1), device=device)
        done = Categorical(2, shape=(*b, 1), dtype=torch.bool, device=device)
        self.done_spec = Composite(done=done, terminated=done.clone(), truncated=done.clone(), shape=b)

    # ------------------------------------------------------------------ sequences and frames
    def _set_seed(self, seed: int | None) -> None:
        """The source is indexed from ``seed`` on: the ``i``-th sequence played is ``next_sequence(seed + i)``."""
        self._counter = 0 if seed is None else int(seed)

    def _start(self) -> _Play:
        for _ in range(self.max_empty_sequences):
            index = self._counter
            self._counter += 1
            seq = self.next_sequence(index)
            tracker = Tracker(seq.width, seq.height, ConstantPolicy(), config=self.tracker_config)
            play = _Play(index, seq, seq.frame_detections(), tracker, RewardBook(seq.gt, seq.num_frames, self.reward_cfg),
                         cameras=seq.frame_cameras())
            if self._advance(play):
                return play
        raise RuntimeError(f"MOTDecisionEnv: {self.max_empty_sequences} sequences in a row had no decision "
                           "to make (no detections at all): check the detection source")

    def _begin_batch(self, play: _Play, pending) -> None:
        play.pending, play.row, play.actions, play.rewards = pending, 0, [], []
        play.obs = encode_numpy(pending.kind, pending.features)

    def _advance(self, play: _Play, actions=None) -> bool:
        """Send ``actions`` for the pending batch (or start the sequence) and move to the next pending batch;
        False when the sequence is over."""
        while True:
            try:
                if play.gen is None:
                    if play.frame >= play.sequence.num_frames:
                        return False
                    play.frame += 1
                    boxes, scores = play.frames[play.frame - 1]
                    play.book.begin_frame(play.frame, boxes)
                    play.gen = play.tracker.decisions(boxes, scores, camera=play.cameras[play.frame - 1])
                    pending = next(play.gen)
                else:
                    pending = play.gen.send(np.array(actions, np.int64))
                    actions = None
                self._begin_batch(play, pending)
                return True
            except StopIteration as stop:
                play.book.end_frame(stop.value.record)
                play.gen = None

    def _observation(self) -> TensorDict:
        obs = torch.from_numpy(np.stack([p.obs[p.row] for p in self._plays]))
        kind = torch.tensor([DECISION_KINDS.index(p.pending.kind) for p in self._plays], dtype=torch.int64)
        seq = torch.tensor([p.index for p in self._plays], dtype=torch.int64)
        return TensorDict({"observation": obs, "mot": {"kind": kind, "sequence": seq}}, batch_size=self.batch_size,
                          device=self.device)

    # ------------------------------------------------------------------ EnvBase API
    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        mask = torch.ones(self.batch_size, dtype=torch.bool)
        if tensordict is not None and "_reset" in tensordict:
            mask = tensordict.get("_reset").reshape(self.batch_size).cpu()
        for b in mask.nonzero().flatten().tolist():
            self._plays[b] = self._start()
        out = self._observation()
        zeros = torch.zeros(*self.batch_size, 1, dtype=torch.bool, device=self.device)
        out.update({"done": zeros, "terminated": zeros.clone(), "truncated": zeros.clone()})
        return out

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        # the agent's tensor, checked once, as numpy from here on
        action = check_categorical_action(tensordict.get("action").reshape(-1), 2, what="MOTDecisionEnv: action",
                                          detail=" (0 keeps, 1 discards)").cpu().numpy()
        reward = np.zeros((*self.batch_size, 1), np.float32)
        done = np.zeros((*self.batch_size, 1), bool)
        for b, play in enumerate(self._plays):
            play.actions.append(int(action[b]))
            p = play.pending
            k = slice(play.row, play.row + 1)
            r = play.book.rewards(p.kind, p.track_id[k], p.det_index[k], action[b:b + 1], p.track_box[k])
            reward[b, 0] = r[0]
            play.row += 1
            if play.row == len(p.features) and not self._advance(play, play.actions):
                done[b, 0] = True
                play.obs, play.row = np.zeros((1, OBS_DIM), np.float32), 0  # placeholder until the reset
        out = self._observation()
        done = torch.from_numpy(done).to(self.device)
        out.update({"reward": torch.from_numpy(reward).to(self.device), "done": done, "terminated": done,
                    "truncated": torch.zeros_like(done)})
        return out
