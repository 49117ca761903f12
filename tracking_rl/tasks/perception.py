"""Perception chains chosen by ``perception.backend``: world -> detections (-> masks) -> fused detections.

* ``oracle``: detections from the projected ground truth (no pixels);
* ``classical``: Render -> the OpenCV detector and its classical masks (``ClassicalPredictor``);
* ``nano``: Render -> the shipped (or ``perception.weights``) nano detector with its mask head;
* ``ultralytics``: Render -> the user's own YOLOv8 detect / segment weights (``perception.weights``; the optional
  ``tracking-rl[ultralytics]`` extra).

Every detector on pixels is a predictor (``tracking_rl.perception.factory.make_predictor``) run by
``DetectTransform``; ``perception.segment=false`` drops its masks. Every chain ends with
``FuseTransform(**perception.fuse)`` (``mode``, ``weight``, ``mask_threshold``).
"""
from __future__ import annotations

from omegaconf import DictConfig

from envs.config import ConfigError
from tracking_rl.core.config import section
from tracking_rl.perception.detect import DetectTransform
from tracking_rl.perception.factory import make_predictor, predictor_options as _options
from tracking_rl.transforms.fuse import FuseTransform
from tracking_rl.transforms.oracle_detect import OracleDetectTransform
from tracking_rl.transforms.render import RenderTransform

BACKENDS = ("oracle", "classical", "nano", "ultralytics")


def _render(cfg: DictConfig, base_env) -> RenderTransform:
    return RenderTransform.from_env(base_env, **section(cfg, "render"))


def perception_transforms(cfg: DictConfig, base_env) -> list:
    """The Render/Detect/Fuse stages for ``perception=<backend>`` on ``base_env`` (a ``UAVTrackingEnv``)."""
    cam = base_env.camera
    num_classes = base_env.cfg.targets.num_classes
    backend = cfg.backend
    if backend == "oracle":
        try:
            stages = [OracleDetectTransform(cam.width, cam.height, num_classes=num_classes, **_options(cfg))]
        except TypeError as err:
            raise ValueError(f"perception (oracle): {err}") from err
    elif backend in ("classical", "nano", "ultralytics"):
        stages = [_render(cfg, base_env), DetectTransform(make_predictor(cfg), segment=cfg.segment)]
    else:
        raise ValueError(f"perception.backend: expected one of {BACKENDS}, got {backend!r}")
    try:
        return stages + [FuseTransform(**section(cfg, "fuse"))]
    except TypeError as err:
        raise ConfigError(f"perception.fuse: {err}") from err
