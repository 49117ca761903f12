"""Detections from a detector over a sequence's frames on disk (``data.detections=detector``).

The predictor is the chain's own (``perception=nano | ultralytics``, ``tracking_rl.perception.factory.make_predictor``);
a detection's confidence is eq. (9) of seed nisd, ``C = P(class) P(object)``. Frames are read with OpenCV (BGR
files, given to the predictor as RGB) in batches of ``batch``; the detector's wall time is returned too, for
the evaluation's ``fps_detection``.
"""

from __future__ import annotations

import time
from pathlib import Path

import cv2
import numpy as np
import torch

from tracking_rl.data.tracks import Tracks

IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png", ".bmp")


def frame_files(directory: Path) -> list[Path]:
    """The image files of ``directory`` in name order (frame 1 first)."""
    files = sorted(p for p in Path(directory).iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
    if not files:
        raise FileNotFoundError(f"data: no frames ({', '.join(IMAGE_SUFFIXES)}) in {directory}")
    return files


def read_frame(path: Path) -> np.ndarray:
    """An image file as an RGB ``[H, W, 3]`` uint8 array."""
    img = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if img is None:
        raise ValueError(f"data: cannot read the image {path}")
    return img[:, :, ::-1]


def detect_frames(predictor, files: list[Path], batch: int = 16) -> tuple[Tracks, float]:
    """Run ``predictor`` over ``files`` (frame ``k + 1`` = ``files[k]``): ``(detections, seconds)``, detections
    as MOTChallenge rows (frame, xywh, score = obj_prob * cls_prob, category = label, id -1)."""
    frames, boxes, scores, labels = [], [], [], []
    seconds = 0.0
    for start in range(0, len(files), batch):
        imgs = [read_frame(p) for p in files[start:start + batch]]
        if len({im.shape for im in imgs}) != 1:
            raise ValueError(f"data.detections=detector: frames of different sizes in {files[start].parent}")
        x = torch.from_numpy(np.ascontiguousarray(np.stack(imgs))).permute(0, 3, 1, 2).contiguous()
        t0 = time.perf_counter()
        with torch.inference_mode():
            pred = predictor(x)
        seconds += time.perf_counter() - t0
        valid = pred["valid"].cpu().numpy()
        conf = (pred["obj_prob"] * pred["cls_prob"]).cpu().numpy()
        xyxy = pred["boxes"].to(torch.float64).cpu().numpy()
        lab = pred["labels"].cpu().numpy()
        for k in range(len(imgs)):
            v = valid[k]
            frames.append(np.full(int(v.sum()), start + k + 1, np.int64))
            b = xyxy[k][v]
            boxes.append(np.concatenate([b[:, :2], b[:, 2:] - b[:, :2]], 1))
            scores.append(conf[k][v])
            labels.append(lab[k][v])
    if not frames:
        return Tracks.empty(), seconds
    f = np.concatenate(frames)
    return Tracks(frame=f, id=np.full(len(f), -1), xywh=np.concatenate(boxes).reshape(-1, 4),
                  score=np.concatenate(scores).astype(np.float64), category=np.concatenate(labels)), seconds
