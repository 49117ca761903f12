import math

import pytest
import torch

from tracking_rl.geometry.camera import Camera, backproject_to_ground, footprint_corners, project, project_boxes


def test_downward_camera_maps_world_axes_to_image_axes():
    cam = Camera(width=640, height=480, hfov_deg=90.0)
    k, r = cam.intrinsics(), cam.rotation()
    c = torch.tensor([[0.0, 0.0, 10.0]])
    pts = torch.tensor([[[0.0, 0.0, 0.0], [5.0, 0.0, 0.0], [0.0, 5.0, 0.0]]])
    uv, depth = project(pts, c, r, k)
    assert torch.allclose(uv[0, 0], torch.tensor([320.0, 240.0]))
    # focal length 320 px (90 deg hfov): 5 m at 10 m depth -> 160 px; +x to the right, +y to the top
    assert torch.allclose(uv[0, 1], torch.tensor([480.0, 240.0]), atol=1e-4)
    assert torch.allclose(uv[0, 2], torch.tensor([320.0, 80.0]), atol=1e-4)
    assert torch.allclose(depth, torch.full((1, 3), 10.0))


@pytest.mark.parametrize("angles", [(0, 0, 0), (5, -7, 30), (-10, 12, -120)])
def test_backprojection_inverts_projection(angles):
    cam = Camera(roll_deg=angles[0], pitch_deg=angles[1], yaw_deg=angles[2])
    k, r = cam.intrinsics(), cam.rotation()
    g = torch.Generator().manual_seed(1)
    c = torch.cat([torch.rand(50, 2, generator=g) * 10 - 5, 5 + 10 * torch.rand(50, 1, generator=g)], -1)
    uv = torch.rand(50, 2, generator=g) * torch.tensor([640.0, 480.0])
    ground = backproject_to_ground(uv, c, r, k)
    assert torch.allclose(ground[:, 2], torch.zeros(50), atol=1e-4)
    again, depth = project(ground.unsqueeze(1), c, r, k)
    assert (depth > 0).all()
    assert torch.allclose(again.squeeze(1), uv, atol=1e-2)


def test_yaw_mounting_rotates_the_image():
    k = Camera().intrinsics()
    r = Camera(yaw_deg=90).rotation()
    uv, _ = project(torch.tensor([[[5.0, 0.0, 0.0]]]), torch.tensor([[0.0, 0.0, 10.0]]), r, k)
    # rotating the camera by +90 deg about its optical axis moves world +x from the image right to the image top/bottom
    assert abs(uv[0, 0, 0].item() - 320.0) < 1e-3 and abs(uv[0, 0, 1].item() - 240.0) == pytest.approx(160.0, abs=1e-3)


def test_box_area_and_inside_fraction():
    corners = footprint_corners(torch.tensor([[0.0, 0.0]]), torch.tensor([[4.0, 2.0]]), torch.tensor([0.0]))
    k, r = Camera().intrinsics(), Camera().rotation()
    uv, depth = project(corners, torch.tensor([0.0, 0.0, 10.0]), r, k)
    boxes, clipped, inside = project_boxes(uv.unsqueeze(0), (depth > 0).unsqueeze(0), 640, 480)
    w, h = boxes[0, 0, 2] - boxes[0, 0, 0], boxes[0, 0, 3] - boxes[0, 0, 1]
    assert w.item() == pytest.approx(128.0, abs=1e-3) and h.item() == pytest.approx(64.0, abs=1e-3)
    assert inside.item() == pytest.approx(1.0)
    # shift the target so that exactly half of its box is right of the image edge
    uv_half = uv + torch.tensor([320.0, 0.0])
    _, _, inside = project_boxes(uv_half.unsqueeze(0), (depth > 0).unsqueeze(0), 640, 480)
    assert inside.item() == pytest.approx(0.5, abs=1e-5)


def test_invalid_camera_is_rejected_with_the_key():
    with pytest.raises(ValueError, match="camera.hfov_deg"):
        Camera(hfov_deg=190)
    with pytest.raises(ValueError, match="camera.width"):
        Camera(width=0)
    assert Camera(hfov_deg=60).focal_x == pytest.approx(320 / math.tan(math.radians(30)))
