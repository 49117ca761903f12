"""Perception chains chosen by ``perception.backend``: world -> detections (-> masks) -> fused detections."""
from __future__ import annotations

from omegaconf import DictConfig, OmegaConf

from tracking_rl.transforms.fuse import FuseTransform
from tracking_rl.transforms.oracle_detect import OracleDetectTransform

BACKENDS = ("oracle", "classical")


def _options(cfg: DictConfig, drop=("backend", "segment", "render")) -> dict:
    opts = OmegaConf.to_container(cfg, resolve=True)
    return {k: (tuple(v) if isinstance(v, list) else v) for k, v in opts.items() if k not in drop}


def perception_transforms(cfg: DictConfig, base_env) -> list:
    """The Render/Detect/Segment/Fuse stages for ``perception=<backend>`` on ``base_env`` (a ``UAVTrackingEnv``)."""
    cam = base_env.camera
    num_classes = base_env.cfg.targets.num_classes
    backend = cfg.backend
    if backend == "oracle":
        try:
            stages = [OracleDetectTransform(cam.width, cam.height, num_classes=num_classes, **_options(cfg))]
        except TypeError as err:
            raise ValueError(f"perception (oracle): {err}") from err
    elif backend == "classical":
        from tracking_rl.transforms.classical_detect import ClassicalDetectTransform
        from tracking_rl.transforms.render import RenderTransform

        render = OmegaConf.to_container(cfg.get("render", {}), resolve=True)
        stages = [
            RenderTransform(cam, base_env.world.R, base_env.world.K, **render),
            ClassicalDetectTransform(**_options(cfg)),
        ]
        if cfg.get("segment", True):
            from tracking_rl.transforms.segment import SegmentTransform

            stages.append(SegmentTransform())
    else:
        raise ValueError(f"perception.backend: expected one of {BACKENDS}, got {backend!r}")
    return stages + [FuseTransform()]
