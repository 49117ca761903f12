"""``make_predictor``: the predictor a ``perception`` config names (``classical``, ``nano`` or ``ultralytics``)."""
from __future__ import annotations

from omegaconf import DictConfig, OmegaConf

from envs.config import ConfigError
from tracking_rl.perception.classical_predictor import ClassicalPredictor
from tracking_rl.perception.nano_predictor import NanoPredictor
from tracking_rl.perception.ultralytics_adapter import UltralyticsPredictor

#: the ``perception`` keys that configure the chain around the predictor, not the predictor itself
CHAIN_KEYS = ("backend", "segment", "render", "fuse")


def predictor_options(cfg: DictConfig, drop=CHAIN_KEYS) -> dict:
    """The backend's own keys of ``cfg`` (a ``perception`` node) as keyword arguments (lists as tuples)."""
    opts = OmegaConf.to_container(cfg, resolve=True)
    return {k: (tuple(v) if isinstance(v, list) else v) for k, v in opts.items() if k not in drop}


def make_predictor(cfg: DictConfig):
    """The predictor of ``perception=classical|nano|ultralytics`` (``tracking_rl.perception.predictor``)."""
    opts = predictor_options(cfg)
    segment = bool(cfg.segment)
    try:
        if cfg.backend == "classical":
            return ClassicalPredictor(segment=segment, **opts)
        weights = opts.pop("weights", None)
        if cfg.backend == "nano":
            return NanoPredictor.load(weights, segment=segment, **opts)
        if weights is None:
            raise ConfigError("perception.weights: perception=ultralytics needs the path of your own YOLOv8 .pt "
                              "weights (nothing is downloaded), e.g. perception.weights=/path/yolov8n-seg.pt")
        return UltralyticsPredictor(weights, segment=segment, **opts)
    except TypeError as err:
        raise ConfigError(f"perception ({cfg.backend}): {err}") from err
