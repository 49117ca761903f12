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
    horizon_s: float | None = None  # t_occ / t_exit urgency horizon (task.horizon_s; task=occlusion only)
    inset: bool = True
    inset_px: int = 150           # the inset's side (from_env: 150 at 640x480, smaller on small images)

    @classmethod
    def from_env(cls, env, desired_area_frac: float, *, horizon_s: float | None, inset: bool = True) -> "ServoView":
        """``horizon_s``: task=occlusion's ``task.horizon_s`` (None: a task without t_occ / t_exit)."""
        base = getattr(env, "base_env", env)
        cam = base.camera
        return cls(cam.width, cam.height, base.intrinsics.float().cpu(), base.mount_rotation.float().cpu(),
                   cam.mount, float(base.cfg.dt), float(desired_area_frac) * cam.width * cam.height,
                   None if horizon_s is None else float(horizon_s), bool(inset),
                   inset_px=max(24, min(150, min(cam.width, cam.height) * 5 // 16)))


#: every key the annotator reads (absent ones are skipped): what :func:`step_views` takes out of a rollout
KEYS = (("uav", "position"), ("uav", "attitude"),
        *(("detections", k) for k in ("fused_boxes", "boxes", "valid", "confidence", "obj_prob", "cls_prob",
                                      "mask_prob", "masks")),
        ("occluders", "centre"), ("occluders", "radius"), ("occluders", "height"),
        ("ibvs", "found"), ("ibvs", "box"), ("ibvs", "error"), ("next", "ibvs", "lost"),
        ("estimate", "position"), ("estimate", "ready"), ("estimate", "cov"),
        ("occlusion", "t_occ"), ("occlusion", "t_exit"), ("occlusion", "hidden"),
        ("targets", "position"), ("targets", "size"), ("targets", "heading"), ("targets", "id"))


def step_views(td_ep: TensorDictBase, length: int, view: "ServoView") -> list[dict]:
    """The steps ``0 .. length - 1`` of an episode ``[S]`` as plain dicts: the tensors of :data:`KEYS` (on the CPU)
    and, under ``"geometry"``, the step's projections computed for the whole episode at once
    (:func:`episode_geometry`): what :func:`annotate_servo` reads, with no TensorDict indexing and no small torch
    call per frame."""
    present = set(td_ep.keys(include_nested=True, leaves_only=True))
    arrays = {k: td_ep.get(k)[:length].detach().cpu() for k in KEYS if k in present}
    geometry = episode_geometry(arrays, view)
    return [{**{k: a[t] for k, a in arrays.items()}, "geometry": {k: g[t] for k, g in geometry.items()}}
            for t in range(length)]


def episode_geometry(arrays: dict, view: "ServoView") -> dict:
    """Pixel geometry ``[S, ...]`` (numpy, NaN behind the camera) of an episode's steps, batched: ``rims`` ``[S, K,
    RIM, 2]`` (the occluder discs' rims), ``estimate`` ``[S, 2]`` and ``ellipse`` ``[S, RIM, 2]`` (the Kalman
    position and its 2-sigma contour on the ground), ``footprint`` ``[S, 4, 2]`` (the ground seen at the image
    corners, world metres) and ``feet`` ``[S, T, 4, 2]`` (the targets' footprints, world metres)."""
    cam = arrays.get(("uav", "position"))
    if cam is None:
        return {}
    cam = cam.float()
    s = cam.shape[0]
    att = arrays.get(("uav", "attitude"))
    att = torch.zeros(s, 3) if att is None else att.float()
    rot = camera_rotation(view.mount, view.mount_rotation, att).expand(s, 3, 3)
    out = {}
    centres = arrays.get(("occluders", "centre"))
    if centres is not None and centres.shape[1]:
        k = centres.shape[1]
        rims = _rim(centres.float(), arrays[("occluders", "radius")].float(), arrays[("occluders", "height")].float())
        out["rims"] = _project(view, rims.reshape(s, k * RIM, 3), cam, rot).reshape(s, k, RIM, 2)
    est = arrays.get(("estimate", "position"))
    if est is not None:
        est = est.float()
        out["estimate"] = _project(view, torch.cat([est, torch.zeros(s, 1)], -1).unsqueeze(1), cam, rot)[:, 0]
        cov = arrays.get(("estimate", "cov"))
        if cov is not None:
            out["ellipse"] = _project(view, _ellipse_ground(est, cov.float()[:, :2, :2]), cam, rot)
    corners = torch.tensor([[0.0, 0.0], [view.width, 0.0], [view.width, view.height], [0.0, view.height]])
    out["footprint"] = backproject_to_ground(corners.expand(s, 4, 2), cam.unsqueeze(1).expand(s, 4, 3),
                                             rot.unsqueeze(1), view.intrinsics)[..., :2].numpy()
    pos = arrays.get(("targets", "position"))
    if pos is not None:
        out["feet"] = footprint_corners(pos.float(), arrays[("targets", "size")].float(),
                                        arrays[("targets", "heading")].float())[..., :2].numpy()
    out.update(_inset_geometry(arrays, out, cam.double().numpy(), view.inset_px))
    return out


def _inset_geometry(arrays: dict, geo: dict, cam: np.ndarray, s: int) -> dict:
    """The inset's pixels ``[S, ...]``: a north-up window of half-width ``half`` metres (1.4 x the farthest corner
    of the camera footprint) centred on the UAV; ``to_px`` of each step maps world metres to inset pixels."""
    foot = geo["footprint"].astype(np.float64)
    rel = np.abs(foot - cam[:, None, :2])
    rel[~np.isfinite(rel)] = -np.inf
    half = np.maximum(np.where(np.isfinite(rel.max((1, 2))), rel.max((1, 2)) * 1.4, 2.0 * cam[:, 2]), 1.0)
    scale = s / (2 * half)  # [S]

    def to_px(xy: np.ndarray) -> np.ndarray:  # xy [S, ..., 2] world metres
        extra = (slice(None),) + (None,) * (xy.ndim - 2)
        u = s / 2 + (xy[..., 0] - cam[extra + (0,)]) * scale[extra]
        v = s / 2 - (xy[..., 1] - cam[extra + (1,)]) * scale[extra]
        return np.stack([u, v], -1)

    out = {"inset_half": half, "inset_scale": scale, "inset_foot": to_px(foot)}
    if "feet" in geo:
        out["inset_feet"] = np.round(to_px(geo["feet"].astype(np.float64))).astype(np.int32)
    est = arrays.get(("estimate", "position"))
    if est is not None:
        out["inset_est"] = to_px(est.double().numpy())
    centres = arrays.get(("occluders", "centre"))
    if centres is not None and centres.shape[1]:
        c = centres.double().numpy()
        r, h = arrays[("occluders", "radius")].double().numpy(), arrays[("occluders", "height")].double().numpy()
        f = np.where(cam[:, None, 2] > h, cam[:, None, 2] / np.maximum(cam[:, None, 2] - h, 1e-9), np.nan)
        shadow = cam[:, None, :2] + (c - cam[:, None, :2]) * f[..., None]  # scaled by cz / (cz - h) about C
        out["inset_discs"] = np.round(to_px(c)).astype(np.int64)
        out["inset_disc_r"] = np.maximum(1, np.round(r * scale[:, None])).astype(np.int64)
        out["inset_shadows"] = np.round(np.nan_to_num(to_px(shadow), nan=-1e6)).astype(np.int64)
        out["inset_shadow_r"] = np.maximum(1, np.round(np.nan_to_num(r * f, nan=0.0) * scale[:, None])).astype(np.int64)
        out["inset_shadow_on"] = np.isfinite(f)
    return out


LEGEND = [("detection", draw.YELLOW), ("mask", draw.CYAN), ("target", draw.GREEN), ("error", draw.RED),
          ("desired size", draw.GREY), ("occluder", draw.ORANGE), ("estimate", draw.MAGENTA)]


def _get(step: TensorDictBase, key):
    value = step.get(key, None)
    return None if value is None else value.detach().float().cpu()


def _project(view: ServoView, points_w: torch.Tensor, cam: torch.Tensor, rot: torch.Tensor) -> np.ndarray:
    """Pixels ``[..., N, 2]`` of world points ``[..., N, 3]`` (camera ``[..., 3]``, ``R_WC`` ``[..., 3, 3]``); points
    behind the camera are NaN."""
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
    """``[..., RIM, 3]`` ground points of the ``sigmas`` contour of ``N(mean, cov)`` (``mean`` ``[..., 2]``, ``cov``
    ``[..., 2, 2]``)."""
    vals, vecs = torch.linalg.eigh(0.5 * (cov + cov.mT))
    axes = vecs * torch.sqrt(vals.clamp(min=0.0)).unsqueeze(-2) * sigmas
    a = torch.linspace(0, 2 * math.pi, RIM + 1)[:-1]
    circle = torch.stack([torch.cos(a), torch.sin(a)], -1)
    xy = mean.unsqueeze(-2) + circle @ axes.mT
    return torch.cat([xy, torch.zeros(*xy.shape[:-1], 1)], -1)


def annotate_servo(img: np.ndarray, step: TensorDictBase | dict, view: ServoView, *, index: int, ret: float,
                   trail: np.ndarray | None = None) -> np.ndarray:
    """Draw the overlays of the module docstring on ``img`` (RGB ``[H, W, 3]``, in place) and return it.

    ``step``: one step of a rollout, a TensorDict (``rollout[episode, t]``) or a dict of its keys
    (:func:`step_views`, faster over a whole episode).
    ``index``: the step number; ``ret``: the return up to and including this step's reward; ``trail``: the
    targets' ground positions so far ``[t + 1, T, 2]`` for the inset.
    """
    if "geometry" not in step:  # one TensorDict step: the episode path with an episode of one
        step = step_views(step.unsqueeze(0), 1, view)[0]
    w, h = view.width, view.height
    geo = step["geometry"]
    cx, cy = w / 2.0, h / 2.0

    _draw_detections(img, step, w, h)

    # desired size, image centre
    side = math.sqrt(view.desired_area)
    draw.box(img, (cx - side / 2, cy - side / 2, cx + side / 2, cy + side / 2), draw.GREY, 1)
    draw.cross(img, (cx, cy), draw.WHITE, 8)

    # occluder discs (their rims at their heights, as the camera sees them)
    for rim in geo.get("rims", ()):
        draw.polyline(img, rim, draw.ORANGE, True, 1)

    found = _draw_target(img, step, geo, cx, cy, w, h)
    _draw_head_up(img, step, view, index, ret, found)

    draw.legend(img, LEGEND, (4, h - 14 * len(LEGEND) - 8))
    if view.inset and "footprint" in geo:
        inset(img, step, view, trail)
    return img


def _draw_detections(img: np.ndarray, step, w: int, h: int) -> None:
    """The valid detections: their masks (cyan, blended), then their boxes (yellow, the fused ones when present)
    with their confidences."""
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


def _draw_target(img: np.ndarray, step, geo: dict, cx: float, cy: float, w: int, h: int) -> bool:
    """The tracked target's box (green), the state's error vector from the image centre (red), the Kalman estimate
    (magenta cross) and, while the target is not detected, its covariance ellipse; returns whether it is found."""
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
    ready = step.get(("estimate", "ready"), None)
    if "estimate" in geo and (ready is None or bool(ready.reshape(-1)[0])):
        if np.isfinite(geo["estimate"]).all():
            draw.cross(img, geo["estimate"], draw.MAGENTA, 6, 2)
        if not found and "ellipse" in geo:
            draw.polyline(img, geo["ellipse"], draw.MAGENTA, True, 1)
    return found


def _draw_head_up(img: np.ndarray, step, view: ServoView, index: int, ret: float, found: bool) -> None:
    """The head-up lines: frame, time, return and status; ``t_occ`` and ``t_exit`` bars; "target hidden"."""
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


def inset(img: np.ndarray, step: dict, view: ServoView, trail: np.ndarray | None) -> None:
    """The top-down inset (bottom-right, north up, centred on the UAV): camera footprint (white), UAV (white
    cross), targets (their footprints, coloured by id) and trail, discs (filled) and their ground shadows (orange
    outline: the ground the disc hides from the camera), the Kalman estimate (magenta). ``step``: a
    :func:`step_views` dict (its ``geometry`` holds the inset's pixels)."""
    s = view.inset_px
    h, w = img.shape[:2]
    x0, y0 = w - s - 4, h - s - 4
    geo = step["geometry"]
    panel = np.full((s, s, 3), 30, np.uint8)
    if "inset_discs" in geo:
        for (cx, cy), r, (sx, sy), sr, on in zip(geo["inset_discs"].tolist(), geo["inset_disc_r"].tolist(),
                                                 geo["inset_shadows"].tolist(), geo["inset_shadow_r"].tolist(),
                                                 geo["inset_shadow_on"].tolist()):
            cv2.circle(panel, (cx, cy), r, (96, 78, 66), -1, draw.LINE)
            if on:
                cv2.circle(panel, (sx, sy), sr, draw.ORANGE, 1, draw.LINE)
    foot = geo["inset_foot"]
    if np.isfinite(foot).all():
        draw.polyline(panel, foot, draw.WHITE, True, 1)
    ids = step.get(("targets", "id"))
    feet = geo.get("inset_feet", ())
    ids = list(range(len(feet))) if ids is None else ids.tolist()
    if trail is not None and len(trail) > 1:
        cam = step[("uav", "position")].double().numpy()
        scale = float(geo["inset_scale"])
        u = s / 2 + (trail[..., 0] - cam[0]) * scale
        v = s / 2 - (trail[..., 1] - cam[1]) * scale
        for j in range(trail.shape[1]):
            draw.polyline(panel, np.stack([u[:, j], v[:, j]], -1), draw.id_colour(ids[j]), False, 1)
    for j, poly in enumerate(feet):
        cv2.fillConvexPoly(panel, poly, draw.id_colour(ids[j]), draw.LINE)
    ready = step.get(("estimate", "ready"))
    if "inset_est" in geo and (ready is None or bool(ready.reshape(-1)[0])):
        draw.cross(panel, geo["inset_est"], draw.MAGENTA, 4, 1)
    draw.cross(panel, (s / 2, s / 2), draw.WHITE, 5, 1)
    cv2.putText(panel, f"{2 * float(geo['inset_half']):.0f} m", (4, 12), draw.FONT, 0.35, draw.WHITE, 1, draw.LINE)
    cv2.rectangle(panel, (0, 0), (s - 1, s - 1), draw.GREY, 1)
    img[y0:y0 + s, x0:x0 + s] = panel
