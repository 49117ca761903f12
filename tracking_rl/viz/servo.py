"""Annotate a frame of the UAV tasks (``task=ibvs``, ``task=occlusion``) from one step's TensorDict.

:func:`annotate_servo` draws, on the camera frame of step ``t`` (``step = rollout[episode, t]``, no batch
dimension), what the chain saw and decided at that step:

* every valid detection (``("detections", ...)``) with its score (the fused confidence where the chain fused,
  ``obj_prob * cls_prob`` otherwise), and the fused mask where the backend has masks (``mask_prob``, cyan);
* the tracked target's box (``("ibvs", "box")`` when ``("ibvs", "found")``, green), the image centre and the error
  vector of the state (``("ibvs", "error")``, red, from the centre), the desired box size (a grey square of area
  ``A_d`` around the centre);
* the occluder discs (``("occluders", ...)``, their rims projected with the camera pose, orange), and with the
  occlusion task ``t_occ`` / ``t_exit`` as text and urgency bars, and the Kalman estimate (``("estimate", ...)``,
  magenta) with its 2-sigma covariance ellipse projected from the ground while the target is not detected;
* a head-up line (frame, time, running return, found / lost), a legend, and a top-down inset of the world: the
  camera footprint, the UAV, the targets and their trail, the discs and their ground shadows.

All geometry uses the camera's actual pose at that step (``geometry.camera``: ``R_WC = R_WB(att) R_BC`` on a
body-fixed camera).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
import torch
from tensordict import TensorDictBase

from tracking_rl.geometry.camera import backproject_to_ground, camera_rotation, footprint_corners, project
from tracking_rl.viz import draw

RIM = 32  # vertices of a projected disc rim or an ellipse


@dataclass
class ServoView:
    """What the annotator needs besides the step: the camera and the task's constants."""

    width: int
    height: int
    intrinsics: torch.Tensor      # K [3, 3]
    mount_rotation: torch.Tensor  # R_BC [3, 3] (R_WC itself for a gimbal)
    mount: str                    # gimbal | body
    dt: float
    desired_area: float           # A_d in pixels^2
    horizon_s: float = 5.0        # t_occ / t_exit urgency horizon
    inset: bool = True
    inset_px: int = 150           # the inset's side (from_env: 150 at 640x480, smaller on small images)

    @classmethod
    def from_env(cls, env, desired_area_frac: float, horizon_s: float = 5.0, inset: bool = True) -> "ServoView":
        base = getattr(env, "base_env", env)
        cam = base.camera
        return cls(cam.width, cam.height, base.intrinsics.float().cpu(), base.mount_rotation.float().cpu(),
                   cam.mount, float(base.cfg.dt), float(desired_area_frac) * cam.width * cam.height,
                   float(horizon_s), bool(inset), inset_px=max(24, min(150, min(cam.width, cam.height) * 5 // 16)))

    def rotation(self, step: TensorDictBase) -> torch.Tensor:
        att = step.get(("uav", "attitude"), None)
        att = torch.zeros(3) if att is None else att.float().cpu()
        return camera_rotation(self.mount, self.mount_rotation, att)


LEGEND = [("detection", draw.YELLOW), ("mask", draw.CYAN), ("target", draw.GREEN), ("error", draw.RED),
          ("desired size", draw.GREY), ("occluder", draw.ORANGE), ("estimate", draw.MAGENTA)]


def _get(step: TensorDictBase, key):
    value = step.get(key, None)
    return None if value is None else value.detach().float().cpu()


def _project(view: ServoView, points_w: torch.Tensor, cam: torch.Tensor, rot: torch.Tensor) -> np.ndarray:
    """Pixels ``[N, 2]`` of world points ``[N, 3]``; points behind the camera are NaN."""
    uv, z = project(points_w.float(), cam.float(), rot, view.intrinsics)
    uv = uv.numpy().astype(np.float64)
    uv[(z <= 1e-6).numpy()] = np.nan
    return uv


def _rim(centre: torch.Tensor, radius: torch.Tensor, height: torch.Tensor) -> torch.Tensor:
    a = torch.linspace(0, 2 * math.pi, RIM + 1)[:-1]
    x = centre[..., 0:1] + radius[..., None] * torch.cos(a)
    y = centre[..., 1:2] + radius[..., None] * torch.sin(a)
    return torch.stack([x, y, height[..., None].expand_as(x)], -1)  # [K, RIM, 3]


def _ellipse_ground(mean: torch.Tensor, cov: torch.Tensor, sigmas: float = 2.0) -> torch.Tensor:
    """``[RIM, 3]`` ground points of the ``sigmas`` contour of ``N(mean, cov)`` (``mean`` ``[2]``, ``cov`` ``[2, 2]``)."""
    vals, vecs = torch.linalg.eigh(0.5 * (cov + cov.T))
    axes = vecs * torch.sqrt(vals.clamp(min=0.0)) * sigmas
    a = torch.linspace(0, 2 * math.pi, RIM + 1)[:-1]
    circle = torch.stack([torch.cos(a), torch.sin(a)], -1)
    xy = mean + circle @ axes.T
    return torch.cat([xy, torch.zeros(RIM, 1)], -1)


def annotate_servo(img: np.ndarray, step: TensorDictBase, view: ServoView, *, index: int, ret: float,
                   trail: np.ndarray | None = None) -> np.ndarray:
    """Draw the overlays of the module docstring on ``img`` (RGB ``[H, W, 3]``, in place) and return it.

    ``index``: the step number; ``ret``: the return up to and including this step's reward; ``trail``: the
    targets' ground positions so far ``[t + 1, T, 2]`` for the inset.
    """
    w, h = view.width, view.height
    cam = _get(step, ("uav", "position"))
    rot = view.rotation(step)
    cx, cy = w / 2.0, h / 2.0

    # detections and their masks
    boxes = _get(step, ("detections", "fused_boxes"))
    if boxes is None:
        boxes = _get(step, ("detections", "boxes"))
    valid = step.get(("detections", "valid"), None)
    if boxes is not None and valid is not None:
        valid = valid.cpu().numpy().astype(bool)
        conf = _get(step, ("detections", "confidence"))
        if conf is None:
            conf = _get(step, ("detections", "obj_prob")) * _get(step, ("detections", "cls_prob"))
        masks = _get(step, ("detections", "mask_prob"))
        if masks is None and step.get(("detections", "masks"), None) is not None:
            masks = _get(step, ("detections", "masks"))
        raw = _get(step, ("detections", "boxes"))
        for d in np.flatnonzero(valid):
            if masks is not None:
                draw.blend_mask(img, draw.box_mask(masks[d].numpy(), raw[d].tolist(), h, w), draw.CYAN, 0.35)
        for d in np.flatnonzero(valid):
            b = boxes[d].tolist()
            draw.box(img, b, draw.YELLOW, 1)
            draw.text(img, f"{float(conf[d]):.2f}", (b[0], max(0.0, b[1] - 13)), draw.YELLOW, 0.35)

    # desired size, image centre
    side = math.sqrt(view.desired_area)
    draw.box(img, (cx - side / 2, cy - side / 2, cx + side / 2, cy + side / 2), draw.GREY, 1)
    draw.cross(img, (cx, cy), draw.WHITE, 8)

    # occluder discs (their rims at their heights, as the camera sees them)
    centres = _get(step, ("occluders", "centre"))
    if centres is not None and centres.numel() and cam is not None:
        rims = _rim(centres, _get(step, ("occluders", "radius")), _get(step, ("occluders", "height")))
        for k in range(rims.shape[0]):
            draw.polyline(img, _project(view, rims[k], cam, rot), draw.ORANGE, True, 1)

    # the tracked target and the state's error vector
    found = step.get(("ibvs", "found"), None)
    found = bool(found.reshape(-1)[0]) if found is not None else False
    tbox = _get(step, ("ibvs", "box"))
    if found and tbox is not None:
        draw.box(img, tbox.tolist(), draw.GREEN, 2)
    err = _get(step, ("ibvs", "error"))
    if err is not None:
        end = (cx + float(err[0]) * w / 2, cy + float(err[1]) * h / 2)
        if math.hypot(end[0] - cx, end[1] - cy) >= 2:
            draw.arrow(img, (cx, cy), end, draw.RED, 2)

    # the Kalman estimate; its covariance while the target is not detected
    est = _get(step, ("estimate", "position"))
    ready = step.get(("estimate", "ready"), None)
    if est is not None and cam is not None and (ready is None or bool(ready.reshape(-1)[0])):
        p = _project(view, torch.cat([est, torch.zeros(1)]).view(1, 3), cam, rot)[0]
        if np.isfinite(p).all():
            draw.cross(img, p, draw.MAGENTA, 6, 2)
        cov = _get(step, ("estimate", "cov"))
        if not found and cov is not None:
            draw.polyline(img, _project(view, _ellipse_ground(est, cov[:2, :2]), cam, rot), draw.MAGENTA, True, 1)

    # head-up lines
    lost = step.get(("next", "ibvs", "lost"), None)
    status = "LOST" if lost is not None and bool(lost.reshape(-1)[0]) else ("tracking" if found else "no detection")
    _, y = draw.text(img, f"frame {index:4d}  t {index * view.dt:5.1f} s  return {ret:+8.2f}  {status}", (4, 4))
    t_occ, t_exit = _get(step, ("occlusion", "t_occ")), _get(step, ("occlusion", "t_exit"))
    hidden = step.get(("occlusion", "hidden"), None)
    for name, value in (("t_occ", t_occ), ("t_exit", t_exit)):
        if value is None:
            continue
        v = float(value.reshape(-1)[0])
        label = f"{name} {v:4.1f} s" if v < view.horizon_s else f"{name} > {view.horizon_s:g} s"
        draw.bar(img, (6, y + 6), 80, 8, 1.0 - min(v, view.horizon_s) / view.horizon_s, draw.ORANGE, label)
        y += 16
    if hidden is not None and bool(hidden.reshape(-1)[0]):
        draw.text(img, "target hidden", (4, y + 4), draw.MAGENTA, 0.4)

    draw.legend(img, LEGEND, (4, h - 14 * len(LEGEND) - 8))
    if view.inset and cam is not None:
        inset(img, step, view, cam, rot, trail)
    return img


def inset(img: np.ndarray, step: TensorDictBase, view: ServoView, cam: torch.Tensor, rot: torch.Tensor,
          trail: np.ndarray | None) -> None:
    """The top-down inset (bottom-right, north up, centred on the UAV): camera footprint (white), UAV (white
    cross), targets (their footprints, coloured by id) and trail, discs (filled) and their ground shadows (orange
    outline: the ground the disc hides from the camera), the Kalman estimate (magenta)."""
    s = view.inset_px
    h, w = img.shape[:2]
    x0, y0 = w - s - 4, h - s - 4
    panel = np.full((s, s, 3), 30, np.uint8)
    corners = torch.tensor([[0.0, 0.0], [view.width, 0.0], [view.width, view.height], [0.0, view.height]])
    foot = backproject_to_ground(corners, cam.expand(4, 3), rot, view.intrinsics)[:, :2].numpy()
    ok = np.isfinite(foot).all(-1)
    half = float(np.abs(foot[ok] - cam[:2].numpy()).max()) * 1.4 if ok.any() else 2.0 * float(cam[2])
    half = max(half, 1.0)
    centre = cam[:2].numpy().astype(np.float64)

    def px(xy: np.ndarray) -> np.ndarray:
        xy = np.asarray(xy, np.float64)
        return np.stack([s / 2 + (xy[..., 0] - centre[0]) * s / (2 * half),
                         s / 2 - (xy[..., 1] - centre[1]) * s / (2 * half)], -1)

    centres = _get(step, ("occluders", "centre"))
    if centres is not None and centres.numel():
        radius, height = _get(step, ("occluders", "radius")), _get(step, ("occluders", "height"))
        for k in range(centres.shape[0]):
            c, r, hk = centres[k].numpy(), float(radius[k]), float(height[k])
            cv2.circle(panel, tuple(np.round(px(c)).astype(int)), max(1, int(round(r * s / (2 * half)))),
                       (96, 78, 66), -1, draw.LINE)
            cz = float(cam[2])
            if cz > hk:  # the disc's shadow from the camera on the ground: scaled by cz / (cz - h) about C
                f = cz / (cz - hk)
                sc = centre + (c - centre) * f
                cv2.circle(panel, tuple(np.round(px(sc)).astype(int)), max(1, int(round(r * f * s / (2 * half)))),
                           draw.ORANGE, 1, draw.LINE)
    if ok.all():
        draw.polyline(panel, px(foot), draw.WHITE, True, 1)
    pos, size, heading = (_get(step, ("targets", k)) for k in ("position", "size", "heading"))
    ids = step.get(("targets", "id"), None)
    if trail is not None and len(trail) > 1:
        for j in range(trail.shape[1]):
            draw.polyline(panel, px(trail[:, j]), draw.id_colour(int(ids[j]) if ids is not None else j), False, 1)
    if pos is not None:
        feet = footprint_corners(pos, size, heading)[..., :2].numpy()
        for j in range(pos.shape[0]):
            cv2.fillConvexPoly(panel, np.round(px(feet[j])).astype(np.int32),
                               draw.id_colour(int(ids[j]) if ids is not None else j), draw.LINE)
    est = _get(step, ("estimate", "position"))
    ready = step.get(("estimate", "ready"), None)
    if est is not None and (ready is None or bool(ready.reshape(-1)[0])):
        draw.cross(panel, px(est.numpy()), draw.MAGENTA, 4, 1)
    draw.cross(panel, (s / 2, s / 2), draw.WHITE, 5, 1)
    cv2.putText(panel, f"{2 * half:.0f} m", (4, 12), draw.FONT, 0.35, draw.WHITE, 1, draw.LINE)
    cv2.rectangle(panel, (0, 0), (s - 1, s - 1), draw.GREY, 1)
    img[y0:y0 + s, x0:x0 + s] = panel
