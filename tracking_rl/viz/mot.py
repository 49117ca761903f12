"""Annotate a frame of ``task=mot`` (a tracker over one sequence) and draw a track table.

:func:`annotate_mot` draws, on a frame image (a data set's frame, or a dark canvas of the sequence's size: the
simulator's MOT scenes are image-plane only), what the tracker saw and did on that frame, from a
:class:`MOTFrameView` of plain arrays and rows (``tracking_rl.mot.videos`` records them while a tracker plays a
sequence; anything else may build them too):

* the frame's detections (thin yellow outlines);
* the ground truth (thin white outlines; grey where the metrics ignore the row: consider flag 0, other classes);
* every live track in its id's colour (:func:`draw.id_colour`): a two-pixel outline for the tracks the tracker
  outputs on this frame, one pixel for the others (tentative tracks, lost tracks at their predicted box), each
  with a label ``id N state`` on a backing box filled in the id's colour, just above the box;
* errors of this frame, from a one-to-one matching of the output boxes to the evaluated ground truth at
  IoU >= 0.5 (per frame: CLEAR MOT's matching also prefers the previous frame's pairs, so its counts can differ
  slightly): a red X in each false positive (an output box matching no ground truth) and a magenta dashed
  outline 3 px around each miss (a ground-truth box no output matches); an output box on an ignored row is
  neither;
* a head-up line (tracker, frame, time, running decision reward, FP / miss counts), the decisions taken on this
  frame (kind, track, action, and for the learned policy its Q-ratio ``Q_i`` of the accept action, seed eq. 10,
  and the fusion score ``F_i``, eq. 11, where Algorithm 2 rules the kind; the decision's reward where scored),
  the track table (:func:`track_table`, top right) and a legend (bottom left).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from tracking_rl.tracking.association import assign, box_iou
from tracking_rl.viz import draw

MATCH_IOU = 0.5        # IoU of a (output, ground truth) match, as the CLEAR / Identity metrics
LABEL_SCALE = 0.4
TABLE_SCALE = 0.35
ROW_H = 14             # pixels per track-table row
ID_PAD = 3             # the id cell's text starts this far in: its first columns are the id colour alone
MISS_MARGIN = 3        # a miss's dashed outline lies this far outside its ground-truth box
CANVAS = 28            # grey level of the canvas of a sequence without frame images

KIND_NAMES = {"matched": "matched", "unmatched_track": "unm. track", "unmatched_detection": "unm. det"}
LEGEND = [("track (id colour)", draw.id_colour(0)), ("ground truth", draw.WHITE), ("detection", draw.YELLOW),
          ("false positive", draw.RED), ("miss", draw.MAGENTA)]


@dataclass
class TrackRow:
    """One live track after the frame (a row of the tracker's track table)."""

    id: int
    state: str                                # tentative | tracked | lost
    box: tuple[float, float, float, float]    # xyxy: the Kalman posterior (the prediction for a lost track)
    age: int = 0                              # frames since it started
    hits: int = 0                             # frames it was updated on
    score: float = float("nan")               # its last detection's confidence
    output: bool = True                       # the tracker outputs it on this frame (a results-file row)


@dataclass
class DecisionRow:
    """One life-cycle decision of the frame."""

    kind: str                                 # matched | unmatched_track | unmatched_detection
    action: str                               # UPDATE | IGNORE_DETECTION | COAST | TERMINATE | START | REJECT
    track_id: int = -1                        # its track (an unmatched detection: the track it started, else -1)
    det_index: int = -1                       # its detection row on this frame (-1: an unmatched track)
    q_ratio: float | None = None              # Q_i of the accept action (eq. 10), where a Q network decided
    fusion: float | None = None               # F_i (eq. 11), where Algorithm 2 ruled the kind
    reward: float | None = None               # its decision reward, where scored


def _boxes(value) -> np.ndarray:
    return np.asarray(value, np.float64).reshape(-1, 4)


@dataclass
class MOTFrameView:
    """What :func:`annotate_mot` draws for one frame (``frame`` 1-based; boxes xyxy pixels)."""

    frame: int
    width: int
    height: int
    fps: float = 30.0
    num_frames: int | None = None
    tracker: str = ""
    tracks: list[TrackRow] = field(default_factory=list)
    decisions: list[DecisionRow] = field(default_factory=list)
    detections: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    gt_boxes: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    gt_ids: np.ndarray | None = None
    gt_ignored: np.ndarray | None = None      # bool [G]: rows the metrics drop (consider 0, other classes)
    ret: float | None = None                  # decision reward summed up to and including this frame
    table: bool = True                        # draw the track table

    def __post_init__(self):
        self.detections, self.gt_boxes = _boxes(self.detections), _boxes(self.gt_boxes)
        g = self.gt_boxes.shape[0]
        self.gt_ids = np.full(g, -1, np.int64) if self.gt_ids is None else np.asarray(self.gt_ids, np.int64)
        self.gt_ignored = np.zeros(g, bool) if self.gt_ignored is None else np.asarray(self.gt_ignored, bool)

    @property
    def time(self) -> float:
        """Seconds since the first frame."""
        return (self.frame - 1) / self.fps


def canvas(width: int, height: int) -> np.ndarray:
    """The dark RGB background of a sequence without frame images."""
    return np.full((int(height), int(width), 3), CANVAS, np.uint8)


def frame_errors(view: MOTFrameView) -> tuple[np.ndarray, np.ndarray]:
    """``(fp, miss)``: indices into ``view.tracks`` of the output tracks matching no ground truth, and into
    ``view.gt_boxes`` of the evaluated ground-truth rows no output matches (one-to-one, IoU >= 0.5, max IoU)."""
    out = np.array([k for k, t in enumerate(view.tracks) if t.output], np.int64)
    pred = _boxes([view.tracks[k].box for k in out])
    gt = view.gt_boxes
    if not len(out) or not len(gt):
        return out, np.flatnonzero(~view.gt_ignored)
    iou = box_iou(pred, gt)
    rows, cols = assign(iou >= MATCH_IOU, 1.0 - iou)
    fp = np.ones(len(out), bool)
    fp[rows] = False
    # an output box on an ignored row (or overlapping one like a match) is not a false positive
    fp &= ~((iou >= MATCH_IOU) & view.gt_ignored[None, :]).any(1)
    miss = np.ones(len(gt), bool)
    miss[cols] = False
    miss &= ~view.gt_ignored
    return out[fp], np.flatnonzero(miss)


def _label(img: np.ndarray, s: str, box, colour) -> None:
    """``s`` on a backing box of ``colour`` whose bottom row is the row just above ``box`` (inside the box, at its
    top, where there is no room above)."""
    tw, th = draw.text_size(s, LABEL_SCALE)
    x1, y1 = int(round(float(box[0]))), int(round(float(box[1])))
    y = y1 - th - 1 if y1 - th - 1 >= 0 else max(0, y1 + 1)
    x = min(max(0, x1), max(0, img.shape[1] - tw - 1))
    draw.text(img, s, (x, y), draw.contrast(colour), LABEL_SCALE, backing=colour)


def _fp_cross(img: np.ndarray, box) -> None:
    x1, y1, x2, y2 = (float(v) for v in box)
    cx, cy = (x1 + x2) / 2, (y1 + y2) / 2
    r = max(3.0, min(x2 - x1, y2 - y1) / 4)
    for sx in (-1, 1):
        cv2.line(img, draw._pt(cx - r, cy - sx * r), draw._pt(cx + r, cy + sx * r), draw.RED, 2, draw.LINE)


def _fmt(value: float | None, spec: str) -> str:
    return "-" if value is None or not math.isfinite(float(value)) else format(float(value), spec)


def decision_text(d: DecisionRow) -> str:
    """One line of the decision panel: ``#id kind ACTION [Q 0.97] [F 0.81] [r +1]``."""
    who = f"#{d.track_id}" if d.track_id >= 0 else f"det {d.det_index}"
    parts = [who, KIND_NAMES.get(d.kind, d.kind), d.action]
    if d.q_ratio is not None:
        parts.append(f"Q {_fmt(d.q_ratio, '.2f')}")
    if d.fusion is not None:
        parts.append(f"F {_fmt(d.fusion, '.2f')}")
    if d.reward is not None:
        parts.append(f"r {_fmt(d.reward, '+.1f')}")
    return " ".join(parts)


def table_size(rows: list[TrackRow]) -> tuple[int, int]:
    """Width and height in pixels of :func:`track_table`'s table of ``rows``."""
    cols = _table_columns(rows)
    return cols[-1], ROW_H * (len(rows) + 1) + 2


TABLE_HEADER = ("id", "state", "age/hits", "score")


def _cells(t: TrackRow) -> tuple[str, ...]:
    return str(int(t.id)), t.state + ("*" if t.output else ""), f"{int(t.age)}/{int(t.hits)}", _fmt(t.score, ".2f")


def _table_columns(rows: list[TrackRow]) -> list[int]:
    """x offsets of the columns' left edges (and, last, the table's width)."""
    cells = [TABLE_HEADER, *(_cells(t) for t in rows)]
    xs = [0]
    for c in range(len(TABLE_HEADER)):
        width = max(draw.text_size(r[c], TABLE_SCALE)[0] for r in cells)
        xs.append(xs[-1] + width + 4 + (ID_PAD if c == 0 else 0))
    return xs


def track_table(img: np.ndarray, rows: list[TrackRow], org=None) -> tuple[int, int, int, int]:
    """A table of ``rows`` (id, state, age/hits, score; ``*`` marks the tracks output on the frame) on a dark
    panel, top-left at ``org`` (default: the image's top-right corner); each row's id cell is filled in the id's
    colour (``ROW_H`` pixels a row, the header first). Returns the table's ``(x1, y1, x2, y2)``."""
    xs = _table_columns(rows)
    w, h = table_size(rows)
    if org is None:
        org = (img.shape[1] - w - 4, 4)
    x0, y0 = int(round(float(org[0]))), int(round(float(org[1])))
    cv2.rectangle(img, (x0, y0), (x0 + w, y0 + h), draw.BLACK, -1)
    for c, name in enumerate(TABLE_HEADER):
        draw.text(img, name, (x0 + xs[c] + (ID_PAD if c == 0 else 0), y0), draw.GREY, TABLE_SCALE, backing=None)
    for k, t in enumerate(rows):
        y = y0 + ROW_H * (k + 1)
        colour = draw.id_colour(t.id)
        # the id cell: filled in the id's colour, one pixel short of the next row (rows stay apart)
        cv2.rectangle(img, (x0 + 1, y + 1), (x0 + xs[1] - 2, y + ROW_H - 1), colour, -1)
        for c, s in enumerate(_cells(t)):
            ink = draw.contrast(colour) if c == 0 else (draw.WHITE if t.output else draw.GREY)
            draw.text(img, s, (x0 + xs[c] + (ID_PAD if c == 0 else 0), y), ink, TABLE_SCALE, backing=None)
    return x0, y0, x0 + w, y0 + h


def annotate_mot(img: np.ndarray, view: MOTFrameView) -> np.ndarray:
    """Draw the overlays of the module docstring on ``img`` (RGB ``[H, W, 3]``, in place) and return it."""
    h, w = img.shape[:2]
    for b in view.detections:
        draw.box(img, b, draw.YELLOW, 1)
    for b, ignored in zip(view.gt_boxes, view.gt_ignored):
        draw.box(img, b, draw.GREY if ignored else draw.WHITE, 1)
    for t in view.tracks:
        draw.box(img, t.box, draw.id_colour(t.id), 2 if t.output else 1)
    fp, miss = frame_errors(view)
    for k in fp:
        _fp_cross(img, view.tracks[k].box)
    for g in miss:
        x1, y1, x2, y2 = view.gt_boxes[g]
        m = MISS_MARGIN
        draw.dashed_box(img, (x1 - m, y1 - m, x2 + m, y2 + m), draw.MAGENTA)
    for t in view.tracks:
        _label(img, f"id {int(t.id)} {t.state}", t.box, draw.id_colour(t.id))

    frames = f"/{view.num_frames}" if view.num_frames else ""
    head = f"{view.tracker + '  ' if view.tracker else ''}frame {view.frame:4d}{frames}  t {view.time:6.2f} s"
    if view.ret is not None:
        head += f"  reward {view.ret:+8.1f}"
    head += f"  FP {len(fp)}  miss {len(miss)}"
    _, y = draw.text(img, head, (4, 4))

    legend_top = h - 14 * len(LEGEND) - 8
    room = max(0, (legend_top - y - 8) // 13)
    shown = view.decisions if len(view.decisions) <= room else view.decisions[:max(0, room - 1)]
    y += 4
    for d in shown:
        colour = draw.id_colour(d.track_id) if d.track_id >= 0 else draw.YELLOW
        cv2.rectangle(img, (4, y + 2), (9, y + 10), colour, -1)
        _, y = draw.text(img, decision_text(d), (12, y), draw.WHITE, 0.35)
    if len(shown) < len(view.decisions) and room:
        draw.text(img, f"... {len(view.decisions) - len(shown)} more decisions", (12, y), draw.GREY, 0.35)
    if view.table and view.tracks:
        track_table(img, view.tracks)
    draw.legend(img, LEGEND, (4, legend_top))
    return img
