"""Held-out perception metrics: mask pasting, COCO matching, the metrics of a perfect predictor, the classical
reference predictor and the ``tracking_rl.perception_evaluate`` app."""
import json
from pathlib import Path

import pytest
import torch
from hydra import compose, initialize_config_dir
from torchvision.ops import roi_align

from tracking_rl.perception.classical_predictor import ClassicalPredictor
from tracking_rl.perception.dataset import render_dataset
from tracking_rl.perception.metrics import _at_fp, mask_iou, match_detections, paste_masks, perception_metrics
from tracking_rl.perception.nano import NanoDetSeg
from tracking_rl.perception.nano_predictor import NanoPredictor
from tracking_rl.perception.predictor import check_predictions
from tracking_rl.perception_evaluate import evaluate

ROOT = Path(__file__).resolve().parents[1]
M = 28


def box_grid(masks: torch.Tensor, boxes: torch.Tensor, size: int = M) -> torch.Tensor:
    """Full-frame masks ``[n, H, W]`` -> soft box-grid masks ``[n, size, size]`` (RoIAlign, aligned: the
    predictor contract's convention)."""
    if masks.shape[0] == 0:
        return torch.zeros(0, size, size)
    rois = torch.cat([torch.arange(masks.shape[0], dtype=torch.float32)[:, None], boxes.float()], 1)
    return roi_align(masks.float()[:, None], rois, (size, size), spatial_scale=1.0, sampling_ratio=2,
                     aligned=True)[:, 0]


class LabelPredictor:
    """Test fixture: a perfect predictor that looks each frame up in ``dataset`` and returns its labelled boxes
    (scores 1) and their box-grid masks; ``keep_every=2`` drops every other box."""

    num_classes, segments, mask_size = 1, True, M

    def __init__(self, dataset, max_det: int = 16, keep_every: int = 1):
        self.ds, self.max_det, self.keep_every = dataset, max_det, keep_every

    def __call__(self, images):
        b, d = images.shape[0], self.max_det
        out = {"boxes": torch.zeros(b, d, 4), "obj_prob": torch.zeros(b, d), "cls_prob": torch.zeros(b, d),
               "labels": torch.zeros(b, d, dtype=torch.int64), "valid": torch.zeros(b, d, dtype=torch.bool),
               "mask_prob": torch.zeros(b, d, M, M)}
        flat = self.ds.images.flatten(1)
        for k in range(b):
            i = int((flat == images[k].flatten()).all(1).nonzero()[0])
            tgt = self.ds.target(i)
            sel = torch.arange(tgt["boxes"].shape[0])[:: self.keep_every][:d]
            n = sel.numel()
            out["boxes"][k, :n] = tgt["boxes"][sel]
            out["obj_prob"][k, :n] = out["cls_prob"][k, :n] = 1.0
            out["labels"][k, :n] = tgt["labels"][sel]
            out["valid"][k, :n] = True
            out["mask_prob"][k, :n] = box_grid(tgt["masks"][sel], tgt["boxes"][sel])
        out["masks"] = out["mask_prob"] >= 0.5
        return out


@pytest.fixture(scope="module")
def frames():
    return render_dataset(12, 96, 96, 300_123, targets=(2, 6), occluders=(0, 2), batch=6)


# ---------------------------------------------------------------------------------------------- paste_masks
def test_paste_masks_inverts_the_box_grid_convention():
    h, w = 60, 80
    yy, xx = torch.meshgrid(torch.arange(h) + 0.5, torch.arange(w) + 0.5, indexing="ij")
    disc = ((xx - 30.0) ** 2 + (yy - 25.0) ** 2) <= 14.0 ** 2
    ellipse = ((xx - 60.0) / 9.0) ** 2 + ((yy - 40.0) / 15.0) ** 2 <= 1.0
    masks = torch.stack([disc, ellipse])
    boxes = torch.tensor([[16.0, 11.0, 45.0, 40.0], [51.0, 25.0, 70.0, 56.0]])  # the masks' tight boxes
    for size in (7, 28, 56):  # coarser and finer than the pixels
        pasted = paste_masks(box_grid(masks, boxes, size), boxes, h, w)
        assert pasted.shape == (2, h, w) and pasted.dtype == torch.float32
        iou = mask_iou(pasted >= 0.5, masks)
        assert bool((iou > 0.9).all()), (size, iou)


def test_paste_masks_of_an_all_ones_grid_fills_exactly_the_box():
    boxes = torch.tensor([[3.0, 5.0, 17.0, 9.0], [0.0, 0.0, 40.0, 30.0], [10.25, 2.5, 12.75, 20.0]])
    pasted = paste_masks(torch.ones(3, M, M), boxes, 30, 40)
    want = torch.zeros(3, 30, 40)
    want[0, 5:9, 3:17] = 1.0
    want[1] = 1.0
    want[2, 2:20, 10:13] = 1.0  # the pixels whose centres (c + 0.5, r + 0.5) lie in the box
    assert torch.equal(pasted > 0, want > 0) and torch.allclose(pasted, want, atol=1e-6)
    assert paste_masks(torch.ones(0, M, M), torch.zeros(0, 4), 30, 40).shape == (0, 30, 40)


# ---------------------------------------------------------------------------------------------- matching
def test_match_detections_follows_the_coco_greedy_rule():
    gt = torch.tensor([[0.0, 0.0, 10.0, 10.0], [20.0, 20.0, 30.0, 30.0], [50.0, 50.0, 60.0, 60.0]])
    pred = torch.tensor([
        [0.0, 0.0, 10.0, 10.0],    # 0: exact on gt 0, best score
        [0.0, 0.0, 10.0, 9.0],     # 1: a duplicate of gt 0 (IoU 0.9), lower score -> FP
        [21.0, 21.0, 31.0, 31.0],  # 2: on gt 1 (IoU 81 / 119 = 0.68)
        [50.0, 50.0, 60.0, 53.0],  # 3: on gt 2 at IoU 0.3 -> FP, gt 2 missed
        [80.0, 80.0, 90.0, 90.0],  # 4: nothing there -> FP
    ])
    scores = torch.tensor([0.9, 0.95, 0.5, 0.7, 0.6])  # the duplicate scores higher: it takes gt 0
    tp, matched = match_detections(pred, scores, gt)
    assert tp.tolist() == [False, True, True, False, False]
    assert matched.tolist() == [-1, 0, 1, -1, -1]
    tp, matched = match_detections(pred, scores, gt, iou_threshold=0.25)
    assert tp.tolist() == [False, True, True, True, False] and matched.tolist() == [-1, 0, 1, 2, -1]
    # labels: a detection of another class matches nothing
    tp, _ = match_detections(pred[:1], scores[:1], gt[:1], pred_labels=torch.tensor([1]), gt_labels=torch.tensor([0]))
    assert tp.tolist() == [False]
    tp, matched = match_detections(torch.zeros(0, 4), torch.zeros(0), gt)
    assert tp.shape == (0,) and matched.shape == (0,)
    tp, matched = match_detections(pred, scores, torch.zeros(0, 4))
    assert not tp.any() and (matched == -1).all()


# ---------------------------------------------------------------------------------------------- metrics
def test_a_perfect_predictor_scores_perfectly(frames):
    m = perception_metrics(LabelPredictor(frames), frames, batch=5)
    objects = int(frames.offsets[-1])
    assert m["frames"] == len(frames) and m["objects"] == objects > 20
    assert m["map_50"] == pytest.approx(1.0, abs=1e-6) and m["map_50_95"] == pytest.approx(1.0, abs=1e-6)
    assert m["segm_map_50"] > 0.95
    assert m["mask_iou"] > 0.9 and m["mask_iou_count"] == objects
    assert 0.0 <= m["occluded_share"] <= 1.0
    for row in ("boxes", "fused"):
        r = m[row]
        assert r["tp"] == objects and r["fp"] == 0 and r["fn"] == 0, row
        assert r["precision"] == 1.0 and r["recall"] == 1.0 and r["fn_rate"] == 0.0 and r["fp_per_frame"] == 0.0
    assert m["boxes"]["mean_iou"] == pytest.approx(1.0)
    assert m["fused"]["mean_iou"] > 0.8  # the fused boxes are the box-grid masks' extents
    json.dumps(m)  # plain numbers only


def test_dropping_every_other_box_halves_the_recall(frames):
    m = perception_metrics(LabelPredictor(frames, keep_every=2), frames, batch=64)
    kept = sum((frames.num_targets(i) + 1) // 2 for i in range(len(frames)))
    r = m["boxes"]
    assert r["tp"] == kept and r["fp"] == 0 and r["fn"] == m["objects"] - kept
    assert r["recall"] == pytest.approx(0.5, abs=0.1) and r["fn_rate"] == pytest.approx(1.0 - r["recall"])
    assert m["map_50"] == pytest.approx(r["recall"], abs=0.02)  # precision 1 up to the recall reached


def test_the_untrained_nano_predictor_runs_through_the_metrics(frames):
    torch.manual_seed(0)
    net = NanoDetSeg()
    m = perception_metrics(NanoPredictor(net, 128, conf=0.0), frames, batch=8)  # plumbing only: no skill
    assert m["frames"] == len(frames) and 0.0 <= m["map_50"] < 0.5 and 0.0 <= m["segm_map_50"] < 0.5
    assert m["boxes"]["tp"] == m["boxes"]["fp"] == 0 and m["boxes"]["fn_rate"] == 1.0  # scores ~1e-4 < 0.5
    plain = perception_metrics(NanoPredictor(net, 128, conf=0.0, segment=False), frames, batch=8)
    assert plain["segm_map_50"] is None and plain["mask_iou"] is None and plain["mask_iou_count"] == 0
    assert {k: v for k, v in plain["fused"].items()} == plain["boxes"]  # no masks: fused = boxes
    assert plain["map_50"] == pytest.approx(m["map_50"])


# ---------------------------------------------------------------------------------------------- classical
def test_classical_predictor_meets_the_contract_and_finds_lone_targets():
    easy = render_dataset(24, 96, 96, 300_321, targets=1, occluders=0, batch=12)
    pred = ClassicalPredictor(max_det=8, mask_size=M)
    out = pred(easy.images[:5])
    check_predictions(out, 5, 8, M, who="ClassicalPredictor")
    conf = out["obj_prob"] * out["cls_prob"]
    assert bool((conf[:, :-1] >= conf[:, 1:]).all())  # best first, invalid slots (zero) last
    assert not out["boxes"][~out["valid"]].any() and torch.equal(out["masks"], out["mask_prob"] >= 0.5)
    m = perception_metrics(pred, easy, batch=16)
    assert m["boxes"]["recall"] >= 0.8 and m["mask_iou"] > 0.8, m["boxes"]  # measured: recall 1.0, mask IoU 0.91


# ---------------------------------------------------------------------------------------------- the app
TINY_SETS = ["~sets", ("+sets={a:{num_frames:4,width:64,height:64,targets:[1,3],occluders:[0,1],batch:4},"
                       "b:{seed_offset:1,num_frames:3,width:80,height:64,targets:3,occluders:1,batch:3}}")]


def compose_app(*overrides):
    with initialize_config_dir(version_base="1.3", config_dir=str(ROOT / "conf")):
        return compose("perception_evaluate", overrides=list(overrides))


def test_the_config_composes_with_the_held_out_sets():
    cfg = compose_app()
    assert cfg.predictor == "nano" and cfg.weights is None and cfg.seed == 300_000
    assert {"standard", "crowded"} <= set(cfg.sets) and list(cfg.sets.crowded.targets) == [8, 12]
    assert cfg.fuse.mode == "weighted"


def test_the_app_writes_eval_json_report_md_and_png(tmp_path, capsys):
    res = evaluate(compose_app("predictor=classical", *TINY_SETS), tmp_path)
    saved = json.loads((tmp_path / "eval.json").read_text())
    assert set(saved) == {"a", "b"} == set(res)
    for name, m in saved.items():
        assert m["predictor"] == "classical" and m["frames"] == {"a": 4, "b": 3}[name]
        for key in ("map_50", "map_50_95", "segm_map_50", "mask_iou", "mask_iou_count", "occluded_share", "render"):
            assert key in m
        for row in ("boxes", "fused"):
            assert {"tp", "fp", "fn", "precision", "recall", "fn_rate", "fp_per_frame", "mean_iou"} <= set(m[row])
    assert saved["b"]["render"]["seed"] == 300_001 and saved["b"]["render"]["width"] == 80
    md = (tmp_path / "report.md").read_text()
    assert "| boxes |" in md and "| fused |" in md and "FN rate" in md and "mAP@0.5:0.95" in md
    assert "| boxes |" in capsys.readouterr().out
    assert (tmp_path / "report.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_app_fails_on_missing_weights(tmp_path):
    with pytest.raises(FileNotFoundError, match="nano weights"):
        evaluate(compose_app(f"weights={tmp_path / 'none.pt'}", *TINY_SETS), tmp_path)
    assert not (tmp_path / "eval.json").exists()


def test_the_fused_row_at_equal_false_positives():
    # fused confidences and whether each detection is a true positive, over two frames
    ranked = [(torch.tensor([0.9, 0.6, 0.3]), torch.tensor([True, False, True])),
              (torch.tensor([0.8, 0.5, 0.0]), torch.tensor([True, True, False]))]
    # sorted: 0.9 T, 0.8 T, 0.6 F, 0.5 T, 0.3 T, 0.0 F -> at most 1 FP: down to 0.3 (4 TP, 1 FP)
    r = _at_fp(ranked, max_fp=1, frames=2, objects=6)
    assert r["threshold"] == pytest.approx(0.3) and (r["tp"], r["fp"], r["fn"]) == (4, 1, 2) and r["fp_per_frame"] == 0.5
    r0 = _at_fp(ranked, max_fp=0, frames=2, objects=6)
    assert r0["threshold"] == pytest.approx(0.8) and (r0["tp"], r0["fp"]) == (2, 0)
    # a confidence of 0 (an empty mask) is never an operating point
    assert _at_fp(ranked, max_fp=5, frames=2, objects=6)["threshold"] == pytest.approx(0.3)


def test_the_perfect_predictor_at_equal_false_positives(frames):
    m = perception_metrics(LabelPredictor(frames), frames, batch=8)
    eq = m["fused_at_boxes_fp"]
    assert eq["fp"] == 0 and eq["tp"] == m["objects"] and eq["fn"] == 0
