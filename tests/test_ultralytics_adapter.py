"""UltralyticsPredictor on real ultralytics YOLOv8 models built from their YAML definitions (no weights, no
network): the predictor contract holds, boxes / scores / labels equal what ultralytics itself returns for the same
frame read from a PNG file (so the RGB -> BGR hand-over is right), the box-grid masks equal a crop + resize of
ultralytics' full-frame masks, padding and truncation, the load errors, and the adapter inside
DetectTransform. Skipped where the optional ultralytics package is not installed."""
import os
import socket
import sys
import tempfile
from pathlib import Path

import pytest

os.environ.setdefault("YOLO_OFFLINE", "1")  # ultralytics: no online check at import, no usage events
os.environ.setdefault("YOLO_CONFIG_DIR", str(Path(tempfile.gettempdir()) / "tracking-rl-test-ultralytics"))
ultralytics = pytest.importorskip("ultralytics")

import cv2  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402
from tensordict import TensorDict  # noqa: E402
from torchrl.data import Composite, Unbounded  # noqa: E402

from tracking_rl.perception.classical import box_bounds  # noqa: E402
from tracking_rl.perception.dataset import render_dataset  # noqa: E402
from tracking_rl.perception.detect import DetectTransform  # noqa: E402
from tracking_rl.perception.predictor import check_predictions  # noqa: E402
from tracking_rl.perception.ultralytics_adapter import UltralyticsPredictor, box_grid_masks  # noqa: E402

W, H = 128, 96
OPTS = dict(conf=0.0, imgsz=128, max_det=16)  # an untrained model's confidences are tiny: keep every box


@pytest.fixture(autouse=True)
def no_network(monkeypatch):
    """Fail a test in which anything (ultralytics: downloads, checks, events) tries to reach the network."""
    tried = []

    def refuse(*args, **kwargs):
        tried.append(args[:2])
        raise OSError("tests: network access refused")

    monkeypatch.setattr(socket, "getaddrinfo", refuse)
    monkeypatch.setattr(socket, "create_connection", refuse)
    monkeypatch.setattr(socket.socket, "connect", lambda self, *a: refuse(*a))
    yield
    assert not tried, f"network access attempted: {tried}"


@pytest.fixture(scope="module")
def frames():
    return render_dataset(2, W, H, seed=0).images


def build(yaml: str, frames: torch.Tensor):
    """``YOLO(yaml)``, its BatchNorm statistics set from ``frames`` so the random network's outputs depend on
    the image (colours included) instead of being the same boxes for every frame."""
    torch.manual_seed(0)
    model = ultralytics.YOLO(yaml)
    net = model.model
    for bn in (m for m in net.modules() if isinstance(m, torch.nn.BatchNorm2d)):
        bn.reset_running_stats()
        bn.momentum = None  # cumulative average: one pass sets the statistics
    net.train()
    with torch.no_grad():
        net(frames.float() / 255)
    net.eval()
    return model


@pytest.fixture(scope="module")
def seg_model(frames):
    return build("yolov8n-seg.yaml", frames)


@pytest.fixture(scope="module")
def det_model(frames):
    return build("yolov8n.yaml", frames)


def direct(model, predictor, frame: torch.Tensor, tmp_path: Path):
    """Ultralytics' own result for one RGB frame, read by ultralytics from a PNG (its file path, not the adapter's)."""
    path = tmp_path / "frame.png"
    assert cv2.imwrite(str(path), frame.permute(1, 2, 0).numpy()[..., ::-1].copy())
    return model.predict(str(path), **predictor.predict_options())[0]


def assert_matches(pred, b, r, k):
    conf, order = torch.sort(r.boxes.conf, descending=True, stable=True)
    assert pred["valid"][b].tolist() == [True] * k + [False] * (pred["valid"].shape[1] - k)
    torch.testing.assert_close(pred["boxes"][b, :k], r.boxes.xyxy[order][:k], atol=1e-3, rtol=0)
    torch.testing.assert_close(pred["obj_prob"][b, :k], conf[:k], atol=1e-6, rtol=1e-4)
    assert pred["labels"][b, :k].tolist() == r.boxes.cls[order][:k].long().tolist()
    assert (pred["cls_prob"][b, :k] == 1.0).all()
    for key in ("boxes", "obj_prob", "cls_prob", "labels"):
        assert (pred[key][b, k:] == 0).all(), key


def test_segment_contract_and_matches_ultralytics(seg_model, frames, tmp_path):
    p = UltralyticsPredictor.from_model(seg_model, **OPTS)
    assert (p.max_det, p.num_classes, p.segments, p.mask_size) == (16, 80, True, 28)
    pred = p(frames)
    check_predictions(pred, 2, 16, 28)
    for b in range(2):
        r = direct(seg_model, p, frames[b], tmp_path)
        k = len(r.boxes)
        assert k == 16 and r.masks is not None
        assert_matches(pred, b, r, k)
        assert (pred["obj_prob"][b, :-1] >= pred["obj_prob"][b, 1:]).all()
    # the check above can tell the colour orders apart: swapped channels give other detections
    swapped = p(frames.flip(1))
    assert not torch.allclose(swapped["obj_prob"], pred["obj_prob"])


def crop_resize(full: torch.Tensor, box: torch.Tensor, m: int, sub: int = 8) -> torch.Tensor:
    """Reference box grid: the mask cut to ``box`` (to 1 / ``sub`` pixel: nearest upsampling first) and
    area-resized to ``m x m``, i.e. the fraction of each cell inside the mask."""
    big = full.numpy().astype(np.float32).repeat(sub, 0).repeat(sub, 1)
    x0, y0, x1, y1 = box_bounds((box * sub).tolist(), big.shape[1], big.shape[0])
    assert min(x1 - x0, y1 - y0) >= sub * m  # boxes of M pixels or more: roi_align averages too, no upsampling
    return torch.from_numpy(cv2.resize(big[y0:y1, x0:x1], (m, m), interpolation=cv2.INTER_AREA))


def test_box_grid_masks_match_crop_resize_of_ultralytics_masks(seg_model, frames, tmp_path):
    # imgsz 160 letterboxes the 128 x 96 frames to 160 x 128: ultralytics' masks come back at the frame's size only
    # with retina_masks, so the shape check below catches processed-size masks
    p = UltralyticsPredictor(seg_model, conf=0.0, imgsz=160, max_det=16)
    pred = p(frames)
    assert torch.equal(pred["masks"], pred["mask_prob"] >= 0.5)
    assert (pred["mask_prob"] >= 0).all() and (pred["mask_prob"] <= 1).all()
    real = 0
    for b in range(2):
        r = direct(seg_model, p, frames[b], tmp_path)
        assert tuple(r.masks.data.shape[1:]) == (H, W)
        assert len(r.masks) == len(r.boxes) >= 8 and pred["valid"][b].sum() == len(r.boxes)
        order = torch.sort(r.boxes.conf, descending=True, stable=True).indices
        for j, i in enumerate(order.tolist()):
            ref = crop_resize(r.masks.data[i], r.boxes.xyxy[i], 28)
            got = pred["mask_prob"][b, j]
            assert (got - ref).abs().mean() < 0.02, (b, j)
            same = (got >= 0.5) == (ref >= 0.5)
            assert same.float().mean() > 0.97, (b, j)
            assert same[(ref - 0.5).abs() > 0.25].all(), (b, j)  # disagreement only where the cell is about half in
            real += 0.1 < float(ref.mean()) < 0.9
    assert real >= 8  # the comparison saw real masks, neither empty nor the whole box


def test_box_grid_masks_exact_on_pixel_aligned_boxes():
    """Box sides a multiple of M: each cell is whole pixels, so the grid is exactly the area-averaged crop."""
    g = torch.Generator().manual_seed(0)
    full = torch.rand(3, 60, 80, generator=g) > 0.5
    boxes = torch.tensor([[10.0, 5.0, 24.0, 19.0], [0.0, 0.0, 28.0, 56.0], [52.0, 32.0, 80.0, 60.0]])
    for m in (14, 7):
        got = box_grid_masks(full, boxes, m)
        for i, (x0, y0, x1, y1) in enumerate(boxes.long().tolist()):
            crop = full[i, y0:y1, x0:x1].numpy().astype(np.float32)
            ref = torch.from_numpy(cv2.resize(crop, (m, m), interpolation=cv2.INTER_AREA))
            torch.testing.assert_close(got[i], ref, atol=1e-5, rtol=0)
    assert box_grid_masks(full[:0], boxes[:0], 5).shape == (0, 5, 5)


def test_detect_model_truncation_and_padding(det_model, frames, tmp_path):
    p = UltralyticsPredictor(det_model, conf=0.0, imgsz=128, max_det=3, segment=True)
    assert p.segments is False and p.num_classes == 80
    pred = p(frames)
    check_predictions(pred, 2, 3, None)
    assert "mask_prob" not in pred and "masks" not in pred
    for b in range(2):
        r = direct(det_model, p, frames[b], tmp_path)
        assert len(r.boxes) == 3
        assert_matches(pred, b, r, 3)
    # nothing passes conf = 1: every slot invalid and zero, masks too
    none = UltralyticsPredictor(det_model, conf=1.0, imgsz=128, max_det=4)(frames)
    assert not none["valid"].any() and (none["boxes"] == 0).all() and (none["obj_prob"] == 0).all()


def test_no_detections_gives_empty_masks(seg_model, frames):
    pred = UltralyticsPredictor(seg_model, conf=1.0, imgsz=128, max_det=4, mask_size=8)(frames)
    check_predictions(pred, 2, 4, 8)
    assert not pred["valid"].any() and not pred["masks"].any() and (pred["mask_prob"] == 0).all()


def test_loads_a_weights_file(seg_model, frames, tmp_path):
    path = tmp_path / "best.pt"
    seg_model.save(str(path))  # an ultralytics checkpoint, as `yolo train` writes
    from_file = UltralyticsPredictor(path, **OPTS)
    assert from_file.segments and from_file.num_classes == 80
    saved, orig = from_file.model.model.state_dict(), seg_model.model.state_dict()
    assert saved.keys() == orig.keys()
    for key in orig:  # the same network (ultralytics stores it in float16)
        torch.testing.assert_close(saved[key].float(), orig[key].float(), atol=2e-3, rtol=2e-3, msg=key)
    pred = from_file(frames)
    check_predictions(pred, 2, 16, 28)
    r = direct(from_file.model, from_file, frames[0], tmp_path)
    assert_matches(pred, 0, r, len(r.boxes))


def test_load_errors(tmp_path):
    missing = tmp_path / "nowhere" / "best.pt"
    with pytest.raises(FileNotFoundError, match="nowhere/best.pt"):
        UltralyticsPredictor(missing)
    garbage = tmp_path / "garbage.pt"
    garbage.write_bytes(np.random.default_rng(0).bytes(4096))
    with pytest.raises(ValueError, match=r"garbage\.pt.*YOLOv8 \.pt detect or segment checkpoint"):
        UltralyticsPredictor(str(garbage))
    definition = tmp_path / "yolov8n.yaml"
    definition.write_text("nc: 1\n")
    with pytest.raises(ValueError, match=r"yolov8n\.yaml.*model definition"):
        UltralyticsPredictor(definition)
    with pytest.raises(ValueError, match="perception.conf"):
        UltralyticsPredictor(missing, conf=2.0)
    with pytest.raises(ValueError, match="task is 'classify'"):
        UltralyticsPredictor(ultralytics.YOLO("yolov8n-cls.yaml"))


def test_missing_ultralytics_names_the_extra(monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "ultralytics", None)  # what `import ultralytics` sees when not installed
    with pytest.raises(ImportError, match=r"pip install 'tracking-rl\[ultralytics\]'"):
        UltralyticsPredictor(tmp_path / "best.pt")


def test_inside_learned_detect_transform(seg_model, det_model, frames):
    p = UltralyticsPredictor(seg_model, **OPTS)
    t = DetectTransform(p)
    assert t.segment
    td = t.forward(TensorDict({"pixels": frames}, batch_size=[2]))
    det = td["detections"]
    want = p(frames)
    for key in ("boxes", "obj_prob", "cls_prob", "labels", "valid", "mask_prob", "masks"):
        torch.testing.assert_close(det[key], want[key], msg=key)
    spec = Composite(pixels=Unbounded(shape=(2, 3, H, W), dtype=torch.uint8), shape=(2,))
    spec = t.transform_observation_spec(spec)
    assert spec["detections"].is_in(det)
    # a detect model in the same transform writes no masks
    td = DetectTransform(UltralyticsPredictor(det_model, **OPTS)).forward(
        TensorDict({"pixels": frames}, batch_size=[2]))
    assert "masks" not in td["detections"] and td["detections", "valid"].all()
