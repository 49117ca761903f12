"""The nano detector's parts without trained weights: layout, decoding, NMS, masks, assignment, loss, weights files."""
from __future__ import annotations

import copy
import math

import pytest
import torch
from tensordict import TensorDict

from tracking_rl.perception.dataset import render_dataset
from tracking_rl.perception.loss import assign_cells, detection_loss
from tracking_rl.perception.nano import (
    PROTO_STRIDE, STRIDE, NanoDetSeg, cell_centres, count_parameters, decode_boxes, fuse_conv_bn, postprocess, up2,
)
from tracking_rl.perception.nano_predictor import NanoPredictor, model_size
from tracking_rl.perception.predictor import check_predictions
from tracking_rl.perception.weights import WeightsError, load_weights, save_weights
from tracking_rl.transforms.fuse import FuseTransform, fuse_detections, fused_confidence


def inv_softplus(y: float) -> float:
    return math.log(math.expm1(y))


def test_shapes_and_size_budget():
    m = NanoDetSeg(num_classes=2, width=16, num_protos=8)
    head, protos = m(torch.rand(2, 3, 128, 96))
    assert head.shape == (2, 5 + 2 + 8, 128 // STRIDE, 96 // STRIDE)
    assert protos.shape == (2, 8, 128 // PROTO_STRIDE, 96 // PROTO_STRIDE)
    assert count_parameters(NanoDetSeg()) < 1_000_000  # the "nano": under about 1M parameters


def test_up2_is_nearest_upsampling():
    x = torch.arange(24.0).view(1, 2, 3, 4)
    assert torch.equal(up2(x), torch.nn.functional.interpolate(x, scale_factor=2.0, mode="nearest"))
    xc = x.contiguous(memory_format=torch.channels_last)
    assert torch.equal(up2(xc), up2(x))


def test_fused_batchnorm_gives_the_same_outputs():
    torch.manual_seed(0)
    m = NanoDetSeg(width=8)
    m.train()
    for _ in range(3):  # move the running statistics away from their initial values
        m(torch.rand(4, 3, 64, 64))
    m.eval()
    x = torch.rand(2, 3, 64, 64)
    with torch.no_grad():
        a = m(x)
        b = fuse_conv_bn(copy.deepcopy(m))(x)
    for u, v in zip(a, b):
        assert torch.allclose(u, v, atol=1e-4)


def test_cell_centres_and_decoding():
    c = cell_centres(2, 3)
    assert c.tolist() == [[4, 4], [12, 4], [20, 4], [4, 12], [12, 12], [20, 12]]
    raw = torch.tensor([[inv_softplus(1.0), inv_softplus(0.5), inv_softplus(2.0), inv_softplus(0.25)]])
    box = decode_boxes(raw, torch.tensor([[12.0, 4.0]]))
    assert torch.allclose(box, torch.tensor([[12 - 8.0, 4 - 4.0, 12 + 16.0, 4 + 2.0]]), atol=1e-5)


def _head_with(model, gh, gw, cells):
    """A raw head [1, ch, gh, gw] whose only confident cells are ``cells``: (row, col, logit, dists, coef)."""
    c, k = model.num_classes, model.num_protos
    head = torch.full((1, 5 + c + k, gh, gw), -20.0)
    head[:, 1 + c:5 + c] = 0.0
    head[:, 5 + c:] = 0.0
    for row, col, logit, dists, coef in cells:
        head[0, 0, row, col] = logit
        head[0, 1, row, col] = 20.0
        head[0, 1 + c:5 + c, row, col] = torch.tensor([inv_softplus(d / STRIDE) for d in dists])
        head[0, 5 + c:, row, col] = torch.atanh(torch.as_tensor(coef))
    return head


def test_postprocess_decodes_suppresses_and_pads():
    m = NanoDetSeg(width=8, num_protos=2)
    gh, gw = 8, 8
    cells = [
        (2, 2, 3.0, (8.0, 8.0, 8.0, 8.0), [0.5, 0.0]),    # box (12, 12, 28, 28) around centre (20, 20)
        (2, 3, 2.0, (16.0, 8.0, 0.0001, 8.0), [0.5, 0.0]),  # nearly the same box: suppressed
        (6, 6, 1.0, (4.0, 4.0, 4.0, 4.0), [-0.5, 0.0]),   # a separate small box (48, 48, 56, 56)
    ]
    head = _head_with(m, gh, gw, cells)
    protos = torch.zeros(1, 2, 32, 32)
    protos[:, 0] = 4.0
    out = postprocess(m, head, protos, conf=0.3, iou=0.5, max_det=4, mask_size=7, image_size=(64, 64))
    check_predictions(out, 1, 4, 7)
    assert out["valid"][0].tolist() == [True, True, False, False]
    assert torch.allclose(out["boxes"][0, 0], torch.tensor([12.0, 12.0, 28.0, 28.0]), atol=1e-3)
    assert torch.allclose(out["boxes"][0, 1], torch.tensor([48.0, 48.0, 56.0, 56.0]), atol=1e-3)
    assert out["obj_prob"][0, 0] == pytest.approx(torch.sigmoid(torch.tensor(3.0)).item(), abs=1e-6)
    # constant prototypes: each mask cell is sigmoid(coef . 4)
    assert torch.allclose(out["mask_prob"][0, 0], torch.full((7, 7), torch.sigmoid(torch.tensor(2.0)).item()), atol=1e-5)
    assert not out["masks"][0, 1].any()
    assert torch.count_nonzero(out["boxes"][0, 2:]) == 0
    one = postprocess(m, head, protos, conf=0.3, iou=0.5, max_det=1, mask_size=7, image_size=(64, 64))
    assert one["valid"][0].tolist() == [True]


def test_postprocess_keeps_images_apart():
    m = NanoDetSeg(width=8, num_protos=2)
    a = _head_with(m, 8, 8, [(2, 2, 3.0, (8.0, 8.0, 8.0, 8.0), [0.0, 0.0])])
    b = _head_with(m, 8, 8, [])
    out = postprocess(m, torch.cat([b, a, a]), torch.zeros(3, 2, 32, 32), conf=0.3, iou=0.5, max_det=2,
                      mask_size=7, image_size=(64, 64))
    assert out["valid"].sum(1).tolist() == [0, 1, 1]  # the same box in two images is not suppressed


def test_assignment_centre_sampling_small_boxes_and_overlaps():
    boxes = torch.tensor([[[0.0, 0.0, 32.0, 32.0], [13.0, 13.0, 15.0, 15.0], [40.0, 40.0, 56.0, 64.0]]])
    valid = torch.tensor([[True, True, False]])
    a = assign_cells(boxes, valid, (8, 8), radius=2.5).view(8, 8)
    # the tiny box holds no cell centre: it gets the cell containing its centre (14, 14) -> row 1, col 1,
    # which the big box also covers: the smaller box wins
    assert a[1, 1] == 1
    assert (a[:4, :4] >= 0).all() and ((a[:4, :4] == 0).sum() == 15)
    assert (a[4:, :] == -1).all() and (a[:, 4:] == -1).all()  # the invalid box claims nothing


def test_loss_falls_when_overfitting_a_few_frames():
    torch.manual_seed(0)
    ds = render_dataset(8, 64, 64, seed=3, targets=(1, 3), occluders=0, altitude=(6.0, 10.0))
    images, targets = ds.images, [ds.target(i) for i in range(len(ds))]
    m = NanoDetSeg(width=8)
    opt = torch.optim.AdamW(m.parameters(), lr=5e-3)
    first = None
    for _ in range(40):
        head, protos = m(images.float() / 255)
        loss, parts = detection_loss(m, head, protos, targets, box_gain=5.0, mask_gain=2.0, radius=2.5)
        opt.zero_grad()
        loss.backward()
        opt.step()
        first = first or parts
    assert parts["positives"] > 0
    assert parts["box"] < 0.7 * first["box"] and parts["mask"] < 0.8 * first["mask"] and parts["iou"] > first["iou"]


def test_model_size_rounding():
    assert model_size(480, 640, 128) == (96, 128)
    assert model_size(128, 128, 128) == (128, 128)
    assert model_size(96, 128, 128) == (96, 128)
    assert model_size(100, 130, 128) == (96, 128)


def test_predictor_rejects_bad_frames_and_options():
    p = NanoPredictor(NanoDetSeg(width=8), 64)
    with pytest.raises(ValueError, match="uint8 frames"):
        p(torch.rand(1, 3, 64, 64))
    with pytest.raises(ValueError, match="perception.conf"):
        NanoPredictor(NanoDetSeg(width=8), 64, conf=1.5)
    with pytest.raises(ValueError, match="perception.max_det"):
        NanoPredictor(NanoDetSeg(width=8), 64, max_det=0)


def test_weights_round_trip_and_errors(tmp_path):
    torch.manual_seed(1)
    m = NanoDetSeg(num_classes=2, width=8, num_protos=4).eval()
    path = save_weights(tmp_path / "w" / "nano.pt", m, 64, {"note": "test"})
    m2, width, meta = load_weights(path)
    assert width == 64 and meta == {"note": "test"} and (m2.num_classes, m2.width, m2.num_protos) == (2, 8, 4)
    x = torch.rand(1, 3, 64, 64)
    with torch.no_grad():
        assert torch.equal(m(x)[0], m2(x)[0])
    missing = tmp_path / "nope.pt"
    with pytest.raises(FileNotFoundError, match="nope.pt"):
        load_weights(missing)
    bad = tmp_path / "corrupt.pt"
    bad.write_bytes(b"\x00not a torch file" * 10)
    with pytest.raises(WeightsError, match="corrupt.pt.*not a readable torch.save file"):
        load_weights(bad)
    other = tmp_path / "other.pt"
    torch.save({"format": "something else"}, other)
    with pytest.raises(WeightsError, match="other.pt.*is not a tracking_rl.perception.nano weights file"):
        load_weights(other)
    state = torch.load(path, weights_only=True)
    state["arch"]["width"] = 16
    torch.save(state, tmp_path / "mismatch.pt")
    with pytest.raises(WeightsError, match="mismatch.pt.*does not fit the architecture"):
        load_weights(tmp_path / "mismatch.pt")


# ---------------------------------------------------------------------------------------------- fusion
def test_fused_confidence_modes():
    conf = torch.tensor([0.4, 0.4, 0.9])
    prob = torch.zeros(3, 2, 2)
    prob[0] = torch.tensor([[1.0, 0.8], [0.2, 0.0]])  # object cells: 1.0 and 0.8 -> mean 0.9
    prob[1] = 0.3                                     # no object cell
    prob[2] = torch.tensor([[0.6, 0.6], [0.6, 0.6]])
    w = fused_confidence(conf, prob, "weighted", weight=0.25, mask_threshold=0.5)
    assert torch.allclose(w, torch.tensor([0.25 * 0.4 + 0.75 * 0.9, 0.0, 0.25 * 0.9 + 0.75 * 0.6]))
    p = fused_confidence(conf, prob, "product", 0.5, 0.5)
    assert torch.allclose(p, torch.tensor([0.4 * 0.9, 0.0, 0.9 * 0.6]))
    assert torch.equal(fused_confidence(conf, prob, "box", 0.5, 0.5), conf)
    with pytest.raises(ValueError, match="perception.fuse.mode"):
        fused_confidence(conf, prob, "max", 0.5, 0.5)


def test_fuse_detections_tightens_boxes_to_the_mask():
    boxes = torch.tensor([[10.0, 20.0, 30.0, 40.0]])
    prob = torch.zeros(1, 4, 4)
    prob[0, 1:3, 2] = 0.9  # rows 1-2, column 2 of a 4x4 grid over a 20x20 box (5 px cells)
    fused, c = fuse_detections(boxes, torch.tensor([0.5]), prob, "product", 0.5, 0.5)
    assert torch.allclose(fused, torch.tensor([[20.0, 25.0, 25.0, 35.0]]))
    assert torch.allclose(c, torch.tensor([0.45]))
    same, c2 = fuse_detections(boxes, torch.tensor([0.5]), None, "product", 0.5, 0.5)
    assert torch.equal(same, boxes) and torch.equal(c2, torch.tensor([0.5]))


def test_fuse_transform_reads_soft_masks_and_validates():
    det = TensorDict({
        "boxes": torch.tensor([[[0.0, 0.0, 8.0, 8.0]]]), "obj_prob": torch.tensor([[0.8]]),
        "cls_prob": torch.tensor([[0.5]]), "mask_prob": torch.full((1, 1, 2, 2), 0.7),
        "masks": torch.ones(1, 1, 2, 2, dtype=torch.bool),
    }, batch_size=[1])
    fuse = FuseTransform("weighted", weight=0.5, mask_threshold=0.5)
    td = fuse.forward(TensorDict({"detections": det}, batch_size=[1]))
    assert td["detections", "confidence"].item() == pytest.approx(0.5 * 0.4 + 0.5 * 0.7)
    with pytest.raises(ValueError, match="perception.fuse.weight"):
        FuseTransform("weighted", weight=2.0, mask_threshold=0.5)
    with pytest.raises(ValueError, match="perception.fuse.mode"):
        FuseTransform("sum", 0.5, 0.5)
