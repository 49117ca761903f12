"""Where the MOT task's sequences come from: the simulator (``scene.mot`` + ``task.detector``, with the miss bursts
of ``scene.mot.burst``) or a data set.

* training: :func:`train_stream` gives ``next_sequence(i)`` for the decision environment, an endless stream;
* validation / test: :func:`eval_sequences` gives a fixed list.

Simulated sequence ``i`` is the scene of seed ``i`` (``envs.mot_scene.simulate``) with the detector noise of
seed ``i``, so a sequence is a function of its index alone. Index ranges: training ``TRAIN_OFFSET + seed *
TRAIN_STRIDE + k``, validation from ``eval.val_seed``, test from ``eval.seed`` (disjoint by construction for
seeds below 100). A data set plays its ``train_split`` in a seeded random order, epoch after epoch, and is
evaluated on its ``eval_split``.

A simulated sequence carries the scene's camera (``Sequence.camera``, the per-frame world-to-image transforms of
``scene.mot.ego``), which the trackers read with ``task.association.cmc=truth``; a data set's sequences carry none,
and :func:`check_camera` stops that combination at start-up.
"""

from __future__ import annotations

import numpy as np
from omegaconf import DictConfig, OmegaConf

from envs.config import ConfigError
from envs.mot_scene import simulate
from tracking_rl.data.sequence import Sequence
from tracking_rl.mot.datasets import load_split
from tracking_rl.mot.detections import detect
from tracking_rl.perception.factory import make_predictor

TRAIN_OFFSET = 1_000_000
TRAIN_STRIDE = 100_000


def data_config(cfg: DictConfig):
    """``cfg.data`` when a data set is selected (``data=<format>``), else ``None`` (the simulator)."""
    return OmegaConf.select(cfg, "data", default=None)


def scene_config(cfg: DictConfig) -> dict:
    node = OmegaConf.select(cfg, "scene.mot", default=None)
    if node is None:
        name = OmegaConf.select(cfg, "scene.name", default=None) or "the selected scene"
        raise ConfigError(f"scene: task=mot needs a scene with a 'mot' section (scene=table4 | mot_crowd | "
                          f"uav_mot), {name} has none")
    return OmegaConf.to_container(node, resolve=True)


def check_camera(cfg: DictConfig) -> None:
    """A one-line ``ConfigError`` when ``task.association.cmc=truth`` meets a data set (no stored camera)."""
    cmc = OmegaConf.select(cfg, "task.association.cmc")
    if cmc == "truth" and data_config(cfg) is not None:
        raise ConfigError(f"task.association.cmc: truth reads the simulator's stored camera (an oracle), and "
                          f"data={data_config(cfg).get('format')} sequences carry none: use cmc=boxes or cmc=none")


def detector_config(cfg: DictConfig) -> dict:
    return OmegaConf.to_container(cfg.task.detector, resolve=True)


def simulated(cfg: DictConfig, index: int, name: str | None = None) -> Sequence:
    """Simulated sequence number ``index`` (scene and detection noise seeded by ``index``; the detector's miss
    bursts are the scene's, ``scene.mot.burst``), with the scene's camera (``Sequence.camera``)."""
    scene = scene_config(cfg)
    seq = simulate(scene, 1, seed=int(index))[0]
    seq = detect([seq], detector_config(cfg), seed=int(index), burst=scene["burst"])[0]  # keeps seq.camera
    seq.name = name or f"sim{index:07d}"
    return seq


def frame_predictor(cfg: DictConfig):
    """The chain's detector when ``data.detections=detector`` (else ``None``)."""
    data = data_config(cfg)
    if data is None or data.get("detections") != "detector":
        return None
    if cfg.perception.backend not in ("nano", "ultralytics"):
        raise ConfigError(f"data.detections=detector: needs perception=nano | ultralytics, got "
                          f"perception.backend={cfg.perception.backend}")
    return make_predictor(cfg.perception)


def train_stream(cfg: DictConfig, seed: int):
    """``next_sequence(i)`` for the training environment (``i`` counts from 0)."""
    check_camera(cfg)
    data = data_config(cfg)
    if data is None:
        base = TRAIN_OFFSET + int(seed) * TRAIN_STRIDE
        scene_config(cfg)  # fail now, not at the first reset
        return lambda i: simulated(cfg, base + i)
    rng = np.random.default_rng(int(seed))
    orders: list[np.ndarray] = []
    sequences: list[Sequence] = []  # read at the first reset, not when an agent is merely rebuilt from its specs

    def next_sequence(i: int) -> Sequence:
        if not sequences:
            sequences.extend(load_split(data, "train", frame_predictor(cfg)))
        epoch, k = divmod(int(i), len(sequences))
        while len(orders) <= epoch:
            orders.append(rng.permutation(len(sequences)))
        return sequences[int(orders[epoch][k])]

    return next_sequence


def eval_sequences(cfg: DictConfig, count: int, seed: int) -> list[Sequence]:
    """``count`` simulated sequences from index ``seed`` on, or the data set's ``eval_split`` (all of it)."""
    check_camera(cfg)
    data = data_config(cfg)
    if data is None:
        return [simulated(cfg, int(seed) + k) for k in range(int(count))]
    return load_split(data, "eval", frame_predictor(cfg))
