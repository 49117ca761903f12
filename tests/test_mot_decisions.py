"""The MOT agent's pieces: observation encoding, eq. (10)-(11) and Algorithm 2, ground-truth labels and rewards."""

import itertools

import numpy as np
import pytest
import torch

from tracking_rl.agents.networks import q_net
from tracking_rl.data.tracks import Tracks
from tracking_rl.mot.policy import (
    ACCEPT,
    OBS_DIM,
    Fusion,
    QPolicy,
    accept,
    encode,
    encode_numpy,
    fusion_score,
    tracking_confidence,
)
from tracking_rl.mot.rewards import (
    RewardBook,
    RewardConfig,
    label_detections,
    matched_rewards,
    unmatched_detection_rewards,
    unmatched_track_rewards,
)
from tracking_rl.tracking import features as F
from tracking_rl.tracking.association import box_iou
from tracking_rl.tracking.policy import MATCHED, UNMATCHED_DETECTION, UNMATCHED_TRACK


# ---------------------------------------------------------------------------------------------- encoding
def test_encode_layout_and_kind_one_hot():
    x = np.zeros((2, F.NUM_FEATURES))
    x[:, F.TRACK_AGE] = [0.0, np.e - 1]
    x[:, F.DET_SCORE] = 0.7
    x[:, F.STAGE] = 3
    obs = encode_numpy(UNMATCHED_TRACK, x)
    assert obs.shape == (2, OBS_DIM) and obs.dtype == np.float32
    assert obs[:, F.TRACK_AGE].tolist() == pytest.approx([0.0, 1.0])  # log(1 + x)
    assert obs[:, F.DET_SCORE].tolist() == pytest.approx([0.7, 0.7])
    assert obs[:, F.STAGE].tolist() == pytest.approx([1.0, 1.0])
    assert obs[:, F.NUM_FEATURES:].tolist() == [[0, 1, 0], [0, 1, 0]]
    # the torch network's input: the same numbers as a float32 tensor
    t = encode(UNMATCHED_TRACK, x)
    assert t.dtype == torch.float32 and np.array_equal(t.numpy(), obs)
    with pytest.raises(ValueError, match="unknown decision kind"):
        encode_numpy("birth", x)
    with pytest.raises(ValueError, match="expected \\[n, 16\\]"):
        encode_numpy(MATCHED, np.zeros((2, 5)))


# ---------------------------------------------------------------------------------------------- eq. 10, 11
def test_tracking_confidence_is_the_seeds_ratio_for_positive_values():
    q = np.array([[2.0, 4.0], [3.0, 1.0]], np.float32)
    assert tracking_confidence(q, 0).tolist() == pytest.approx([0.5, 1.0])
    assert tracking_confidence(q, np.array([1, 1])).tolist() == pytest.approx([1.0, 1 / 3])


def test_tracking_confidence_keeps_the_order_for_negative_values():
    # the plain ratio would give -4 / -2 = 2 > 1 to the worse action; the reciprocal gives 0.5
    q = np.array([[-4.0, -2.0], [-2.0, -2.0], [0.0, -3.0], [-1.0, 2.0]], np.float32)
    got = tracking_confidence(q, 0)
    assert got.tolist() == pytest.approx([0.5, 1.0, 1.0, -0.5])
    # 1 exactly for a greedy action, below 1 otherwise, over random values
    q = (np.random.default_rng(0).standard_normal((500, 2)) * 3).astype(np.float32)
    for a in (0, 1):
        c = tracking_confidence(q, a)
        greedy = q[:, a] >= q.max(1)
        assert np.all(c[greedy] == 1.0) and np.all(c[~greedy] < 1.0)


def test_fusion_score_and_accept():
    c, qi = np.array([0.9, 0.2, 0.6]), np.array([0.1, 1.0, 0.5])
    f = fusion_score(c, qi, 0.25)
    assert f.tolist() == pytest.approx([0.25 * 0.9 + 0.75 * 0.1, 0.25 * 0.2 + 0.75, 0.25 * 0.6 + 0.75 * 0.5])
    assert accept(f, 0.5).tolist() == [False, True, True]
    assert accept(np.array([0.5]), 0.5).tolist() == [False]  # strictly above (Algorithm 2: F_i > threshold)


class _FixedQ(torch.nn.Module):
    """Q values given per row by the DET_SCORE feature's position (for testing the policy's rule)."""

    def __init__(self, q):
        super().__init__()
        self.q = torch.as_tensor(q, dtype=torch.float32)

    def forward(self, obs):
        return self.q[: obs.shape[0]]


def test_qpolicy_greedy_fusion_and_alpha_one_is_a_confidence_threshold():
    q = [[1.0, 2.0], [2.0, 1.0], [1.5, 1.6]]
    feats = np.zeros((3, F.NUM_FEATURES))
    feats[:, F.DET_SCORE] = [0.9, 0.1, 0.55]
    greedy = QPolicy(_FixedQ(q))
    assert greedy.decide(UNMATCHED_DETECTION, feats).tolist() == [1, 0, 1]
    # alpha = 1: accept (START = 0) iff C > threshold, whatever Q says
    conf = QPolicy(_FixedQ(q), Fusion(alpha=1.0, threshold=0.5, kinds=(MATCHED, UNMATCHED_DETECTION)))
    assert conf.decide(UNMATCHED_DETECTION, feats).tolist() == [0, 1, 0]
    # alpha = 0, threshold 0.9: accept iff Q(accept)/max Q > 0.9: rows 2 (ratio 1) and 3 (1.5/1.6 = 0.94)
    near = QPolicy(_FixedQ(q), Fusion(alpha=0.0, threshold=0.9, kinds=(MATCHED, UNMATCHED_DETECTION)))
    assert near.decide(MATCHED, feats).tolist() == [1, 0, 0]
    # a kind the fusion does not rule stays greedy
    assert near.decide(UNMATCHED_TRACK, feats).tolist() == [1, 0, 1]
    assert ACCEPT[UNMATCHED_TRACK] == 0
    with pytest.raises(ValueError, match="task.fusion.alpha"):
        Fusion(alpha=1.5, threshold=0.5, kinds=(MATCHED,))
    with pytest.raises(ValueError, match="task.fusion.kinds"):
        Fusion(alpha=0.5, threshold=0.5, kinds=("births",))


# ---------------------------------------------------------------------------------------------- labels
def test_label_detections_is_the_best_one_to_one_assignment_brute_force():
    rng = np.random.default_rng(3)
    for _ in range(30):
        gt = rng.uniform(0, 60, (4, 2))
        gt = np.concatenate([gt, gt + rng.uniform(10, 20, (4, 2))], 1)
        det = gt[rng.permutation(4)[:3]] + rng.normal(0, 3, (3, 4))
        det = np.concatenate([det, [[200, 200, 210, 210]]])  # a sure false positive
        det[:, 2:] = np.maximum(det[:, 2:], det[:, :2] + 1)
        ids = np.array([11, 12, 13, 14])
        labels = label_detections(det, gt, ids, 0.5)
        iou = box_iou(det, gt)
        best, best_sum = None, -1.0  # brute force over all partial injections det -> gt among pairs IoU >= 0.5
        for perm in itertools.permutations(range(4)):
            pairs = [(d, perm[d]) for d in range(4) if iou[d, perm[d]] >= 0.5]
            s = sum(iou[d, g] for d, g in pairs)
            if s > best_sum + 1e-12:
                best, best_sum = pairs, s
        want = np.full(4, -1)
        for d, g in best:
            want[d] = ids[g]
        assert labels.tolist() == want.tolist()
        assert labels[3] == -1
    assert label_detections(np.zeros((0, 4)), gt, ids).shape == (0,)
    assert label_detections(det, np.zeros((0, 4)), np.zeros(0)).tolist() == [-1] * 4


# ---------------------------------------------------------------------------------------------- rewards
CFG = RewardConfig(correct=1.0, false_update=-1.0, id_switch=-2.0, missed_update=-1.5, premature_termination=-3.0,
                   dead_coast=-0.5, false_birth=-0.75, missed_birth=-1.25, horizon=30,
                   iou_threshold=0.5, coast_iou=0.0)


def test_matched_rewards_table():
    # rows: own target, false positive, another target, track without a target
    det = np.array([5, -1, 7, 7])
    trk = np.array([5, 5, 5, -1])
    update = np.zeros(4, np.int64)
    ignore = np.ones(4, np.int64)
    assert matched_rewards(update, det, trk, CFG).tolist() == [1.0, -1.0, -2.0, 1.0]
    assert matched_rewards(ignore, det, trk, CFG).tolist() == [-1.5, 1.0, 1.0, -1.5]


def test_unmatched_rewards_tables():
    alive = np.array([True, False])
    assert unmatched_track_rewards(np.array([0, 0]), alive, CFG).tolist() == [1.0, -0.5]   # coast
    assert unmatched_track_rewards(np.array([1, 1]), alive, CFG).tolist() == [-3.0, 1.0]   # terminate
    det, covered = np.array([4, -1, 4]), np.array([False, False, True])
    assert unmatched_detection_rewards(np.array([0, 0, 0]), det, covered, CFG).tolist() == [1.0, -0.75, -0.75]
    assert unmatched_detection_rewards(np.array([1, 1, 1]), det, covered, CFG).tolist() == [-1.25, 1.0, 1.0]


def test_reward_config_errors_name_the_key():
    with pytest.raises(ValueError, match="task.reward.horizon"):
        RewardConfig(horizon=-1)
    with pytest.raises(ValueError, match="task.reward.correct"):
        RewardConfig(correct=float("nan"))


def _gt(rows):
    rows = np.asarray(rows, np.float64)
    return Tracks(frame=rows[:, 0], id=rows[:, 1], xywh=rows[:, 2:6])


def test_reward_book_alive_horizon_and_identity_carry():
    # target 1 in frames 1-2, hidden 3-5, back in 6; target 2 in frame 1 only
    gt = _gt([[1, 1, 0, 0, 10, 10], [2, 1, 1, 0, 10, 10], [6, 1, 5, 0, 10, 10], [1, 2, 50, 50, 10, 10]])
    book = RewardBook(gt, 6, RewardConfig(horizon=3, coast_iou=0.0))
    book.begin_frame(3, np.zeros((0, 4)))
    assert book.alive(1) and not book.alive(2) and not book.alive(99)   # frame 6 is within 3 frames of frame 3
    book.begin_frame(2, np.zeros((0, 4)))
    assert not book.alive(2)
    book = RewardBook(gt, 6, RewardConfig(horizon=2, coast_iou=0.0))
    book.begin_frame(3, np.zeros((0, 4)))
    assert not book.alive(1)                                            # frame 6 is 3 frames after frame 3
    # a detection on target 1 in frame 1 labels it; an unmatched track carrying label 1 is alive
    book = RewardBook(gt, 6, RewardConfig(horizon=30, coast_iou=0.0))
    labels = book.begin_frame(1, np.array([[0.5, 0, 10.5, 10], [200, 200, 210, 210]]))
    assert labels.tolist() == [1, -1]
    book.track_label[42] = 1
    assert book.rewards(UNMATCHED_TRACK, [42], [-1], [0]).tolist() == [1.0]
    assert book.rewards(UNMATCHED_TRACK, [43], [-1], [0]).tolist() == [-0.5]   # unlabelled track: dead coast


@pytest.mark.parametrize("dueling", [False, True])
def test_qpolicy_numpy_copy_gives_the_torch_networks_values(dueling):
    torch.manual_seed(0)
    net = q_net(OBS_DIM, 2, [32, 32], dueling)
    pol = QPolicy(net)
    feats = torch.rand(50, F.NUM_FEATURES, dtype=torch.float64).numpy() * 5
    for kind in (MATCHED, UNMATCHED_TRACK, UNMATCHED_DETECTION):
        with torch.no_grad():
            want = net(encode(kind, feats))
        got = torch.from_numpy(pol.q_values(kind, feats))
        assert torch.allclose(got, want, atol=1e-5)
        assert pol.decide(kind, feats).tolist() == want.argmax(1).tolist()
    with pytest.raises(ValueError, match="unknown decision kind"):
        pol.q_values("birth", feats)
