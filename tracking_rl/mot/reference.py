"""The outside trackers: Roboflow's ``trackers`` package (SORT, ByteTrack, OC-SORT, BoT-SORT on
``supervision.Detections``) run over the same detections as our trackers (``tracker=sort | supervision | ocsort |
botsort``; ``supervision`` is its ByteTrack, the successor of ``supervision.ByteTrack``, removed from supervision
0.31).

``trackers`` 2.6.1 is installed with ``pip install --no-deps trackers==2.6.1``: its ``opencv-python`` requirement
would clash with this project's ``opencv-python-headless``, whose ``cv2`` serves it as well.

Each peer is built with the keyword arguments given (``task.peers.<name>``), the library's own defaults for the
rest. Semantics shared by the four that show in the output (checked in ``tests/test_mot_reference.py``):

* a track is output only once confirmed (``minimum_consecutive_frames`` consecutive matches; ByteTrack never on
  the spawning frame itself, so even with ``minimum_consecutive_frames=1`` a track's first row is the frame after
  its first detection). Rows with ``tracker_id = -1`` (unconfirmed tracklets, unmatched detections) are dropped;
* the output boxes and scores are the *matched detections'* (not the Kalman estimates), and a lost track outputs
  nothing until it is matched again (within ``lost_track_buffer`` frames, scaled by ``frame_rate / 30``);
* ids are 0-based there; here they are shifted by +1 (MOTChallenge ids are >= 1).

Camera-motion compensation (``cameras``, from ``task.association.cmc=truth``): the peers track in the world frame
of the scene (its frame-1 image plane). Each detection's centre is mapped by ``T_t^-1`` and its size divided by
the similarity's scale ``s_t``; each output box is mapped back by ``T_t`` and ``s_t`` (the exact inverse, so a
matched detection comes out as it went in). This is the same oracle camera as our trackers' ``truth``, given to
the peers' state instead of their Kalman prediction. BoT-SORT's own compensation (``enable_cmc``) estimates the
motion from the image and is skipped by the library when no image is given, as here: the simulated sequences
have boxes, not frames.
"""
from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np

from tracking_rl.data.tracks import Tracks
from tracking_rl.tracking import cmc

INSTALL = "pip install --no-deps trackers==2.6.1"

#: ``tracker=`` name -> the ``trackers`` class
PEERS = {"sort": "SORTTracker", "supervision": "ByteTrackTracker", "ocsort": "OCSORTTracker",
         "botsort": "BoTSORTTracker"}


def _import(name: str):
    try:
        import supervision as sv  # lazy: optional extra (supervision)
        import trackers  # lazy: optional extra (trackers)
    except ImportError as err:
        raise ImportError("the outside trackers need Roboflow's `trackers` package (with supervision); "
                          f"install it with `{INSTALL}` ({err})") from err
    return sv, getattr(trackers, PEERS[name])


def _frame(item, k: int) -> tuple[np.ndarray, np.ndarray]:
    """``(boxes_xyxy [N, 4], scores [N])`` of frame ``k + 1`` as float32 numpy arrays (torch tensors accepted)."""
    if isinstance(item, dict):
        item = (item["boxes"], item["scores"])
    if not isinstance(item, (tuple, list)) or len(item) not in (2, 3):
        raise ValueError(f"run_peer: frame {k + 1} is {type(item).__name__}; expected "
                         "(boxes_xyxy, scores[, masks]) or a mapping with 'boxes', 'scores'")
    boxes, scores = (np.asarray(x.detach().cpu() if hasattr(x, "detach") else x, dtype=np.float32)
                     for x in item[:2])
    boxes = boxes.reshape(-1, 4)
    scores = scores.reshape(-1)
    if len(boxes) != len(scores):
        raise ValueError(f"run_peer: frame {k + 1} has {len(boxes)} boxes but {len(scores)} scores")
    return boxes, scores


def warp_boxes(xyxy: np.ndarray, camera: np.ndarray, inverse: bool = False) -> np.ndarray:
    """Boxes ``[N, 4]`` (x1, y1, x2, y2) through the similarity ``camera = [s R | d]`` (``[2, 3]``, ``x -> A[:, :2]
    x + A[:, 2]``): the centre is mapped (:func:`tracking_rl.tracking.cmc.apply`), the size scaled by ``s =
    sqrt(|det A[:, :2]|)``; ``inverse`` applies the inverse map (:func:`tracking_rl.tracking.cmc.invert`). float64."""
    xyxy = np.asarray(xyxy, np.float64).reshape(-1, 4)
    camera = np.asarray(camera, np.float64)
    if inverse:
        camera = cmc.invert(camera)
    s = np.sqrt(abs(np.linalg.det(camera[:, :2])))
    centre = cmc.apply(camera, (xyxy[:, :2] + xyxy[:, 2:]) / 2)
    half = (xyxy[:, 2:] - xyxy[:, :2]) * s / 2
    return np.concatenate([centre - half, centre + half], axis=1)


def run_peer(name: str, frames: Iterable, *, width: int | None = None, height: int | None = None,
             cameras: Sequence | None = None, **kwargs) -> Tracks:
    """Run the ``trackers`` peer ``name`` (:data:`PEERS`; ``kwargs``: its constructor's keyword arguments) over
    ``frames`` (item ``k`` = frame ``k + 1``: ``(boxes_xyxy [N, 4], scores [N][, masks])`` or ``{"boxes",
    "scores"}``, as for :func:`~tracking_rl.tracking.runner.run_tracker`; ``Sequence.frame_detections()`` gives them).
    ``cameras``: one world-to-image similarity ``[2, 3]`` per frame (``Sequence.frame_cameras()``) to track in the
    world frame (module docstring), or ``None``.

    ``width`` / ``height`` (the image size, as our trackers take it) are accepted and unused: the peers do not
    depend on the image size and do not clip boxes to it.

    Returns the confirmed rows as :class:`Tracks` like ``run_tracker``: 1-based ``frame``, ``id`` (the library's
    0-based id + 1), ``xywh`` (the matched detection's box), ``score``; rows by frame, then id. Masks are ignored.
    """
    if name not in PEERS:
        raise ValueError(f"tracker: expected one of {' | '.join(PEERS)}, got {name!r}")
    sv, cls = _import(name)
    tracker = cls(**kwargs)
    out_frame, out_id, out_xyxy, out_score = [], [], [], []
    for k, item in enumerate(frames):
        boxes, scores = _frame(item, k)
        camera = None if cameras is None else cameras[k]
        if camera is not None:
            boxes = warp_boxes(boxes, camera, inverse=True).astype(np.float32)
        res = tracker.update(sv.Detections(xyxy=boxes, confidence=scores))
        if not len(res):
            continue
        keep = np.asarray(res.tracker_id) >= 0
        xyxy = np.asarray(res.xyxy, dtype=np.float64)[keep].reshape(-1, 4)
        if camera is not None:
            xyxy = warp_boxes(xyxy, camera)
        out_frame.append(np.full(int(keep.sum()), k + 1, np.int64))
        out_id.append(np.asarray(res.tracker_id)[keep].astype(np.int64) + 1)
        out_xyxy.append(xyxy)
        out_score.append(np.asarray(res.confidence, dtype=np.float64)[keep])
    if not out_frame:
        return Tracks(frame=np.zeros(0, np.int64), id=np.zeros(0, np.int64), xywh=np.zeros((0, 4)),
                      score=np.zeros(0))
    xyxy = np.concatenate(out_xyxy)
    return Tracks(frame=np.concatenate(out_frame), id=np.concatenate(out_id),
                  xywh=np.concatenate([xyxy[:, :2], xyxy[:, 2:] - xyxy[:, :2]], axis=1),
                  score=np.concatenate(out_score)).sorted()
