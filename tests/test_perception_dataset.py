"""tracking_rl.perception.dataset: seeded rendered detection / segmentation labels, their consistency with the
instance map, domain randomisation, save / load and the COCO export."""

import numpy as np
import pytest
import torch

from tracking_rl.perception import DatasetFormatError, PerceptionDataset, mask_to_rle, render_dataset, to_coco

ARGS = dict(num_frames=32, width=96, height=96, seed=0, batch=8)
OCCLUDER_RGB = torch.tensor([96, 78, 66], dtype=torch.uint8)  # the renderer's disc colour (gain 1: no jitter)
PLAIN = [{"background": "flat", "brightness_jitter": 0.0, "noise_std": 0.0, "target_texture": False}]


@pytest.fixture(scope="module")
def ds():
    return render_dataset(**ARGS)


@pytest.fixture(scope="module")
def occluded():
    """Plain renderer (flat ground, no noise, no jitter) so occluder pixels are exactly the disc colour."""
    return render_dataset(24, 96, 96, 3, targets=(3, 6), occluders=(3, 3), batch=12, render_variants=PLAIN,
                          min_visible_px=5)


def all_targets(d):
    return [d.target(i) for i in range(len(d))]


def test_shapes_and_dtypes(ds):
    assert len(ds) == 32
    img, tgt = ds[0]
    assert img.shape == (3, 96, 96) and img.dtype == torch.uint8
    n = tgt["boxes"].shape[0]
    assert tgt["boxes"].dtype == torch.float32 and tgt["boxes"].shape == (n, 4)
    assert tgt["labels"].dtype == torch.int64 and tgt["labels"].shape == (n,)
    assert tgt["masks"].dtype == torch.bool and tgt["masks"].shape == (n, 96, 96)
    assert tgt["amodal_boxes"].shape == (n, 4)
    assert (ds.labels == 0).all()  # num_classes = 1
    with pytest.raises(IndexError):
        ds[32]
    images, targets = PerceptionDataset.collate([ds[0], ds[5], ds[7]])
    assert images.shape == (3, 3, 96, 96) and len(targets) == 3
    assert torch.equal(images[1], ds.images[5]) and torch.equal(targets[2]["boxes"], ds.target(7)["boxes"])
    loader = torch.utils.data.DataLoader(ds, batch_size=4, collate_fn=PerceptionDataset.collate)
    imgs, tg = next(iter(loader))
    assert imgs.shape == (4, 3, 96, 96) and len(tg) == 4


def test_deterministic(ds):
    again = render_dataset(**ARGS)
    for k in ("images", "instance_maps", "offsets", "boxes", "labels", "amodal_boxes", "visible"):
        assert torch.equal(getattr(ds, k), getattr(again, k)), k
    other = render_dataset(**{**ARGS, "seed": 1})
    assert not torch.equal(ds.images, other.images)
    assert (ds.images != other.images).float().mean() > 0.5


def test_masks_match_boxes_and_instance_map(ds):
    total = 0
    for i, tgt in enumerate(all_targets(ds)):
        masks, boxes = tgt["masks"], tgt["boxes"]
        imap = ds.instance_maps[i]
        for m, box, inst in zip(masks, boxes, tgt["instance_ids"]):
            assert m.any()
            assert torch.equal(m, imap == inst)  # the mask is the instance map's region
            ys, xs = m.nonzero(as_tuple=True)
            tight = torch.tensor([xs.min(), ys.min(), xs.max() + 1, ys.max() + 1], dtype=torch.float32)
            assert torch.equal(tight, box)  # modal box == tight box of the mask
            x0, y0, x1, y1 = box.long().tolist()
            assert int(m[y0:y1, x0:x1].sum()) == int(m.sum())  # the mask lies inside its box
            assert int(m.sum()) >= ds.meta["min_visible_px"]
            total += 1
        if len(masks) > 1:
            assert int(masks.sum(0).max()) == 1  # no two masks share a pixel
        assert len(set(tgt["instance_ids"].tolist())) == len(masks)
    assert total == len(ds.boxes) > 50


def test_min_visible_filter_is_exact(ds):
    """Every instance with >= min_visible_px pixels is labelled, and no other."""
    lo = ds.meta["min_visible_px"]
    small = 0
    for i, tgt in enumerate(all_targets(ds)):
        ids, px = ds.instance_maps[i].unique(return_counts=True)
        expect = sorted(int(k) for k, c in zip(ids, px) if k > 0 and c >= lo)
        small += sum(1 for k, c in zip(ids, px) if k > 0 and c < lo)
        assert sorted(tgt["instance_ids"].tolist()) == expect
    assert small >= 1  # the seed has sub-threshold remnants, and they were left unlabelled


def test_amodal_boxes_contain_modal(ds):
    a, m = ds.amodal_boxes, ds.boxes
    tol = 1.0  # pixel quantisation of the fill
    assert (m[:, :2] >= a[:, :2] - tol).all() and (m[:, 2:] <= a[:, 2:] + tol).all()
    assert ((ds.visible > 0) & (ds.visible <= 1)).all()


def test_no_mask_on_occluder_pixels(occluded):
    d = occluded
    disc = (d.images.permute(0, 2, 3, 1) == OCCLUDER_RGB).all(-1)  # [N, H, W] pixels showing an occluder
    assert disc.any(-1).any(-1).float().mean() > 0.5  # discs are in view in most frames
    hidden_overlap = 0
    for i, tgt in enumerate(all_targets(d)):
        assert not (tgt["masks"] & disc[i]).any()
        assert not (disc[i] & (d.instance_maps[i] > 0)).any()  # the instance map is cleared under discs
        for box in tgt["amodal_boxes"]:  # occlusion really happens: disc pixels inside a labelled target's box
            x0, y0, x1, y1 = box.floor().long().tolist()
            hidden_overlap += int(disc[i, y0:y1 + 1, x0:x1 + 1].any())
    assert hidden_overlap >= 3
    assert (d.visible < 0.9).sum() >= 3  # some labelled targets are partly hidden


def test_domain_randomisation_varies(ds):
    counts = torch.tensor([ds.num_targets(i) for i in range(len(ds))])
    assert counts.max() - counts.min() >= 3, counts
    area = (ds.boxes[:, 2] - ds.boxes[:, 0]) * (ds.boxes[:, 3] - ds.boxes[:, 1])
    assert area.max() / area.min() > 4, (area.min(), area.max())
    amodal_area = (ds.amodal_boxes[:, 2:] - ds.amodal_boxes[:, :2]).prod(-1)
    assert amodal_area.quantile(0.9) / amodal_area.quantile(0.1) > 2
    brightness = ds.images.float().mean((1, 2, 3))
    assert brightness.max() - brightness.min() > 30, brightness
    assert brightness.std() > 8
    batches = ds.meta["batches"]
    assert len(batches) == 4 and sum(b["frames"] for b in batches) == 32
    assert len({b["variant"] for b in batches}) >= 2
    assert len({b["targets"] for b in batches}) >= 2
    assert all(6.0 <= b["altitude"][0] <= b["altitude"][1] <= 25.0 for b in batches)


def test_save_load_round_trip(ds, tmp_path):
    path = ds.save(tmp_path / "sub" / "frames.pt")
    back = PerceptionDataset.load(path)
    assert len(back) == len(ds) and back.meta == ds.meta
    for i in (0, 13, 31):
        a, b = ds[i], back[i]
        assert torch.equal(a[0], b[0])
        for k in a[1]:
            assert torch.equal(a[1][k], b[1][k]), k


def test_load_errors_name_the_path(ds, tmp_path):
    missing = tmp_path / "nope.pt"
    with pytest.raises(FileNotFoundError, match="nope.pt"):
        PerceptionDataset.load(missing)
    junk = tmp_path / "junk.pt"
    junk.write_bytes(b"this is not a torch file")
    with pytest.raises(DatasetFormatError, match="junk.pt"):
        PerceptionDataset.load(junk)
    foreign = tmp_path / "foreign.pt"
    torch.save({"weights": torch.zeros(3)}, foreign)
    with pytest.raises(DatasetFormatError, match="foreign.pt"):
        PerceptionDataset.load(foreign)
    old = tmp_path / "old.pt"
    torch.save({**ds.state(), "version": 0}, old)
    with pytest.raises(DatasetFormatError, match="old.pt.*version"):
        PerceptionDataset.load(old)
    partial = tmp_path / "partial.pt"
    state = ds.state()
    del state["instance_maps"]
    torch.save(state, partial)
    with pytest.raises(DatasetFormatError, match="partial.pt.*instance_maps"):
        PerceptionDataset.load(partial)


def decode_rle(rle):
    """Uncompressed COCO RLE -> bool [h, w] (column-major runs, starting with 0s)."""
    h, w = rle["size"]
    flat = np.zeros(h * w, dtype=bool)
    pos, value = 0, False
    for run in rle["counts"]:
        flat[pos:pos + run] = value
        pos += run
        value = not value
    assert pos == h * w
    return flat.reshape((h, w), order="F")


def test_rle_round_trip_edge_cases():
    m = np.zeros((4, 3), bool)
    assert mask_to_rle(m) == {"counts": [12], "size": [4, 3]}
    m[0, 0] = True  # first pixel set: a leading zero-length run
    assert mask_to_rle(m)["counts"][:2] == [0, 1]
    m[:, 2] = True
    m[3, 1] = True
    assert mask_to_rle(m)["counts"] == [0, 1, 6, 5]
    assert (decode_rle(mask_to_rle(m)) == m).all()


def test_to_coco(ds):
    coco = to_coco(ds)
    assert len(coco["images"]) == len(ds)
    assert len(coco["annotations"]) == len(ds.boxes)
    assert [c["id"] for c in coco["categories"]] == [1]
    ids = [a["id"] for a in coco["annotations"]]
    assert len(set(ids)) == len(ids)
    by_image = {}
    for a in coco["annotations"]:
        by_image.setdefault(a["image_id"], []).append(a)
    for img in coco["images"]:
        i = img["id"] - 1
        assert (img["width"], img["height"]) == (96, 96)
        tgt = ds.target(i)
        anns = by_image.get(img["id"], [])
        assert len(anns) == len(tgt["boxes"])
        for a, box, label, mask in zip(anns, tgt["boxes"], tgt["labels"], tgt["masks"]):
            x0, y0, x1, y1 = box.tolist()
            assert a["bbox"] == [x0, y0, x1 - x0, y1 - y0]
            assert a["category_id"] == int(label) + 1 and a["iscrowd"] == 0
            assert a["area"] == float(mask.sum())
            assert a["segmentation"]["size"] == [96, 96]
            assert (decode_rle(a["segmentation"]) == mask.numpy()).all()


def test_argument_validation():
    with pytest.raises(ValueError, match="targets"):
        render_dataset(4, 32, 32, 0, targets=(3, 1))
    with pytest.raises(ValueError, match="altitude"):
        render_dataset(4, 32, 32, 0, altitude=(2.0, 10.0))  # below the occluder tops
    with pytest.raises(ValueError, match="num_frames"):
        render_dataset(0, 32, 32, 0)
