"""Drawing primitives on RGB ``uint8`` images ``[H, W, 3]`` (numpy, OpenCV's C++ drawing, in place).

Conventions every annotator here follows:

* colours are RGB triples (the renderer's channel order), never BGR;
* a box ``(x1, y1, x2, y2)`` in pixels is drawn as a one-pixel (or ``thickness``) outline whose outermost pixels
  are the columns ``round(x1)`` and ``round(x2)`` and the rows ``round(y1)`` and ``round(y2)``, clipped to the
  image (``tests/test_viz.py`` checks the edge pixels);
* text sits on a filled dark backing rectangle, so it stays legible on any background;
* :func:`id_colour` gives track / target ids stable, distinct colours (the same id, the same colour in every
  frame and every video).
"""
from __future__ import annotations

import functools
import math

import cv2
import numpy as np

FONT = cv2.FONT_HERSHEY_SIMPLEX
LINE = cv2.LINE_AA

WHITE = (255, 255, 255)
BLACK = (0, 0, 0)
GREY = (160, 160, 160)
RED = (230, 40, 40)
GREEN = (40, 220, 70)
YELLOW = (250, 220, 40)
CYAN = (40, 220, 240)
MAGENTA = (230, 60, 230)
ORANGE = (255, 150, 30)

#: 12 well-separated colours for ids (Tableau / ColorBrewer "Paired"-like), RGB
PALETTE = (
    (31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189), (140, 86, 75),
    (227, 119, 194), (188, 189, 34), (23, 190, 207), (255, 187, 120), (152, 223, 138), (174, 199, 232),
)


def id_colour(i: int) -> tuple[int, int, int]:
    """The colour of id ``i`` (cycling through :data:`PALETTE`)."""
    return PALETTE[int(i) % len(PALETTE)]


def _pt(x: float, y: float) -> tuple[int, int]:
    return int(round(float(x))), int(round(float(y)))


def _corners(img: np.ndarray, xyxy) -> tuple[int, int, int, int] | None:
    """The rounded pixel corners ``(a, b, c, d)`` of ``xyxy`` (left, top, right, bottom), or ``None`` when a
    coordinate is not finite or the box lies wholly off the image."""
    h, w = img.shape[:2]
    x1, y1, x2, y2 = (float(v) for v in xyxy)
    if not all(math.isfinite(v) for v in (x1, y1, x2, y2)):
        return None
    a, b = _pt(min(x1, x2), min(y1, y2))
    c, d = _pt(max(x1, x2), max(y1, y2))
    return None if c < 0 or d < 0 or a >= w or b >= h else (a, b, c, d)


def box(img: np.ndarray, xyxy, colour, thickness: int = 1) -> None:
    """The outline of ``xyxy`` (module docstring); a box with no area inside the image draws nothing."""
    corners = _corners(img, xyxy)
    if corners is None:
        return
    a, b, c, d = corners
    # cv2.rectangle with thickness t paints +-t//2 around the edge line: draw inwards instead, so the outermost
    # pixels are the box's own coordinates
    t = max(1, int(thickness))
    for k in range(t):
        if c - a - 2 * k < 0 or d - b - 2 * k < 0:
            break
        cv2.rectangle(img, (a + k, b + k), (c - k, d - k), colour, 1, cv2.LINE_8)


def dashed_box(img: np.ndarray, xyxy, colour, dash: int = 6, gap: int = 4) -> None:
    """A one-pixel dashed outline of ``xyxy`` on the same edge pixels as :func:`box` (the corners always drawn)."""
    corners = _corners(img, xyxy)
    if corners is None:
        return
    a, b, c, d = corners
    period = max(1, int(dash)) + max(0, int(gap))
    for (p0, p1) in (((a, b), (c, b)), ((a, d), (c, d)), ((a, b), (a, d)), ((c, b), (c, d))):
        length = max(p1[0] - p0[0], p1[1] - p0[1])
        for s in range(0, length + 1, period):
            e = min(length, s + max(1, int(dash)) - 1)
            dx, dy = (1, 0) if p1[1] == p0[1] else (0, 1)
            cv2.line(img, (p0[0] + dx * s, p0[1] + dy * s), (p0[0] + dx * e, p0[1] + dy * e), colour, 1, cv2.LINE_8)


def text_size(s: str, scale: float = 0.4) -> tuple[int, int]:
    """Width and height of the backing box :func:`text` draws for ``s``."""
    (tw, th), base = cv2.getTextSize(s, FONT, scale, 1)
    return tw + 4, th + base + 3


def contrast(colour) -> tuple[int, int, int]:
    """Black or white, whichever reads better on ``colour`` (by its luma)."""
    r, g, b = (float(v) for v in colour)
    return BLACK if 0.299 * r + 0.587 * g + 0.114 * b > 140 else WHITE


def text(img: np.ndarray, s: str, org, colour=WHITE, scale: float = 0.4, backing=BLACK) -> tuple[int, int]:
    """``s`` with its top-left corner at ``org`` on a filled backing box; returns the box's bottom-right."""
    (tw, th), base = cv2.getTextSize(s, FONT, scale, 1)
    x, y = _pt(*org)
    if backing is not None:
        cv2.rectangle(img, (x, y), (x + tw + 4, y + th + base + 3), backing, -1)
    cv2.putText(img, s, (x + 2, y + th + 2), FONT, scale, colour, 1, LINE)
    return x + tw + 4, y + th + base + 3


def arrow(img: np.ndarray, start, end, colour, thickness: int = 2) -> None:
    cv2.arrowedLine(img, _pt(*start), _pt(*end), colour, thickness, LINE, tipLength=0.15)


def cross(img: np.ndarray, centre, colour, size: int = 8, thickness: int = 1) -> None:
    x, y = _pt(*centre)
    cv2.line(img, (x - size, y), (x + size, y), colour, thickness, cv2.LINE_8)
    cv2.line(img, (x, y - size), (x, y + size), colour, thickness, cv2.LINE_8)


def polyline(img: np.ndarray, pts: np.ndarray, colour, closed: bool = True, thickness: int = 1) -> None:
    pts = np.asarray(pts, np.float64)
    pts = pts[np.isfinite(pts).all(-1)]
    if len(pts) >= 2:
        cv2.polylines(img, [np.round(pts).astype(np.int32)], closed, colour, thickness, LINE)


def blend_mask(img: np.ndarray, mask: np.ndarray, colour, alpha: float = 0.4) -> None:
    """Tint the pixels of the boolean ``mask`` ``[H, W]`` with ``colour`` at opacity ``alpha``."""
    if mask.any():
        sel = img[mask].astype(np.float32)
        img[mask] = np.clip(sel * (1 - alpha) + np.asarray(colour, np.float32) * alpha, 0, 255).astype(np.uint8)


def box_mask(mask_prob: np.ndarray, xyxy, height: int, width: int, threshold: float = 0.5) -> np.ndarray:
    """A detection's mask in its box grid (``[m, m]`` probabilities, ``("detections", "mask_prob")``) pasted into
    an image-sized boolean mask: resized to the box and thresholded."""
    out = np.zeros((height, width), bool)
    x1, y1, x2, y2 = (float(v) for v in xyxy)
    a, b = max(0, int(math.floor(x1))), max(0, int(math.floor(y1)))
    c, d = min(width, int(math.ceil(x2))), min(height, int(math.ceil(y2)))
    if c - a < 1 or d - b < 1 or x2 - x1 < 1 or y2 - y1 < 1:
        return out
    full_w, full_h = max(1, int(round(x2 - x1))), max(1, int(round(y2 - y1)))
    big = cv2.resize(mask_prob.astype(np.float32), (full_w, full_h), interpolation=cv2.INTER_LINEAR) > threshold
    ox, oy = a - int(math.floor(x1)), b - int(math.floor(y1))
    crop = big[oy:oy + (d - b), ox:ox + (c - a)]
    out[b:b + crop.shape[0], a:a + crop.shape[1]] = crop
    return out


def bar(img: np.ndarray, org, width: int, height: int, fraction: float, colour, label: str | None = None) -> None:
    """A horizontal bar filled to ``fraction`` (clipped to [0, 1] for drawing only), with an outline."""
    x, y = _pt(*org)
    f = min(1.0, max(0.0, float(fraction))) if math.isfinite(float(fraction)) else 0.0
    cv2.rectangle(img, (x, y), (x + width, y + height), BLACK, -1)
    if f > 0:
        cv2.rectangle(img, (x, y), (x + int(round(f * width)), y + height), colour, -1)
    cv2.rectangle(img, (x, y), (x + width, y + height), WHITE, 1, cv2.LINE_8)
    if label:
        text(img, label, (x + width + 4, y - 3), WHITE, 0.35, backing=None)


def legend(img: np.ndarray, entries: list[tuple[str, tuple]], org) -> None:
    """A column of colour swatches with their names, on a dark panel, top-left at ``org`` (drawn once per list of
    entries and pasted: a video draws the same legend on every frame)."""
    patch = _legend_patch(tuple((name, tuple(colour)) for name, colour in entries))
    x, y = _pt(*org)
    h, w = img.shape[:2]
    ph, pw = min(patch.shape[0], h - y), min(patch.shape[1], w - x)
    if x >= 0 and y >= 0 and ph > 0 and pw > 0:
        img[y:y + ph, x:x + pw] = patch[:ph, :pw]


@functools.lru_cache(maxsize=16)
def _legend_patch(entries: tuple) -> np.ndarray:
    widths = [cv2.getTextSize(name, FONT, 0.35, 1)[0][0] for name, _ in entries]
    patch = np.zeros((14 * len(entries) + 5, 20 + (max(widths) if widths else 0) + 7, 3), np.uint8)
    _draw_legend(patch, list(entries), (0, 0))
    patch.setflags(write=False)
    return patch


def _draw_legend(img: np.ndarray, entries: list[tuple[str, tuple]], org) -> None:
    x, y = _pt(*org)
    widths = [cv2.getTextSize(name, FONT, 0.35, 1)[0][0] for name, _ in entries]
    panel_w = 20 + (max(widths) if widths else 0) + 6
    cv2.rectangle(img, (x, y), (x + panel_w, y + 14 * len(entries) + 4), BLACK, -1)
    for k, (name, colour) in enumerate(entries):
        yy = y + 4 + 14 * k
        cv2.rectangle(img, (x + 4, yy + 2), (x + 14, yy + 10), colour, -1)
        cv2.putText(img, name, (x + 18, yy + 10), FONT, 0.35, WHITE, 1, LINE)
