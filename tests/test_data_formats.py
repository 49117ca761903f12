"""MOT data formats (tracking_rl.data): parsed values, round trips, 1-based frames, ignored regions, errors."""

import functools
import re
from pathlib import Path

import numpy as np
import pytest

from tracking_rl.data import (
    MISSING,
    DataFormatError,
    MOTTracks,
    SeqInfo,
    Tracks,
    covered_fraction,
    read_mot_det,
    read_mot_gt,
    read_mot_results,
    read_mot_sequence,
    read_seqinfo,
    read_uavdt_attributes,
    read_uavdt_gt,
    read_uavdt_ignore,
    read_uavdt_sequence,
    read_visdrone,
    uavdt,
    visdrone,
    write_mot_det,
    write_mot_gt,
    write_mot_results,
    write_seqinfo,
    write_uavdt_attributes,
    write_uavdt_gt,
    write_uavdt_ignore,
    write_visdrone,
)

FIX = Path(__file__).parent / "fixtures" / "data"
MOT = FIX / "mot" / "MOT17-TOY"
VIS_GT = FIX / "visdrone" / "uav0000001_00000_v.txt"
VIS_RES = FIX / "visdrone" / "uav0000001_00000_v-results.txt"
UAV = FIX / "uavdt"


def eq(a, b):
    np.testing.assert_array_equal(np.asarray(a), np.asarray(b))


# ------------------------------------------------------------------------------------------------
# MOTChallenge
# ------------------------------------------------------------------------------------------------
def test_mot_gt_values():
    gt = read_mot_gt(MOT / "gt" / "gt.txt")
    assert isinstance(gt, MOTTracks) and len(gt) == 6
    eq(gt.frame, [1, 1, 2, 2, 3, 3])
    eq(gt.id, [1, 2, 1, 2, 2, 3])
    eq(gt.xywh[3], [1342, 417, 168, 380])
    eq(gt.xywh[4], [1346.5, 416.25, 168, 381])
    eq(gt.xywh[5], [10, 20, 30.75, 40.5])
    eq(gt.score, [0, 1, 0, 1, 1, 1])
    eq(gt.category, [7, 1, 7, 1, 1, 1])
    eq(gt.visibility, [1, 1, 1, 0.86486, 0.5, 0.25])
    eq(gt.xyz, np.full((6, 3), -1.0))
    assert gt.frame.dtype == np.int64 and gt.category.dtype == np.int64 and gt.xywh.dtype == np.float64
    eq(gt.xyxy[5], [10, 20, 40.75, 60.5])


def test_mot_det_values_skip_blank_lines():
    det = read_mot_det(MOT / "det" / "det.txt", conf_range=None)  # has a blank line 3; DPM-style raw scores
    eq(det.frame, [1, 1, 2, 3])
    eq(det.id, [-1, -1, -1, -1])
    eq(det.xywh[0], [1359.1, 413.27, 120.26, 362.77])
    eq(det.xywh[3], [650.8, 455.86, 63.98, 193.94])
    eq(det.score, [2.3092, 1.5028, 2.1, 0.39064])
    eq(det.xyz, np.full((4, 3), -1.0))
    eq(det.category, [MISSING] * 4)
    eq(det.visibility, [MISSING] * 4)


def test_mot_det_short_variant(tmp_path):
    p = tmp_path / "det.txt"
    p.write_text("1,-1,10,20,30,40,0.9\n2,-1,11,21,31,41,1\n1,-1,1,2,3,4,0.5,7.5,8,9\n")
    det = read_mot_det(p)
    eq(det.score, [0.9, 1, 0.5])
    eq(det.xyz, [[-1, -1, -1], [-1, -1, -1], [7.5, 8, 9]])
    eq(det.xywh[1], [11, 21, 31, 41])


DET_COLS = ("expected 10 or 7 comma-separated columns (frame, id, bb_left, bb_top, bb_width, bb_height, conf"
            "[, x, y, z])")
RAW = ("(a detection's confidence is a probability here; raw detector scores, e.g. MOT17's DPM detections, "
       "must be rescaled to [0, 1] first)")


@pytest.mark.parametrize("bad,message", [
    ("2,-1,11,21,31,41", f"{DET_COLS}, got 6 (column 7, conf, is missing)"),  # used to read as score -1
    ("2,-1,11,21,31,41,-0.2", f"column 7 (conf) must be in [0, 1], got '-0.2' {RAW}; {DET_COLS}"),
    ("2,-1,11,21,31,41,1.5,-1,-1,-1", f"column 7 (conf) must be in [0, 1], got '1.5' {RAW}; {DET_COLS}"),
    ("2,-1,11,21,31,41,-1,-1,-1,-1", f"column 7 (conf) must be in [0, 1], got '-1' {RAW}; {DET_COLS}"),
], ids=["6-columns", "negative", "above-1", "placeholder-1"])
def test_mot_det_confidence_is_required_in_0_1(tmp_path, bad, message):
    """Without these checks the rows read with a score of -1 (or 1.5) and failed later in
    detections_from_tracks with "a score is missing (-1)", naming no file or line."""
    p = tmp_path / "det.txt"
    p.write_text(f"1,-1,10,20,30,40,0\n\n{bad}\n")
    with pytest.raises(DataFormatError) as e:
        read_mot_det(p)
    assert str(e.value) == f"{p}:3: {message}"
    assert e.value.line == 3


def test_mot_det_raw_scores_only_when_asked_for(tmp_path):
    """MOT17's DPM det.txt holds raw SVM scores (the fixture: 2.3092, 1.5028, ...): an error by default, read
    with conf_range=None (any finite value) or an explicit range; a missing confidence is an error either way."""
    src = MOT / "det" / "det.txt"
    with pytest.raises(DataFormatError) as e:
        read_mot_det(src)
    assert str(e.value) == f"{src}:1: column 7 (conf) must be in [0, 1], got '2.3092' {RAW}; {DET_COLS}"
    with pytest.raises(DataFormatError) as e:
        read_mot_sequence(MOT)
    assert str(e.value).startswith(f"{src}:1: column 7 (conf) must be in [0, 1]")
    eq(read_mot_det(src, conf_range=None).score, [2.3092, 1.5028, 2.1, 0.39064])
    eq(read_mot_det(src, conf_range=(0, 3)).score, [2.3092, 1.5028, 2.1, 0.39064])
    with pytest.raises(DataFormatError, match=r"det\.txt:1: column 7 \(conf\) must be in \[0, 2\.2\], got '2\.3092'; "
                                              r"expected"):
        read_mot_det(src, conf_range=(0, 2.2))
    p = tmp_path / "det.txt"
    p.write_text("1,-1,10,20,30,40\n")
    with pytest.raises(DataFormatError, match=r"det\.txt:1: .*got 6 \(column 7, conf, is missing\)"):
        read_mot_det(p, conf_range=None)


def test_mot_results_values():
    res = read_mot_results(FIX / "mot" / "MOT17-TOY-results.txt")
    eq(res.frame, [1, 1, 2, 2, 3])
    eq(res.id, [1, 2, 1, 2, 2])
    eq(res.xywh[:, 0], [912.5, 1338, 914, 1343.25, 1347])
    eq(res.score, [0.98, 0.87, 0.95, 0.9, 0.91])
    eq(res.ids, [1, 2])
    eq(res.frames, [1, 2, 3])


def test_seqinfo_and_sequence(tmp_path):
    info = read_seqinfo(MOT / "seqinfo.ini")
    assert info == SeqInfo(name="MOT17-TOY", frame_rate=30, seq_length=3, im_width=1920, im_height=1080,
                           im_dir="img1", im_ext=".jpg")
    assert list(info.frame_numbers) == [1, 2, 3]
    assert info.image_name(1) == "000001.jpg"
    assert info.image_path("/d/MOT17-TOY", 3) == Path("/d/MOT17-TOY/img1/000003.jpg")
    with pytest.raises(ValueError):
        info.image_name(0)
    write_seqinfo(tmp_path / "seqinfo.ini", info)
    assert read_seqinfo(tmp_path / "seqinfo.ini") == info
    assert (tmp_path / "seqinfo.ini").read_text() == (MOT / "seqinfo.ini").read_text()

    seq = read_mot_sequence(MOT, conf_range=None)  # the fixture's det.txt has DPM-style raw scores
    assert seq.info == info and len(seq.gt) == 6 and len(seq.det) == 4


def test_seqinfo_errors(tmp_path):
    p = tmp_path / "seqinfo.ini"
    p.write_text("[Sequence]\nname=X\nimDir=img1\nframeRate=30\nseqLength=ten\nimWidth=1\nimHeight=1\nimExt=.jpg\n")
    with pytest.raises(DataFormatError, match=r"seqinfo\.ini:5: seqLength must be a positive integer, got 'ten'"):
        read_seqinfo(p)
    p.write_text("[Sequence]\nname=X\nframeRate=30\n")
    with pytest.raises(DataFormatError) as e:
        read_seqinfo(p)
    assert str(p) in str(e.value) and "imDir, seqLength, imWidth, imHeight, imExt" in str(e.value)
    p.write_text("name=X\n")
    with pytest.raises(DataFormatError, match=r"seqinfo\.ini:1: not an ini file"):
        read_seqinfo(p)


# ------------------------------------------------------------------------------------------------
# round trips and formatting
# ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("read,write,src", [
    (read_mot_gt, write_mot_gt, MOT / "gt" / "gt.txt"),
    (functools.partial(read_mot_det, conf_range=None), write_mot_det, MOT / "det" / "det.txt"),
    (read_mot_results, write_mot_results, FIX / "mot" / "MOT17-TOY-results.txt"),
    (read_visdrone, write_visdrone, VIS_GT),
    (read_visdrone, write_visdrone, VIS_RES),
    (read_uavdt_gt, write_uavdt_gt, UAV / "M0101_gt_whole.txt"),
    (read_uavdt_ignore, write_uavdt_ignore, UAV / "M0101_gt_ignore.txt"),
], ids=["mot-gt", "mot-det", "mot-results", "visdrone-gt", "visdrone-results", "uavdt-gt", "uavdt-ignore"])
def test_round_trip(tmp_path, read, write, src):
    tracks = read(src)
    out = tmp_path / src.name
    write(out, tracks)
    back = read(out)
    assert back.equals(tracks)
    # compact formatting: the hand-written fixtures come back byte for byte (blank lines aside)
    assert out.read_text() == "".join(line + "\n" for line in src.read_text().splitlines() if line.strip())


def test_attributes_round_trip(tmp_path):
    attrs = read_uavdt_attributes(UAV / "M0101_attr.txt")
    write_uavdt_attributes(tmp_path / "a.txt", attrs)
    assert read_uavdt_attributes(tmp_path / "a.txt") == attrs
    assert (tmp_path / "a.txt").read_text() == (UAV / "M0101_attr.txt").read_text()


def test_writer_formats_compactly(tmp_path):
    t = MOTTracks(frame=[1, 2], id=[5, 6], xywh=[[12.3456, 100.0, 0.5, 7.0], [-3.004, 1e3, 2.25, 4.1]],
                  score=[0.123456789, 1.0])
    write_mot_results(tmp_path / "r.txt", t)
    assert (tmp_path / "r.txt").read_text() == ("1,5,12.35,100,0.5,7,0.123456789,-1,-1,-1\n"
                                                 "2,6,-3,1000,2.25,4.1,1,-1,-1,-1\n")
    back = read_mot_results(tmp_path / "r.txt")
    eq(back.xywh, np.round(t.xywh, 2))
    eq(back.score, t.score)  # scores are written exactly


def test_writer_accepts_plain_tracks_and_empty(tmp_path):
    t = Tracks(frame=[3], id=[1], xywh=[[1, 2, 3, 4]], score=[0.5])
    write_mot_results(tmp_path / "r.txt", t)
    assert (tmp_path / "r.txt").read_text() == "3,1,1,2,3,4,0.5,-1,-1,-1\n"
    write_visdrone(tmp_path / "v.txt", MOTTracks.empty())
    assert (tmp_path / "v.txt").read_text() == ""
    assert len(read_visdrone(tmp_path / "v.txt")) == 0


# ------------------------------------------------------------------------------------------------
# 1-based frames
# ------------------------------------------------------------------------------------------------
def test_frames_are_one_based(tmp_path):
    gt = read_mot_gt(MOT / "gt" / "gt.txt")
    eq(gt.at_frame(1).id, [1, 2])  # frame 1 is the file's first frame: no shift
    assert len(gt.at_frame(0)) == 0
    for bad in ("0", "-2"):
        p = tmp_path / "gt.txt"
        p.write_text(f"1,1,1,2,3,4,1,1,1\n{bad},1,1,2,3,4,1,1,1\n")
        with pytest.raises(DataFormatError, match=rf"gt\.txt:2: column 1 \(frame\) must be >= 1 \(frames are "
                                                  rf"1-based\), got '{bad}'; expected 9 comma-separated columns"):
            read_mot_gt(p)
    with pytest.raises(ValueError, match="frame"):
        write_mot_gt(tmp_path / "out.txt", Tracks(frame=[0], id=[1], xywh=[[0, 0, 1, 1]]))


def test_sorted_and_select():
    res = read_mot_results(FIX / "mot" / "MOT17-TOY-results.txt")
    shuffled = res.select([4, 0, 3, 1, 2])
    assert shuffled.sorted().equals(res)
    assert len(res.select([])) == 0
    with pytest.raises(ValueError):
        res.select(np.ones(2, dtype=bool))


# ------------------------------------------------------------------------------------------------
# VisDrone
# ------------------------------------------------------------------------------------------------
def test_visdrone_values_and_categories():
    gt = read_visdrone(VIS_GT)
    assert isinstance(gt, visdrone.VisDroneTracks) and len(gt) == 10
    eq(gt.frame, [1, 1, 1, 1, 2, 2, 2, 2, 3, 3])
    eq(gt.id, [0, 1, 2, 3, 0, 1, 2, 4, 1, 2])
    eq(gt.category, [0, 1, 4, 11, 0, 1, 4, 10, 1, 4])
    eq(gt.score, [0, 1, 1, 0, 0, 1, 1, 1, 1, 1])
    eq(gt.truncation, [0, 0, 0, 0, 0, 0, 1, 0, 0, 1])
    eq(gt.occlusion, [0, 0, 1, 0, 0, 0, 2, 0, 1, 2])
    eq(gt.xywh[2], [500, 400, 120, 60])
    eq(gt.visibility, [MISSING] * 10)

    assert visdrone.CATEGORY_NAMES == {
        0: "ignored regions", 1: "pedestrian", 2: "people", 3: "bicycle", 4: "car", 5: "van", 6: "truck",
        7: "tricycle", 8: "awning-tricycle", 9: "bus", 10: "motor", 11: "others"}
    assert {visdrone.CATEGORY_NAMES[c] for c in visdrone.EVAL_CATEGORIES} == {
        "pedestrian", "car", "van", "truck", "bus"}
    # category filtering: only pedestrians and cars are scored here; motor, ignored regions, others go
    ev = gt.evaluated()
    eq(ev.category, [1, 4, 1, 4, 1, 4])
    eq(gt.with_categories({10}).id, [4])
    eq(gt.objects().category, [1, 4, 1, 4, 10, 1, 4])


def test_visdrone_ignored_regions():
    gt = read_visdrone(VIS_GT)
    eq(gt.ignored_regions(1), [[0, 0, 100, 100], [700, 100, 50, 50]])  # category 0 and 11 (toolkit)
    eq(visdrone.ignored_regions(gt, 1, categories={visdrone.IGNORED_REGION}), [[0, 0, 100, 100]])
    eq(gt.ignored_regions(2), [[0, 0, 100, 100]])
    assert gt.ignored_regions(3).shape == (0, 4)


def test_covered_fraction_hand_boxes():
    region = [[0, 0, 100, 100]]
    boxes = [[50, 0, 100, 100],    # exactly 50 % inside
             [51, 0, 100, 100],    # 49 %
             [-10, -10, 20, 20],   # 10 x 10 of 20 x 20 = 25 %
             [10, 10, 20, 20],     # fully inside
             [200, 200, 5, 5],     # outside
             [50, 50, 0, 0],       # zero area, centre inside
             [150, 50, 0, 10]]     # zero area, outside
    eq(covered_fraction(boxes, region), [0.5, 0.49, 0.25, 1, 0, 1, 0])
    # union, not sum: two identical regions covering 30 % each still cover 30 %
    eq(covered_fraction([[0, 0, 10, 10]], [[0, 0, 3, 10], [0, 0, 3, 10]]), [0.3])
    # two disjoint halves add up, an overlapping third adds nothing
    eq(covered_fraction([[0, 0, 10, 10]], [[0, 0, 5, 10], [5, 0, 5, 10], [2, 2, 6, 6]]), [1.0])
    eq(covered_fraction([[0, 0, 10, 10]], np.zeros((0, 4))), [0.0])


def test_visdrone_drop_rule_50_percent():
    gt, res = read_visdrone(VIS_GT), read_visdrone(VIS_RES)
    # rows: (f1 id1 away) (f1 id7 50 %) (f1 id8 49 %) (f1 id9 56 % of the "others" box) (f2 id1) (f2 id7 50 %)
    #       (f3 id7: frame 3 has no ignored region)
    eq(visdrone.in_ignored_region(res, gt), [False, True, False, True, False, True, False])
    eq(visdrone.in_ignored_region(res, gt, categories={0}), [False, True, False, False, False, True, False])
    kept = visdrone.drop_ignored(res, gt)
    eq(kept.frame, [1, 1, 2, 3])
    eq(kept.id, [1, 8, 1, 7])
    # the toolkit cleans the ground truth with itself: regions (0, 11) go, the rest stays
    eq(visdrone.drop_ignored(gt, gt).category, [1, 4, 1, 4, 10, 1, 4])


# ------------------------------------------------------------------------------------------------
# UAVDT
# ------------------------------------------------------------------------------------------------
def test_uavdt_values():
    gt = read_uavdt_gt(UAV / "M0101_gt_whole.txt")
    assert isinstance(gt, uavdt.UAVDTTracks) and len(gt) == 6
    eq(gt.frame, [1, 1, 1, 2, 2, 3])
    eq(gt.id, [1, 2, 3, 1, 2, 1])
    eq(gt.xywh[1], [100, 120, 60, 30])
    eq(gt.out_of_view, [1, 1, 2, 1, 1, 3])
    eq(gt.occlusion, [1, 2, 1, 1, 3, 4])
    eq(gt.category, [1, 2, 3, 1, 2, 1])
    eq(gt.score, [MISSING] * 6)
    assert [uavdt.CATEGORY_NAMES[c] for c in gt.category[:3]] == ["car", "truck", "bus"]
    assert uavdt.OCCLUSION_NAMES[2] == "large-occ" and uavdt.OUT_OF_VIEW_NAMES[3] == "small-out"

    ign = read_uavdt_ignore(UAV / "M0101_gt_ignore.txt")
    eq(ign.frame, [1, 2])
    eq(ign.xywh, [[500, 0, 140, 60]] * 2)
    eq(ign.category, [-1, -1])


def test_uavdt_cars_only_and_ignore():
    gt = read_uavdt_gt(UAV / "M0101_gt_whole.txt")
    cars = uavdt.cars_only(gt)
    eq(cars.category, [uavdt.CAR] * 6)
    eq(gt.category, [1, 2, 3, 1, 2, 1])  # the input is not modified
    eq(cars.out_of_view, gt.out_of_view)
    ign = read_uavdt_ignore(UAV / "M0101_gt_ignore.txt")
    pred = Tracks(frame=[1, 1, 3], id=[1, 2, 3], xywh=[[570, 0, 140, 60], [571, 0, 140, 60], [570, 0, 140, 60]])
    eq(uavdt.in_ignored_region(pred, ign), [True, False, False])


def test_uavdt_attributes_and_sequence(tmp_path):
    attrs = read_uavdt_attributes(UAV / "M0101_attr.txt")
    assert list(attrs) == list(uavdt.ATTRIBUTE_NAMES) == [
        "daylight", "night", "fog", "low-alt", "medium-alt", "high-alt", "front-view", "side-view", "bird-view",
        "long-term"]
    assert [k for k, v in attrs.items() if v] == ["daylight", "medium-alt", "side-view"]
    seq = read_uavdt_sequence(UAV, "M0101", UAV / "M0101_attr.txt")
    assert len(seq.gt) == 6 and len(seq.ignore) == 2 and seq.attributes == attrs

    p = tmp_path / "M0001_attr.txt"
    p.write_text("1,0,0,0,1,0,0,1,0\n")
    with pytest.raises(DataFormatError, match=r"M0001_attr\.txt:1: expected one line of 10 comma-separated 0/1 "
                                              r"flags \(daylight, night, .*long-term\), got 9"):
        read_uavdt_attributes(p)
    p.write_text("1,0,0,0,2,0,0,1,0,0\n")
    with pytest.raises(DataFormatError, match=r"M0001_attr\.txt:1: column 5 \(medium-alt\) must be 0 or 1"):
        read_uavdt_attributes(p)
    with pytest.raises(ValueError):
        write_uavdt_attributes(p, {"daylight": True})


# ------------------------------------------------------------------------------------------------
# errors
# ------------------------------------------------------------------------------------------------
MOT_GT_COLS = ("expected 9 comma-separated columns (frame, id, bb_left, bb_top, bb_width, bb_height, conf, "
               "class, visibility)")
VIS_COLS = ("expected 10 comma-separated columns (frame_index, target_id, bbox_left, bbox_top, bbox_width, "
            "bbox_height, score, object_category, truncation, occlusion)")
UAV_COLS = ("expected 9 comma-separated columns (frame_index, target_id, bbox_left, bbox_top, bbox_width, "
            "bbox_height, out_of_view, occlusion, object_category)")


@pytest.mark.parametrize("read,path,message", [
    (read_mot_gt, FIX / "mot" / "malformed_gt.txt",
     f"malformed_gt.txt:3: {MOT_GT_COLS}, got 5 (column 6, bb_height, is missing)"),
    (read_visdrone, FIX / "visdrone" / "malformed.txt",
     f"malformed.txt:2: column 4 (bbox_top) is not a finite number: 'abc'; {VIS_COLS}"),
    (read_uavdt_gt, UAV / "malformed_gt_whole.txt",
     f"malformed_gt_whole.txt:2: column 5 (bbox_width) must be >= 0, got '-60'; {UAV_COLS}"),
], ids=["mot", "visdrone", "uavdt"])
def test_malformed_fixtures(read, path, message):
    with pytest.raises(DataFormatError) as e:
        read(path)
    assert str(e.value) == f"{path}:{message.split(':', 1)[1]}"
    assert e.value.path == str(path) and e.value.line == int(message.split(":")[1])
    assert isinstance(e.value, ValueError)


GOOD_GT = "1,1,912,484,97,109,0,7,1"


@pytest.mark.parametrize("bad,line,fragment", [
    ("1,1,912,484,97,109,0,7", 2, f"{MOT_GT_COLS}, got 8"),
    ("1,1,912,484,97,109,0,7,1,5", 2, "got 10"),
    ("1 1 912 484 97 109 0 7 1", 2, "got 1 (fields must be separated by commas"),
    ("1,1,912,484,97,-109,0,7,1", 2, "column 6 (bb_height) must be >= 0, got '-109'"),
    ("1,1,912,x484,97,109,0,7,1", 2, "column 4 (bb_top) is not a finite number: 'x484'"),
    ("1,1,nan,484,97,109,0,7,1", 2, "column 3 (bb_left) is not a finite number: 'nan'"),
    ("1.5,1,912,484,97,109,0,7,1", 2, "column 1 (frame) must be an integer, got '1.5'"),
    ("1,1,,484,97,109,0,7,1", 2, "column 3 (bb_left) is not a finite number: ''"),
], ids=["short", "long", "whitespace", "neg-height", "text", "nan", "frac-frame", "empty"])
def test_error_messages(tmp_path, bad, line, fragment):
    p = tmp_path / "gt.txt"
    p.write_text(f"{GOOD_GT}\n{bad}\n{GOOD_GT}\n")
    with pytest.raises(DataFormatError) as e:
        read_mot_gt(p)
    msg = str(e.value)
    assert msg.startswith(f"{p}:{line}: ") and fragment in msg
    assert "expected 9 comma-separated columns (frame, id, bb_left" in msg


def test_error_line_numbers_count_blank_lines(tmp_path):
    p = tmp_path / "det.txt"
    p.write_text("\n1,-1,1,2,3,4,0.5,-1,-1,-1\n\n   \n1,-1,1,2,3\n")
    with pytest.raises(DataFormatError, match=r"det\.txt:5: expected 10 or 7 comma-separated columns \(frame, "
                                              r"id, bb_left, bb_top, bb_width, bb_height, conf\[, x, y, z\]\), got 5"):
        read_mot_det(p)


def test_category_codes_checked(tmp_path):
    p = tmp_path / "v.txt"
    p.write_text("1,1,1,2,3,4,1,12,0,0\n")
    with pytest.raises(DataFormatError, match=r"v\.txt:1: column 8 \(object_category\) must be one of 0, 1, 2, "
                                              r".*11, got '12'"):
        read_visdrone(p)
    p.write_text("1,1,1,2,3,4,1,1,4\n")
    with pytest.raises(DataFormatError, match=r"v\.txt:1: column 9 \(object_category\) must be one of 1, 2, 3"):
        read_uavdt_gt(p)
    eq(read_uavdt_ignore(p).category, [4])  # ignore files carry their category column through unchecked


def test_lenient_syntax(tmp_path):
    """Accepted on purpose: CRLF, BOM, spaces around fields, one trailing comma, '3.0' for an integer."""
    p = tmp_path / "v.txt"
    p.write_bytes(b"\xef\xbb\xbf1, 1, 300, 200, 40, 80, 1, 1, 0, 0,\r\n\r\n2.0,1,302,201,40,80,1,1,0,0\r\n")
    t = read_visdrone(p)
    eq(t.frame, [1, 2])
    eq(t.xywh[:, 0], [300, 302])


@pytest.mark.parametrize("read", [read_mot_gt, read_mot_det, read_mot_results, read_seqinfo, read_visdrone,
                                  read_uavdt_gt, read_uavdt_ignore, read_uavdt_attributes])
def test_missing_file_names_path(tmp_path, read):
    missing = tmp_path / "nowhere" / "file.txt"
    with pytest.raises(FileNotFoundError) as e:
        read(missing)
    assert str(missing) in str(e.value) and e.value.filename == str(missing)


# ------------------------------------------------------------------------------------------------
# a data set root (data=mot17|visdrone|uavdt data.root=PATH): tracking_rl.mot.datasets
# ------------------------------------------------------------------------------------------------
def _data(root, fmt="mot", **over):
    from omegaconf import OmegaConf

    node = {"format": fmt, "root": str(root), "train_split": "train", "eval_split": "test", "sequences": None,
            "detections": "det", "classes": None, "image_size": [1920, 1080]}
    return OmegaConf.create({**node, **over})


GT_ROWS = "1,1,10,20,30,40,1,1,1\n2,1,11,20,30,40,1,1,1\n3,1,12,20,30,40,1,1,1\n"
DET_ROWS = "1,-1,10,20,30,40,0.9\n2,-1,11,20,30,40,0.8\n3,-1,12,20,30,40,1\n"


def _mot_split(root, names=("SEQ-01", "SEQ-02"), split="test", gt=GT_ROWS, det=DET_ROWS, length=3):
    for name in names:
        d = root / split / name
        (d / "gt").mkdir(parents=True)
        (d / "det").mkdir()
        write_seqinfo(d / "seqinfo.ini", SeqInfo(name=name, frame_rate=30, seq_length=length, im_width=1920,
                                                 im_height=1080))
        (d / "gt" / "gt.txt").write_text(gt)
        (d / "det" / "det.txt").write_text(det)
    return root / split


def test_a_mot_split_loads(tmp_path):
    from tracking_rl.mot.datasets import load_split

    _mot_split(tmp_path)
    (tmp_path / "test" / "README.txt").write_text("plain files in a split are not looked at\n")
    seqs = load_split(_data(tmp_path), "eval")
    assert [s.name for s in seqs] == ["SEQ-01", "SEQ-02"] and [s.num_frames for s in seqs] == [3, 3]
    eq(seqs[0].detections.score, [0.9, 0.8, 1])


def test_a_stray_folder_in_a_mot_split_is_an_error(tmp_path):
    """A folder without seqinfo.ini beside valid sequences used to be skipped silently."""
    from tracking_rl.mot.datasets import load_split

    split = _mot_split(tmp_path)
    (split / "SEQ-03" / "gt").mkdir(parents=True)  # e.g. an unpacked archive missing its seqinfo.ini
    with pytest.raises(FileNotFoundError) as e:
        load_split(_data(tmp_path), "eval")
    assert str(e.value) == (
        f"data: {split / 'SEQ-03'} is not a MOTChallenge sequence (no seqinfo.ini), but every folder in the split "
        f"must be one (1 without: ['SEQ-03']); move the stray folder out of {split}, add its seqinfo.ini, or "
        f"list the sequences to read with data.sequences=[...]")
    # the way out it names: data.sequences picks the sequences, other folders aside
    assert [s.name for s in load_split(_data(tmp_path, sequences=["SEQ-01", "SEQ-02"]), "eval")] == ["SEQ-01", "SEQ-02"]
    with pytest.raises(FileNotFoundError, match=r"SEQ-03 is not a MOTChallenge sequence .* every folder listed in "
                                                r"data\.sequences must be one"):
        load_split(_data(tmp_path, sequences=["SEQ-01", "SEQ-03"]), "eval")


def test_an_empty_gt_file_is_an_error(tmp_path):
    """An empty gt.txt used to be scored (HOTA 0, MOTA -10)."""
    from tracking_rl.mot.datasets import load_split

    split = _mot_split(tmp_path)
    gt = split / "SEQ-02" / "gt" / "gt.txt"
    gt.write_text("\n")
    with pytest.raises(DataFormatError) as e:
        load_split(_data(tmp_path), "eval")
    assert str(e.value) == (f"{gt}: the ground-truth file has no rows; expected the sequence's annotations (the "
                            "reward and the metrics need them: an empty file would score HOTA 0)")


@pytest.mark.parametrize("fmt", ["visdrone", "uavdt"])
def test_an_empty_gt_file_is_an_error_visdrone_uavdt(tmp_path, fmt):
    from tracking_rl.mot.datasets import load_split

    dets = tmp_path / "dets"
    dets.mkdir()
    (dets / "S1.txt").write_text(DET_ROWS)
    if fmt == "visdrone":
        (tmp_path / "test" / "annotations").mkdir(parents=True)
        gt = tmp_path / "test" / "annotations" / "S1.txt"
    else:
        (tmp_path / "test").mkdir()
        gt = tmp_path / "test" / "S1_gt_whole.txt"
    gt.write_text("")
    with pytest.raises(DataFormatError, match="^" + re.escape(f"{gt}: the ground-truth file has no rows")):
        load_split(_data(tmp_path, fmt, detections=str(dets)), "eval")


@pytest.mark.parametrize("which,rows,line,frame", [
    ("gt", GT_ROWS + "4,1,13,20,30,40,1,1,1\n", 4, "4"),          # used to extend the sequence to 4 frames
    ("det", DET_ROWS + "\n7,-1,13,20,30,40,0.5\n", 5, "7"),
], ids=["gt", "det"])
def test_a_row_past_seq_length_is_an_error(tmp_path, which, rows, line, frame):
    from tracking_rl.mot.datasets import load_split

    split = _mot_split(tmp_path)
    path = split / "SEQ-01" / which / f"{which}.txt"
    path.write_text(rows)
    cols = MOT_GT_COLS if which == "gt" else DET_COLS
    with pytest.raises(DataFormatError) as e:
        load_split(_data(tmp_path), "eval")
    assert str(e.value) == (f"{path}:{line}: column 1 (frame) must be <= 3, the sequence's last frame (seqLength of "
                            f"{split / 'SEQ-01' / 'seqinfo.ini'}), got '{frame}'; {cols}")
    assert e.value.line == line


def test_a_detection_directory_row_past_seq_length_or_unscored_is_an_error(tmp_path):
    from tracking_rl.mot.datasets import load_split

    split = _mot_split(tmp_path)
    dets = tmp_path / "dets"
    dets.mkdir()
    (dets / "SEQ-01.txt").write_text(DET_ROWS)
    (dets / "SEQ-02.txt").write_text("1,-1,10,20,30,40,0.9\n5,-1,10,20,30,40,0.9\n")
    with pytest.raises(DataFormatError, match="^" + re.escape(
            f"{dets / 'SEQ-02.txt'}:2: column 1 (frame) must be <= 3, the sequence's last frame (seqLength of "
            f"{split / 'SEQ-02' / 'seqinfo.ini'}), got '5'")):
        load_split(_data(tmp_path, detections=str(dets)), "eval")
    (dets / "SEQ-02.txt").write_text("1,-1,10,20,30,40\n")   # no confidence: used to fail in detections_from_tracks
    with pytest.raises(DataFormatError, match="^" + re.escape(f"{dets / 'SEQ-02.txt'}:1: ") + r".*got 6 \(column 7, conf, is missing\)"):
        load_split(_data(tmp_path, detections=str(dets)), "eval")
    (dets / "SEQ-02.txt").write_text("1,-1,10,20,30,40,-0.3\n")
    with pytest.raises(DataFormatError, match="^" + re.escape(f"{dets / 'SEQ-02.txt'}:1: ") + r"column 7 \(conf\) must be in \[0, 1\], "
                                              r"got '-0\.3'"):
        load_split(_data(tmp_path, detections=str(dets)), "eval")
