import torch
from tensordict import TensorDict

from tracking_rl.transforms.fuse import FuseTransform, detection_confidence, mask_tight_boxes


def test_confidence_is_class_times_object_probability():
    assert torch.allclose(detection_confidence(torch.tensor([0.5, 0.9]), torch.tensor([0.8, 0.1])), torch.tensor([0.4, 0.09]))


def test_mask_tight_boxes_against_brute_force():
    g = torch.Generator().manual_seed(0)
    m = 28
    for _ in range(50):
        box = torch.tensor([10.0, 20.0, 10 + 56.0, 20 + 84.0])
        mask = torch.zeros(m, m, dtype=torch.bool)
        i0, j0 = torch.randint(0, m - 1, (2,), generator=g).tolist()
        i1, j1 = i0 + torch.randint(1, m - i0 + 1, (1,), generator=g).item(), j0 + torch.randint(1, m - j0 + 1, (1,), generator=g).item()
        mask[i0:i1, j0:j1] = True
        got = mask_tight_boxes(box[None], mask[None])[0]
        # brute force: the union of the covered cells in pixel coordinates
        cells = [(box[0] + j * 2, box[1] + i * 3, box[0] + (j + 1) * 2, box[1] + (i + 1) * 3) for i in range(m) for j in range(m) if mask[i, j]]
        want = torch.tensor([min(c[0] for c in cells), min(c[1] for c in cells), max(c[2] for c in cells), max(c[3] for c in cells)])
        assert torch.allclose(got, want)
    # an empty mask leaves the box alone
    assert torch.equal(mask_tight_boxes(box[None], torch.zeros(1, m, m, dtype=torch.bool))[0], box)


def test_fuse_transform_without_masks_keeps_the_boxes():
    td = TensorDict({"detections": {"boxes": torch.rand(2, 3, 4), "obj_prob": torch.rand(2, 3), "cls_prob": torch.rand(2, 3)}}, [2])
    out = FuseTransform("box", 0.5, 0.2)(td.clone())
    assert torch.equal(out["detections", "fused_boxes"], td["detections", "boxes"])
    assert torch.allclose(out["detections", "confidence"], td["detections", "obj_prob"] * td["detections", "cls_prob"])
