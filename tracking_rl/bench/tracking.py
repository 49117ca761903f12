"""The ``tracking`` section: a whole ``Tracker.step`` with ByteTrack's rules and with a Q-network agent."""
from __future__ import annotations

import torch

from tracking_rl.bench.synthetic import synthetic_detections
from tracking_rl.bench.timing import _rate, _timed
from tracking_rl.agents.networks import q_net
from tracking_rl.mot.policy import OBS_DIM, QPolicy, encode
from tracking_rl.tracking import ByteTrackPolicy, ByteTrackTracker, Tracker, run_tracker
from tracking_rl.tracking.policy import DECISION_KINDS

TRACK_TARGETS = (10, 30, 100)


class _TimedPolicy:
    """A policy whose ``decide`` calls are timed (seconds in ``self.timers["decide_s"]``), for the agent's share."""

    def __init__(self, policy):
        self.policy, self.timers = policy, {"decide_s": 0.0}
        self.tracker_config = getattr(policy, "tracker_config", None)
        self.decide = _timed(policy.decide, self.timers, "decide_s")


def cloned_q_policy(sequences, steps: int, seed: int = 0):
    """``(policy, name)``: ``QPolicy`` (``tracking_rl.mot.policy``) over the
    DDDQN network the agents use (``q_net(19, 2, [128, 128], dueling=True)``: trunk 19-128-128, V and A
    heads), float32, fitted for ``steps`` Adam steps to ByteTrack's decisions on ``sequences`` (behaviour
    cloning, the arg-max of Q as the class), so that its track table is as large as a sensible agent's; an
    untrained network tends to keep or drop everything, which would time a different table."""
    name = "tracking_rl.mot.policy.QPolicy"
    records = []
    for dets in sequences:
        run_tracker(ByteTrackTracker(1920, 1080), dets, records=records)
    data = {}
    for kind in DECISION_KINDS:
        x = torch.cat([encode(kind, r[kind].features) for r in records])
        y = torch.cat([torch.from_numpy(r[kind].actions) for r in records])  # the tracker's records are numpy
        data[kind] = (x, y)
    g = torch.Generator().manual_seed(seed)
    torch.manual_seed(seed)
    net = q_net(OBS_DIM, 2, [128, 128], True)
    opt = torch.optim.Adam(net.parameters(), lr=3e-3)
    for _ in range(steps):  # a third of each batch from each kind (they are far from balanced)
        batch = [(x[i], y[i]) for x, y in data.values() if len(y)
                 for i in [torch.randint(len(y), (128,), generator=g)]]
        loss = torch.nn.functional.cross_entropy(net(torch.cat([b[0] for b in batch])),
                                                 torch.cat([b[1] for b in batch]))
        opt.zero_grad()
        loss.backward()
        opt.step()
    net.eval()
    return QPolicy(net), name


def _play(tracker, dets):
    """Mean per frame over one pass of ``dets``: decisions per kind, tracks in the table, rows of output."""
    tracker.reset()
    counts = dict.fromkeys(DECISION_KINDS, 0)
    tracks = 0
    records = []
    for boxes, scores in dets:
        res = tracker.step(boxes, scores)
        records.append(res.record)
        for kind in DECISION_KINDS:
            counts[kind] += len(res.record[kind])
        tracks += len(tracker.tracks)
    tracker.reset()
    return {kind: c / len(dets) for kind, c in counts.items()}, tracks / len(dets), records


def bench_tracking(min_time: float, quick: bool) -> dict:
    """Per target count: a whole ``Tracker.step`` (prediction, association, features, the policy's
    decisions, updates) with ByteTrack's rules and with the Q-network agent, on :func:`synthetic_detections`."""
    frames = 30 if quick else 200
    sequences = {n: synthetic_detections(n, frames, seed=n) for n in TRACK_TARGETS}
    agent, agent_name = cloned_q_policy(list(sequences.values()), steps=30 if quick else 300)
    rules = ByteTrackPolicy()
    report = {}
    for n, dets in sequences.items():
        row = {"detections_per_frame": sum(len(s) for _, s in dets) / len(dets)}
        for key, policy in (("bytetrack", rules), ("q_agent", agent)):
            timed = _TimedPolicy(policy)
            tracker = Tracker(1920, 1080, timed, config=rules.tracker_config)
            decisions, tracks, records = _play(tracker, dets)
            state = {"k": 0}

            def step(tracker=tracker, dets=dets, state=state):
                if state["k"] == len(dets):
                    tracker.reset()
                    state["k"] = 0
                tracker.step(*dets[state["k"]])
                state["k"] += 1

            timed.timers["decide_s"] = 0.0
            r = _rate(step, 1, min_time)
            calls = r["calls"]
            out = {"frames_per_s": r["per_s"], "ms_per_frame": 1000.0 / r["per_s"],
                   "decide_ms_per_frame": 1000.0 * timed.timers["decide_s"] / calls,
                   "tracker_ms_per_frame": 1000.0 * (r["seconds"] - timed.timers["decide_s"]) / calls,
                   "tracks_per_frame": tracks, "decisions_per_frame": decisions}
            if key == "q_agent":
                same = total = 0
                for rec in records:
                    for kind in DECISION_KINDS:
                        if len(rec[kind]):
                            same += int((rules.decide(kind, rec[kind].features) == rec[kind].actions).sum())
                            total += len(rec[kind])
                out["policy"] = agent_name
                out["agrees_with_bytetrack"] = same / max(total, 1)
            row[key] = out
        row["frames_per_s"], row["ms_per_frame"] = row["bytetrack"]["frames_per_s"], row["bytetrack"]["ms_per_frame"]
        report[str(n)] = row
    return report
