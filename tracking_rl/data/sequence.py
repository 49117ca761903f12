"""``Sequence``: one MOT sequence as the tracker and the metrics see it (simulated or read from disk)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tracking_rl.data.tracks import Tracks, detections_from_tracks


@dataclass(eq=False)
class Sequence:
    """One sequence of ``num_frames`` frames (1-based) of ``width x height`` images.

    * ``gt``: ground truth, one row per (frame, target): ``frame``, ``id`` (>= 1), ``xywh`` (amodal box; it may
      reach outside the image), ``visibility`` in [0, 1], ``score`` = the MOTChallenge *consider* flag: 1 =
      evaluated, 0 = ignored (the metrics drop the row and any prediction matched to it at IoU >= 0.5);
      ``category`` the class code (1 for simulated targets).
    * ``detections``: the detector's output, ``frame``, ``xywh``, ``score`` (``id`` = -1).
    * ``ignore``: ignored regions (``frame``, ``xywh``), VisDrone / UAVDT; ``None`` if the format has none.
    * ``classes``: the evaluated category codes (``None``: every category in ``gt``).
    * ``detect_seconds``: the detector's wall time over the frames, when detections came from a detector
      run here (``data.detections=detector``); 0 for files and simulated detections.
    * ``frame_dir``: the folder of the sequence's frame images (one per frame, in name order) where a data set on
      disk has them; ``None`` for simulated sequences (image-plane only) and frames not on disk.
    * ``frame_rate``: frames per second where the data set says (``seqinfo.ini``), else ``None``.
    * ``camera``: float64 ``[num_frames, 2, 3]``, the world-to-image similarity ``T_t`` of each frame (``x ->
      A[:, :2] x + A[:, 2]``, the identity on frame 1) of a simulated sequence (``SceneBatch.camera``), the truth
      for ``task.association.cmc=truth``; ``None`` for a data set on disk.
    """

    name: str
    width: int
    height: int
    num_frames: int
    gt: Tracks
    detections: Tracks
    ignore: Tracks | None = None
    classes: tuple[int, ...] | None = None
    detect_seconds: float = 0.0
    frame_dir: Path | None = None
    frame_rate: float | None = None
    camera: np.ndarray | None = None

    def frame_detections(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """Per frame ``1 .. num_frames``: ``(boxes_xyxy [N, 4], scores [N])`` (input of ``run_tracker``)."""
        return detections_from_tracks(self.detections, self.num_frames)

    def frame_cameras(self) -> list[np.ndarray | None]:
        """Per frame ``1 .. num_frames``: the world-to-image transform ``[2, 3]`` (``None`` on every frame of a
        sequence without a camera), the ``camera`` argument of ``Tracker.decisions``."""
        if self.camera is None:
            return [None] * self.num_frames
        return [np.asarray(a, np.float64) for a in self.camera]
