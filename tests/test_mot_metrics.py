"""MOT metrics through TrackEval (tracking_rl.mot.metrics): library reference values, a hand-computed HOTA case,
the consider-flag / ignored-region / class rules, empty sequences and combining sequences."""

import shutil
from pathlib import Path

import motmetrics
import numpy as np
import pytest
import trackeval

from tracking_rl.data import visdrone
from tracking_rl.data.mot import (
    SeqInfo,
    read_mot_results,
    write_mot_gt,
    write_mot_results,
    write_seqinfo,
)
from tracking_rl.data.tracks import Tracks
from tracking_rl.mot.metrics import (
    combine,
    evaluate,
    evaluate_sequence,
    evaluate_tracks,
    flat_metrics,
    motmetrics_summary,
    prepare,
)
from tracking_rl.data.sequence import Sequence

MM_DATA = Path(motmetrics.__file__).parent / "data"
TUD = ("TUD-Campus", "TUD-Stadtmitte")


def tracks(rows, **extra) -> Tracks:
    """``Tracks`` from ``(frame, id, left, top, width, height)`` rows (score 1 unless given)."""
    rows = np.asarray(rows, dtype=float).reshape(-1, 6)
    extra.setdefault("score", np.ones(len(rows)))
    return Tracks(frame=rows[:, 0], id=rows[:, 1], xywh=rows[:, 2:6], **extra)


def tud(name):
    # the MOT15-style 10-column gt.txt (conf, x, y, z after the box) is not the 9-column MOT16/17 layout that
    # read_mot_gt accepts; read_mot_results reads it (mot.py's docstring says so), conf = consider flag = 1
    return read_mot_results(MM_DATA / name / "gt.txt"), read_mot_results(MM_DATA / name / "test.txt")


# ------------------------------------------------------------------------------------------------
# TUD-Campus / TUD-Stadtmitte against py-motmetrics' and TrackEval's own results
# ------------------------------------------------------------------------------------------------
# motmetrics 1.4.0, site-packages/motmetrics/tests/test_metrics.py::test_motchallenge_files (compare_to_groundtruth
# with "iou", distth=0.5; checked there with atol=1e-3): the first 15 of mm.metrics.motchallenge_metrics, rows
# TUD-Campus, TUD-Stadtmitte, OVERALL
MM_FIELDS = ("IDF1", "IDP", "IDR", "Recall", "Precision", "GT_IDs", "MT", "PT", "ML", "FP", "FN", "IDSW", "Frag",
             "MOTA", "MOTP")
MM_EXPECTED = {
    "TUD-Campus": (0.557659, 0.729730, 0.451253, 0.582173, 0.941441, 8.0, 1, 6, 1, 13, 150, 7, 7, 0.526462,
                   0.277201),
    "TUD-Stadtmitte": (0.644619, 0.819760, 0.531142, 0.608997, 0.939920, 10.0, 5, 4, 1, 45, 452, 7, 6, 0.564014,
                       0.345904),
    "combined": (0.624296, 0.799176, 0.512211, 0.602640, 0.940268, 18.0, 6, 10, 2, 58, 602, 14, 13, 0.555116,
                 0.330177),
}


@pytest.fixture(scope="module")
def tud_result():
    return evaluate({name: tud(name) for name in TUD})


@pytest.mark.parametrize("name", [*TUD, "combined"])
def test_tud_reproduces_motmetrics_test_expectations(tud_result, name):
    ours = tud_result["combined"] if name == "combined" else tud_result["per_sequence"][name]
    expected = dict(zip(MM_FIELDS, MM_EXPECTED[name]))
    for key in ("IDF1", "IDP", "IDR", "Recall", "Precision", "MOTA"):
        assert ours[key] == pytest.approx(expected[key], abs=1e-3), key
    for key in ("MT", "PT", "ML", "FP", "FN", "IDSW", "Frag"):  # counts: exactly
        assert ours[key] == expected[key], key
    assert ours["MT"] + ours["PT"] + ours["ML"] == expected["GT_IDs"]
    # TrackEval's MOTP is the mean IoU of the matches, motmetrics' the mean distance 1 - IoU
    assert ours["MOTP"] == pytest.approx(1 - expected["MOTP"], abs=1e-3)
    gt_rows = sum(len(tud(n)[0]) for n in TUD) if name == "combined" else len(tud(name)[0])
    assert ours["TP"] + ours["FN"] == gt_rows  # every GT row is evaluated (consider flag 1, no classes)


def _layout(root: Path, benchmark: str, name: str) -> tuple[Path, Path]:
    """TrackEval's MOTChallenge folders: ``gt/<B>-train/<name>/{gt/gt.txt,seqinfo.ini}``, one tracker ``me``."""
    gt = root / "gt" / f"{benchmark}-train" / name / "gt" / "gt.txt"
    trk = root / "trackers" / f"{benchmark}-train" / "me" / "data" / f"{name}.txt"
    gt.parent.mkdir(parents=True, exist_ok=True)
    trk.parent.mkdir(parents=True, exist_ok=True)
    return gt, trk


def _trackeval_reference(root: Path, benchmark: str, lengths: dict[str, int]) -> dict:
    """TrackEval's own file pipeline (Evaluator + MotChallenge2DBox) on the files placed by ``_layout``:
    ``{sequence or "COMBINED_SEQ": {"HOTA": ..., "CLEAR": ..., "Identity": ...}}`` (pedestrian class)."""
    for name, length in lengths.items():
        write_seqinfo(root / "gt" / f"{benchmark}-train" / name / "seqinfo.ini",
                      SeqInfo(name=name, frame_rate=25, seq_length=length, im_width=1920, im_height=1080))
    seqmap = root / "gt" / "seqmaps" / f"{benchmark}-train.txt"
    seqmap.parent.mkdir(parents=True)
    seqmap.write_text("name\n" + "\n".join(lengths) + "\n")
    quiet = {"PRINT_CONFIG": False}
    evaluator = trackeval.Evaluator({
        **quiet, "USE_PARALLEL": False, "PRINT_RESULTS": False, "OUTPUT_SUMMARY": False, "OUTPUT_DETAILED": False,
        "PLOT_CURVES": False, "TIME_PROGRESS": False, "LOG_ON_ERROR": str(root / "error.log")})
    dataset = trackeval.datasets.MotChallenge2DBox({**quiet, "GT_FOLDER": str(root / "gt"), "BENCHMARK": benchmark,
                                                    "TRACKERS_FOLDER": str(root / "trackers")})
    metrics = [trackeval.metrics.HOTA(), trackeval.metrics.CLEAR(dict(quiet)), trackeval.metrics.Identity(dict(quiet))]
    results, messages = evaluator.evaluate([dataset], metrics)
    assert messages["MotChallenge2DBox"]["me"] == "Success"
    per_seq = results["MotChallenge2DBox"]["me"]
    return {seq: {m: per_seq[seq]["pedestrian"][m] for m in ("HOTA", "CLEAR", "Identity")} for seq in per_seq}


def _assert_same_raw(ours, reference):
    for metric, fields in reference.items():
        for field, value in fields.items():
            np.testing.assert_allclose(ours.raw[metric][field], value, rtol=1e-12, atol=1e-12,
                                       err_msg=f"{metric}.{field}")


def test_tud_matches_trackeval_file_pipeline(tud_result, tmp_path, capsys):
    lengths = {}
    for name in TUD:
        gt, trk = _layout(tmp_path, "MOT15", name)
        shutil.copy(MM_DATA / name / "gt.txt", gt)
        shutil.copy(MM_DATA / name / "test.txt", trk)
        lengths[name] = int(max(g.frame.max() for g in tud(name)))
    reference = _trackeval_reference(tmp_path, "MOT15", lengths)
    capsys.readouterr()  # TrackEval's progress lines
    for name in TUD:
        _assert_same_raw(tud_result["per_sequence"][name], reference[name])
    _assert_same_raw(tud_result["combined"], reference["COMBINED_SEQ"])
    # HOTA, which motmetrics does not have: TrackEval's values on these files (mean over the 19 alphas)
    assert tud_result["per_sequence"]["TUD-Campus"]["HOTA"] == pytest.approx(0.391397, abs=1e-6)
    assert tud_result["per_sequence"]["TUD-Stadtmitte"]["HOTA"] == pytest.approx(0.397849, abs=1e-6)
    assert tud_result["combined"]["HOTA"] == pytest.approx(0.399957, abs=1e-6)


# ------------------------------------------------------------------------------------------------
# a hand-checked case
# ------------------------------------------------------------------------------------------------
A, B = (0, 0, 10, 10), (100, 0, 10, 10)  # two far-apart boxes: every IoU below is exactly 1 or 0
# GT ids 1 (always at A), 2 (always at B), frames 1..3; tracker ids 7 and 9 (relabelled 0, 1):
#   frame 1: 7 at A, 9 at B        -> matches (1,7), (2,9)
#   frame 2: 9 at A, 7 at B        -> matches (1,9), (2,7)   (an id swap)
#   frame 3: 9 at A, nothing at B  -> match   (1,9); GT 2 missed
HAND_GT = tracks([(f, 1, *A) for f in (1, 2, 3)] + [(f, 2, *B) for f in (1, 2, 3)])
HAND_PRED = tracks([(1, 7, *A), (1, 9, *B), (2, 9, *A), (2, 7, *B), (3, 9, *A)])
# Since IoUs are 1 or 0, every alpha in 0.05..0.95 gives the same numbers (HOTA, Luiten et al. 2021):
#   TP = 5, FN = 1, FP = 0: DetA = 5/6, DetRe = 5/6, DetPr = 1, LocA = 1.
#   id counts: GT 1: 3, GT 2: 3; tracker 7: 2, tracker 9: 3. TPA of the pairs: (1,7) 1, (2,9) 1, (1,9) 2, (2,7) 1.
#   Ass-IoU = TPA / (|gt| + |tr| - TPA): (1,7) 1/4, (2,9) 1/5, (1,9) 2/4, (2,7) 1/4.
#   AssA = mean over the 5 TPs = (1/4 + 1/5 + 2 * 1/2 + 1/4) / 5 = 1.7 / 5 = 0.34.
#   AssRe (TPA / |gt|) = (1/3 + 1/3 + 2 * 2/3 + 1/3) / 5 = 7/15; AssPr (TPA / |tr|) = (1/2 + 1/3 + 2 * 2/3 + 1/2) / 5
#   = 8/15.  HOTA = sqrt(DetA * AssA) = sqrt(5/6 * 0.34).
# CLEAR: frame 2 switches both GT ids (IDSW 2), frame 3 keeps 9 on GT 1: MOTA = (5 - 0 - 2) / 6 = 0.5.
# Identity: best global assignment 1<->9 (2 frames), 2<->7 (1 frame): IDTP 3, IDFN 6-3, IDFP 5-3, IDF1 = 6/11.
HAND = {"HOTA": np.sqrt(5 / 6 * 0.34), "DetA": 5 / 6, "AssA": 0.34, "DetRe": 5 / 6, "DetPr": 1.0, "LocA": 1.0,
        "AssRe": 7 / 15, "AssPr": 8 / 15, "TP": 5, "FN": 1, "FP": 0, "IDSW": 2, "MOTA": 0.5, "MOTP": 1.0,
        "IDTP": 3, "IDFN": 3, "IDFP": 2, "IDF1": 6 / 11, "IDP": 3 / 5, "IDR": 3 / 6, "MT": 1, "PT": 1, "ML": 0}


def test_hand_hota_case():
    data = prepare(HAND_GT, HAND_PRED)
    assert (data["num_timesteps"], data["num_gt_ids"], data["num_tracker_ids"]) == (3, 2, 2)
    assert (data["num_gt_dets"], data["num_tracker_dets"]) == (6, 5)
    assert [t.tolist() for t in data["tracker_ids"]] == [[0, 1], [1, 0], [1]]  # 7 -> 0, 9 -> 1
    result = evaluate_sequence(data)
    for key, value in HAND.items():
        assert result[key] == pytest.approx(value, abs=1e-12), key
    np.testing.assert_allclose(result.raw["HOTA"]["HOTA"], HAND["HOTA"], atol=1e-12)  # the same at every alpha


@pytest.mark.parametrize("name", [*TUD, "hand"])
def test_motmetrics_summary_agrees_with_trackeval(name):
    gt, pred = (HAND_GT, HAND_PRED) if name == "hand" else tud(name)
    mm, ours = motmetrics_summary(gt, pred), evaluate_sequence(prepare(gt, pred))
    for key in ("MOTA", "IDF1", "IDP", "IDR", "Recall", "Precision"):
        assert mm[key] == pytest.approx(ours[key], abs=1e-12), key
    for key in ("IDSW", "Frag", "MT", "PT", "ML", "FP", "FN", "TP"):
        assert mm[key] == ours[key], key
    assert mm["MOTP"] == pytest.approx(1 - ours["MOTP"], abs=1e-12)


# ------------------------------------------------------------------------------------------------
# rules: consider flag, classes, ignored regions
# ------------------------------------------------------------------------------------------------
def test_consider_flag_drops_gt_and_the_predictions_matched_to_it():
    # GT 1 (consider 1) and GT 2 (consider 0) in frames 1..3
    gt = tracks([(1, 1, 0, 0, 10, 10), (1, 2, 100, 0, 10, 10), (2, 1, 0, 0, 10, 10), (2, 2, 2, 0, 10, 10),
                 (3, 1, 0, 0, 10, 10), (3, 2, 100, 0, 10, 10)], score=[1, 0, 1, 0, 1, 0])
    pred = tracks([
        (1, 5, 0, 0, 10, 10),    # on GT 1: TP
        (1, 6, 100, 0, 10, 10),  # IoU 1 with the consider-0 GT 2: dropped
        (1, 9, 101, 0, 10, 10),  # IoU 90/110 with GT 2, but one-to-one matching gives GT 2 to id 6: kept, FP
        (2, 5, 0, 0, 10, 10),    # IoU 1 with GT 1 and 80/120 with the consider-0 GT 2: Hungarian gives it GT 1
        (3, 5, 0, 0, 10, 10),    # TP
        (3, 8, 105, 0, 10, 10),  # IoU 50/150 = 1/3 with GT 2: below 0.5, kept, FP
    ])
    data = prepare(gt, pred)
    assert [t.tolist() for t in data["gt_ids"]] == [[0], [0], [0]]
    assert [t.tolist() for t in data["tracker_ids"]] == [[0, 2], [0], [0, 1]]  # ids 5, 8, 9 -> 0, 1, 2
    result = evaluate_sequence(data)
    assert (result["TP"], result["FP"], result["FN"]) == (3, 2, 0)
    # a lower threshold for the consider-0 matching also drops the 1/3-overlap box
    result = evaluate_sequence(prepare(gt, pred, zero_marked_iou=0.3))
    assert (result["TP"], result["FP"], result["FN"]) == (3, 1, 0)


def test_mot17_rules_match_trackeval_preprocessing(tmp_path, capsys):
    """Where consider-0 rows are exactly the distractor classes, our rules equal TrackEval's MOT17 preprocessing
    (tracker boxes matched to distractors removed, non-pedestrian and zero-marked gt removed)."""
    rng = np.random.default_rng(0)
    gt_rows, cls, conf, pred_rows = [], [], [], []
    for f in range(1, 21):
        for k in range(4):  # pedestrians, ids 1..4, one lane each
            box = np.round([40 + 6 * f + 3 * k, 120 * k, 40, 80] + rng.normal(0, 1, 4), 2)
            gt_rows.append((f, k + 1, *box))
            cls.append(1)
            conf.append(1)
            if rng.random() < 0.85:
                tid = [1, 2, 3, 4][k] if f <= 10 else [2, 1, 3, 4][k]  # ids 1, 2 swap at frame 11
                pred_rows.append((f, 10 + tid, *np.round(box + rng.normal(0, 4, 4), 2)))
        # distractors (static person 7, distractor 8), consider flag 0; the second overlaps pedestrian 4 (IoU ~0.4)
        for gid, c, box in ((20, 7, (900, 40, 40, 80)), (21, 8, (60 + 6 * f, 380, 40, 80))):
            gt_rows.append((f, gid, *box))
            cls.append(c)
            conf.append(0)
            if rng.random() < 0.7:
                pred_rows.append((f, gid + 10, *np.round(np.add(box, rng.normal(0, 4, 4)), 2)))
        if rng.random() < 0.3:  # clutter
            pred_rows.append((f, 50 + f, *np.round(rng.uniform([0, 0, 20, 40], [1500, 900, 60, 120]), 2)))
    gt = tracks(gt_rows, score=conf, category=cls, visibility=np.ones(len(gt_rows)))
    pred = tracks(pred_rows, score=np.ones(len(pred_rows)))
    gt_path, trk_path = _layout(tmp_path, "MOT17", "SYN-01")
    write_mot_gt(gt_path, gt)
    write_mot_results(trk_path, pred)
    reference = _trackeval_reference(tmp_path, "MOT17", {"SYN-01": 20})
    capsys.readouterr()
    ours = evaluate_sequence(prepare(gt, pred, num_frames=20, classes=[1]))
    _assert_same_raw(ours, reference["SYN-01"])
    assert 0 < ours["IDSW"] and 0 < ours["FP"] and 0 < ours["FN"]  # the case exercises all three
    # without the rules the distractor boxes would count as FPs
    assert evaluate_sequence(prepare(gt.select(gt.category == 1), pred))["FP"] > ours["FP"]


def _visdrone_case():
    """Frame 1: pedestrian (1) at A, car (4) at B, "people" (2, not scored) at C, ignored region (0) R."""
    a, b, c, region = (0, 0, 10, 10), (100, 0, 10, 10), (200, 0, 10, 10), (300, 0, 100, 100)
    gt = tracks([(1, 1, *a), (1, 2, *b), (1, 3, *c), (1, 0, *region)], score=[1, 1, 1, 0], category=[1, 4, 2, 0])
    pred = tracks([
        (1, 1, *a),                 # pedestrian on pedestrian: TP
        (1, 2, *b),                 # category not given (-1) on the car: kept, TP
        (1, 3, *c),                 # "people": dropped by the class filter
        (1, 4, 295, 0, 10, 10),     # half (50 %) inside the region: dropped
        (1, 5, 294, 50, 10, 10),    # 40 % inside: kept, FP
    ], category=[1, -1, 2, 4, 4])
    regions = gt.select(np.isin(gt.category, list(visdrone.IGNORE_REGION_CATEGORIES)))
    return gt, pred, regions


def test_classes_and_ignored_regions():
    gt, pred, regions = _visdrone_case()
    assert visdrone.EVAL_CATEGORIES == {1, 4, 5, 6, 9}
    data = prepare(gt, pred, classes=visdrone.EVAL_CATEGORIES, ignore_regions=regions)
    assert (data["num_gt_dets"], data["num_tracker_dets"]) == (2, 3)
    result = evaluate_sequence(data)
    assert (result["TP"], result["FP"], result["FN"]) == (2, 1, 0)
    # no regions: the 50 % box is an FP too; no classes: the "people" GT and prediction count as well
    result = evaluate_sequence(prepare(gt, pred, classes=visdrone.EVAL_CATEGORIES))
    assert (result["TP"], result["FP"], result["FN"]) == (2, 2, 0)
    result = evaluate_sequence(prepare(gt, pred, ignore_regions=regions))
    assert (result["TP"], result["FP"], result["FN"]) == (3, 1, 0)


def test_evaluate_tracks_passes_the_sequence_settings():
    gt, pred, regions = _visdrone_case()
    seq = Sequence(name="vis", width=640, height=480, num_frames=4, gt=gt, detections=Tracks.empty(),
                   ignore=regions, classes=tuple(sorted(visdrone.EVAL_CATEGORIES)))
    result = evaluate_tracks([seq], {"vis": pred})
    direct = evaluate_sequence(prepare(gt, pred, num_frames=4, classes=seq.classes, ignore_regions=regions))
    assert result["per_sequence"]["vis"] == direct
    assert result["combined"] == pytest.approx(direct, abs=1e-12)
    assert (direct["TP"], direct["FP"]) == (2, 1)
    assert direct.raw["CLEAR"]["CLR_Frames"] == 4
    with pytest.raises(ValueError, match="predictions for"):
        evaluate_tracks([seq], {"other": pred})


# ------------------------------------------------------------------------------------------------
# empty sequences, combining, the flat form, input errors
# ------------------------------------------------------------------------------------------------
ONE = tracks([(1, 1, 0, 0, 10, 10), (2, 1, 0, 0, 10, 10), (2, 2, 50, 0, 10, 10)])


@pytest.mark.parametrize("case, gt, pred, num_frames, expected", [
    ("nothing", Tracks.empty(), Tracks.empty(), None, {"FP": 0, "FN": 0, "MOTA": 0, "ML": 0}),
    ("nothing, 5 frames", Tracks.empty(), Tracks.empty(), 5, {"FP": 0, "FN": 0, "MOTA": 0, "ML": 0}),
    ("no predictions", ONE, Tracks.empty(), None, {"FP": 0, "FN": 3, "MOTA": 0, "ML": 2}),
    # TrackEval's CLEAR returns early without ground truth: MOTA stays 0 (see the combination below)
    ("no ground truth", Tracks.empty(), ONE, None, {"FP": 3, "FN": 0, "MOTA": 0, "ML": 0}),
])
def test_empty_sequences(case, gt, pred, num_frames, expected):
    data = prepare(gt, pred, num_frames=num_frames)
    assert data["num_timesteps"] == (num_frames or (0 if case.startswith("nothing") else 2))
    result = evaluate_sequence(data)
    for key, value in {**expected, "TP": 0, "IDSW": 0, "HOTA": 0, "DetA": 0, "AssA": 0, "IDF1": 0,
                       "LocA": 1, "MOTP": 0}.items():
        assert result[key] == value, (case, key)
    assert all(np.isfinite(v) for v in result.values())
    # an empty sequence adds nothing when combined
    combined = evaluate({"hand": (HAND_GT, HAND_PRED), "empty": (gt, pred, {"num_frames": num_frames})})["combined"]
    assert combined["FP"] == expected["FP"] and combined["FN"] == 1 + expected["FN"]
    if case == "no ground truth":  # combined, MOTA is recomputed: (TP - FP - IDSW) / max(1, TP + FN) = -FP
        assert evaluate({"e": (gt, pred)})["combined"]["MOTA"] == -3
    if case.startswith("nothing"):
        assert combined == pytest.approx(evaluate_sequence(prepare(HAND_GT, HAND_PRED)), abs=1e-12)


def test_combining_two_sequences_uses_trackeval_combination():
    perfect = tracks([(1, 1, *A), (2, 1, *A)])  # 2 TPs, one id: DetA = AssA = HOTA = 1
    result = evaluate({"hand": (HAND_GT, HAND_PRED), "perfect": (perfect, perfect)})
    hand, comb = result["per_sequence"]["hand"], result["combined"]
    assert result["per_sequence"]["perfect"]["HOTA"] == 1
    for key in ("TP", "FN", "FP", "IDSW", "IDTP", "IDFN", "IDFP", "MT", "PT", "ML", "Frag"):
        assert comb[key] == hand[key] + result["per_sequence"]["perfect"][key], key
    # TrackEval per alpha: DetA from the summed TP 7, FN 1, FP 0; AssA TP-weighted: (0.34 * 5 + 1 * 2) / 7
    assert comb["DetA"] == pytest.approx(7 / 8, abs=1e-12)
    assert comb["AssA"] == pytest.approx(3.7 / 7, abs=1e-12)
    assert comb["HOTA"] == pytest.approx(np.sqrt(7 / 8 * 3.7 / 7), abs=1e-12)
    assert comb["HOTA"] != pytest.approx((hand["HOTA"] + 1) / 2, abs=1e-3)  # not the mean of the sequences
    assert comb["MOTA"] == pytest.approx((7 - 0 - 2) / 8, abs=1e-12)
    assert comb["IDF1"] == pytest.approx(2 * 5 / (8 + 7), abs=1e-12)
    assert combine(result["per_sequence"]) == comb


def test_flat_metrics_and_input_forms():
    as_mapping = evaluate({"hand": (HAND_GT, HAND_PRED), "one": (ONE, ONE, {"num_frames": 4})})
    as_tuples = evaluate([("hand", HAND_GT, HAND_PRED), ("one", ONE, ONE, {"num_frames": 4})])
    flat = flat_metrics(as_mapping)
    assert flat == flat_metrics(as_tuples)
    required = ("HOTA DetA AssA LocA DetRe DetPr AssRe AssPr MOTA MOTP IDF1 IDP IDR IDSW Frag MT PT ML FP FN TP")
    for key in required.split():
        assert type(flat[key]) is float and flat[key] == as_mapping["combined"][key]
        assert flat[f"seq/hand/{key}"] == pytest.approx(HAND.get(key, flat[f"seq/hand/{key}"]), abs=1e-12)
        assert f"seq/one/{key}" in flat
    assert flat_metrics(as_mapping, prefix="mot/")["mot/seq/one/IDF1"] == 1.0
    with pytest.raises(ValueError, match="twice"):
        evaluate([("a", ONE, ONE), ("a", ONE, ONE)])


def test_prepare_checks_ids_and_frames():
    data = prepare(tracks([(2, 42, 0, 0, 10, 10), (2, 7, 50, 0, 10, 10)]), tracks([(1, 3, 0, 0, 10, 10)]))
    assert data["num_timesteps"] == 2 and len(data["gt_ids"]) == 2
    assert data["gt_ids"][0].size == 0 and data["gt_ids"][1].tolist() == [1, 0]  # 7 -> 0, 42 -> 1
    assert data["similarity_scores"][1].shape == (2, 0) and data["similarity_scores"][0].shape == (0, 1)
    with pytest.raises(ValueError, match="more than once in frame 1"):
        prepare(ONE, tracks([(1, 3, 0, 0, 10, 10), (1, 3, 50, 0, 10, 10)]))
    with pytest.raises(ValueError, match="outside 1..1"):
        prepare(ONE, ONE, num_frames=1)
