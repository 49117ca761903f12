"""Camera-motion compensation (``task.association.cmc``): warp the Kalman predictions by the frame-to-frame image motion
before association, as BoT-SORT's GMC does to the Kalman mean.

A moving camera (a UAV's) moves every target's image with it: a constant-velocity prediction made in frame
``t - 1``'s image is off by the camera's motion on frame ``t``. With the frame-to-frame transform
``A_t = [M | b]`` (2 x 3, ``x_t = M x_(t-1) + b``) the predicted state is mapped into frame ``t``'s image:

* centre ``c' = M c + b``; centre velocity ``v' = M v`` (a direction in the image rotates and scales with it);
* size ``(w, h)' = s (w, h)`` and size velocity ``(vw, vh)' = s (vw, vh)``, ``s = sqrt(|det M|)`` (the similarity's
  scale; the axis-aligned box keeps its aspect: a roll of a few degrees changes it by a fraction of a percent);
* covariance ``P' = R P R^T``, ``R = blockdiag(M, s I, M, s I)`` (the same linear map on the state).

Modes (:data:`~tracking_rl.core.schema.CMC_MODES`):

* ``none``: no compensation (the tracker as before, bit for bit);
* ``truth``: ``A_t = T_t T_(t-1)^-1`` from the scene's stored world-to-image transforms ``T_t`` (``Sequence.camera``,
  ``SceneBatch.camera``): an oracle upper bound, for the simulator only;
* ``boxes``: ``A_t`` estimated from the frame's boxes (:func:`estimate_from_boxes`): a first association of the
  TRACKED tracks' predicted boxes with the high-score detections (IoU ``>= CMC_MATCH_IOU``), a least-squares
  similarity fit of the predicted centres to the matched detection centres (:func:`fit_similarity`), one trimming
  pass that drops pairs off the fit by more than ``CMC_OUTLIER_SIZE`` box sizes and refits; the identity when fewer
  than ``CMC_MIN_PAIRS`` pairs remain. It sees the camera only through the targets, so it assumes the targets'
  own motion is predicted well by the Kalman filter (what remains is the camera's), and that the camera's
  frame-to-frame shift keeps a predicted box overlapping its detection (a fraction of a box size per frame).

numpy float64 throughout.
"""

from __future__ import annotations

import numpy as np

from tracking_rl.core.schema import CMC_MODES
from tracking_rl.tracking.association import assign, box_iou

#: first association of the ``boxes`` estimate: minimum IoU of a predicted box with a high-score detection
CMC_MATCH_IOU = 0.3
#: fewest matched pairs for a ``boxes`` estimate (a similarity has 4 degrees of freedom: 2 pairs determine it, a
#: third checks it); fewer: the identity (no compensation on this frame)
CMC_MIN_PAIRS = 3
#: trimming pass: a pair whose residual after the first fit exceeds this many box sizes (sqrt(w h) of the
#: detection) is dropped before the refit
CMC_OUTLIER_SIZE = 0.25

IDENTITY = np.eye(2, 3)


def check_mode(cmc: str, key: str = "task.association.cmc") -> str:
    """``cmc`` if it is one of :data:`CMC_MODES`, else a ``ValueError`` naming ``key`` and listing the choices."""
    if cmc not in CMC_MODES:
        raise ValueError(f"{key}: expected one of {' | '.join(CMC_MODES)}, got {cmc!r}")
    return cmc


def check_transform(transform, what: str) -> np.ndarray:
    """``transform`` as a float64 ``[2, 3]`` affine with finite entries and an invertible ``M``; else a
    ``ValueError`` naming ``what``."""
    a = np.array(np.asarray(transform), dtype=np.float64)
    if a.shape != (2, 3) or not np.isfinite(a).all() or abs(np.linalg.det(a[:, :2])) < 1e-12:
        raise ValueError(f"{what}: expected a finite, invertible [2, 3] affine transform, got {a.tolist()}")
    return a


def invert(transform: np.ndarray) -> np.ndarray:
    """The inverse of the affine ``x -> M x + b`` (``[2, 3]``): ``y -> M^-1 (y - b)``."""
    m_inv = np.linalg.inv(transform[:, :2])
    return np.concatenate([m_inv, -(m_inv @ transform[:, 2:])], axis=1)


def compose(outer: np.ndarray, inner: np.ndarray) -> np.ndarray:
    """``outer o inner`` (apply ``inner`` first), both ``[2, 3]``."""
    return np.concatenate([outer[:, :2] @ inner[:, :2], outer[:, :2] @ inner[:, 2:] + outer[:, 2:]], axis=1)


def frame_motion(previous: np.ndarray, current: np.ndarray) -> np.ndarray:
    """The frame-to-frame image motion ``A_t = T_t T_(t-1)^-1`` from the world-to-image transforms of two frames."""
    return compose(current, invert(previous))


def apply(transform: np.ndarray, points: np.ndarray) -> np.ndarray:
    """``M x + b`` of ``points [N, 2]``."""
    return points @ transform[:, :2].T + transform[:, 2]


def fit_similarity(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """The least-squares similarity ``x -> s R(theta) x + b`` (``[2, 3]``) taking ``src [N, 2]`` to ``dst [N, 2]``
    (Umeyama 1991; ``N >= 2`` distinct points): with the centroids ``mu_s``, ``mu_d`` and the centred points
    ``x_i``, ``y_i``, ``a = sum x_i . y_i``, ``c = sum x_i x y_i`` (the 2-d cross product), ``theta = atan2(c, a)``,
    ``s = sqrt(a^2 + c^2) / sum |x_i|^2``, ``b = mu_d - s R mu_s``; it minimises ``sum |s R src_i + b - dst_i|^2``."""
    mu_s, mu_d = src.mean(0), dst.mean(0)
    x, y = src - mu_s, dst - mu_d
    a = float((x * y).sum())
    c = float((x[:, 0] * y[:, 1] - x[:, 1] * y[:, 0]).sum())
    var = float((x * x).sum())
    if var <= 0:
        return np.concatenate([np.eye(2), (mu_d - mu_s)[:, None]], axis=1)  # one point: a translation
    m = np.array([[a, -c], [c, a]]) / var                                        # s R(theta)
    return np.concatenate([m, (mu_d - m @ mu_s)[:, None]], axis=1)


def estimate_from_boxes(pred_boxes: np.ndarray, det_boxes: np.ndarray) -> np.ndarray:
    """``cmc=boxes``'s frame-to-frame transform ``[2, 3]``: from the predicted xyxy boxes ``[T, 4]`` of the tracks
    that take part (the tracker passes its TRACKED ones) to the detections ``[N, 4]`` (its high-score ones).

    (1) optimal assignment on ``1 - IoU`` with IoU ``>= CMC_MATCH_IOU``; (2) :func:`fit_similarity` of the
    matched predicted centres to the detection centres; (3) pairs whose residual exceeds ``CMC_OUTLIER_SIZE``
    times the detection's size ``sqrt(w h)`` are dropped and the rest refitted. The identity when fewer than
    ``CMC_MIN_PAIRS`` pairs are matched or kept."""
    if pred_boxes.shape[0] < CMC_MIN_PAIRS or det_boxes.shape[0] < CMC_MIN_PAIRS:
        return IDENTITY.copy()
    iou = box_iou(pred_boxes, det_boxes)
    rows, cols = assign(iou >= CMC_MATCH_IOU, 1.0 - iou)
    if rows.size < CMC_MIN_PAIRS:
        return IDENTITY.copy()
    src = (pred_boxes[rows, :2] + pred_boxes[rows, 2:]) / 2
    dst = (det_boxes[cols, :2] + det_boxes[cols, 2:]) / 2
    fit = fit_similarity(src, dst)
    wh = det_boxes[cols, 2:] - det_boxes[cols, :2]
    keep = np.linalg.norm(apply(fit, src) - dst, axis=1) <= CMC_OUTLIER_SIZE * np.sqrt(np.abs(wh[:, 0] * wh[:, 1]))
    if keep.sum() < CMC_MIN_PAIRS:
        return IDENTITY.copy()
    return fit if keep.all() else fit_similarity(src[keep], dst[keep])


def warp_state(mean: np.ndarray, cov: np.ndarray, transform: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The Kalman states ``mean [T, 8]`` (``cx, cy, w, h, vcx, vcy, vw, vh``), ``cov [T, 8, 8]`` mapped by the
    frame-to-frame ``transform`` (``[2, 3]``) into the new frame's image (new arrays; see the module docstring:
    ``x' = R x + [b, 0, 0, 0]``, ``P' = R P R^T``, ``R = blockdiag(M, s I, M, s I)``)."""
    m = transform[:, :2]
    s = float(np.sqrt(abs(np.linalg.det(m))))
    r = np.zeros((8, 8))
    r[0:2, 0:2] = r[4:6, 4:6] = m
    r[2:4, 2:4] = r[6:8, 6:8] = s * np.eye(2)
    mean = mean @ r.T
    mean[:, :2] += transform[:, 2]
    return mean, r @ cov @ r.T
