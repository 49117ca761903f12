"""Sequences from a data set on disk (``data=mot17|visdrone|uavdt data.root=PATH``) as :class:`Sequence` objects.

Layouts (the data sets' own; ``<split>`` is ``data.train_split`` or ``data.eval_split``):

* ``mot``: ``<root>/<split>/<SEQ>/seqinfo.ini``, ``gt/gt.txt``, ``det/det.txt`` (MOTChallenge; class 1
  evaluated, the consider flag kept);
* ``visdrone``: ``<root>/<split>/annotations/<seq>.txt`` and ``<root>/<split>/sequences/<seq>/0000001.jpg ...``
  (VisDrone2019-MOT; categories 0 and 11 become ignored regions, the five scored categories are kept);
* ``uavdt``: ``<root>/<split>/<seq>_gt_whole.txt`` and ``<seq>_gt_ignore.txt`` (UAVDT, cars only),
  frames in ``<root>/<split>/<seq>/img000001.jpg ...``.

Detections (``data.detections``): ``det`` = the sequence's own ``det/det.txt`` (MOTChallenge only), a
directory holding ``<seq>.txt`` per sequence in the MOTChallenge detection layout (e.g. a detector's output,
as UAVDT and VisDrone ship none usable here), or ``detector``: the chain's detector (``perception=nano |
ultralytics``) run over the sequence's frames (:mod:`~tracking_rl.mot.frame_detector`). The image size comes from ``seqinfo.ini`` or the first frame,
or ``data.image_size: [W, H]`` when the frames are not on disk.

What is checked (each a clear error naming the file, and the line for a row):

* ``mot``: every folder of the split is a sequence (has ``seqinfo.ini``); a stray folder is an error naming
  it, unless ``data.sequences`` lists the sequences to read (plain files in the split are not looked at). A
  ``gt`` or ``det`` row, or a ``<seq>.txt`` detection row, past ``seqLength`` is an error with file:line
  (frames < 1 always are); with ``detections=detector`` the ``imDir`` folder must hold ``seqLength`` images;
* every loaded sequence (training and evaluation alike: the reward and the metrics both need it) has a
  non-empty ground-truth file;
* detection files: a confidence in ``[0, 1]`` on every row (:func:`tracking_rl.data.mot.read_mot_det`); raw
  detector scores (MOT17's DPM detections) must be rescaled first, or those sequences left out with
  ``data.sequences``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from envs.config import ConfigError
from tracking_rl.data import mot as motfmt
from tracking_rl.data import uavdt as uavdtfmt
from tracking_rl.data import visdrone as visfmt
from tracking_rl.data.errors import DataFormatError
from tracking_rl.data.tracks import Tracks
from tracking_rl.data.sequence import Sequence
from tracking_rl.mot.frame_detector import detect_frames, frame_files, read_frame

FORMATS = ("mot", "visdrone", "uavdt")


def _image_size(data, frame_dir: Path, name: str) -> tuple[int, int]:
    if data.get("image_size"):
        w, h = data.image_size
        return int(w), int(h)
    if not frame_dir.is_dir():
        raise FileNotFoundError(f"data: no frames in {frame_dir} to read the image size of sequence {name!r}; "
                                "set data.image_size=[W,H]")
    img = read_frame(frame_files(frame_dir)[0])
    return int(img.shape[1]), int(img.shape[0])


def _frames(frame_dir: Path) -> Path | None:
    """``frame_dir`` if it is a folder (the sequence's frame images, for the videos), else ``None``."""
    return frame_dir if frame_dir.is_dir() else None


def _detections(data, name: str, own: Tracks | None, root: Path, frame_dir: Path | None = None,
                predictor=None, info: motfmt.SeqInfo | None = None,
                info_path: Path | None = None) -> tuple[Tracks, float]:
    """The sequence's detections and the detector's seconds (0 unless the detector ran here); ``info``: the
    sequence's ``seqinfo.ini`` (read from ``info_path``), whose ``seqLength`` bounds the frames."""
    src = data.detections
    if src == "detector":
        if predictor is None:
            raise ConfigError("data.detections=detector: needs a learned perception backend (perception=nano | "
                              "ultralytics)")
        files = frame_files(frame_dir)
        if info is not None and len(files) != info.seq_length:
            raise DataFormatError(info_path, None, f"seqLength is {info.seq_length} but {frame_dir} holds "
                                                   f"{len(files)} frames; expected one image per frame")
        return detect_frames(predictor, files)
    if src == "det":
        if own is None:
            raise FileNotFoundError(f"data.detections=det: sequence {name!r} has no det/det.txt under {root}; "
                                    "set data.detections to a directory of <seq>.txt detection files")
        return own, 0.0
    path = Path(str(src)) / f"{name}.txt"
    if not path.is_file():
        raise FileNotFoundError(f"data.detections: expected the detection file {path} for sequence {name!r}")
    if info is None:
        return motfmt.read_mot_det(path), 0.0
    return motfmt.read_mot_det(path, num_frames=info.seq_length, num_frames_source=f"seqLength of {info_path}"), 0.0


def _require_gt(gt: Tracks, path: Path) -> None:
    if not len(gt):
        raise DataFormatError(path, None, "the ground-truth file has no rows; expected the sequence's annotations "
                                          "(the reward and the metrics need them: an empty file would score HOTA 0)")


def _num_frames(*tables: Tracks | None, frames: int = 0) -> int:
    last = [int(t.frame.max()) for t in tables if t is not None and len(t)]
    return max([frames, *last]) if last or frames else 0


def _wanted(data, names: list[str], where: Path) -> list[str]:
    pick = data.get("sequences")
    if not pick:
        return names
    missing = sorted(set(pick) - set(names))
    if missing:
        raise FileNotFoundError(f"data.sequences: {missing} not found under {where} (found {names})")
    return [n for n in names if n in set(pick)]


def _mot_names(data, split_dir: Path) -> list[str]:
    """The sequence folders of a MOTChallenge split: every folder, each with a ``seqinfo.ini``; with
    ``data.sequences`` set, the folders it lists (each must be a sequence), other folders aside."""
    folders = sorted(p.name for p in split_dir.iterdir() if p.is_dir())
    names = _wanted(data, folders, split_dir)
    strays = [n for n in names if not (split_dir / n / "seqinfo.ini").is_file()]
    if strays:
        picked = "listed in data.sequences" if data.get("sequences") else "in the split"
        raise FileNotFoundError(
            f"data: {split_dir / strays[0]} is not a MOTChallenge sequence (no seqinfo.ini), but every folder "
            f"{picked} must be one ({len(strays)} without: {strays}); move the stray folder out of {split_dir}, "
            f"add its seqinfo.ini, or list the sequences to read with data.sequences=[...]")
    return names


def load_mot(data, split_dir: Path, predictor=None) -> list[Sequence]:
    out = []
    for name in _mot_names(data, split_dir):
        seq = motfmt.read_mot_sequence(split_dir / name)
        gt_path = split_dir / name / "gt" / "gt.txt"
        if seq.gt is None:
            raise FileNotFoundError(f"data: {gt_path} is needed (ground truth of the reward and the metrics)")
        _require_gt(seq.gt, gt_path)
        det, secs = _detections(data, name, seq.det, split_dir / name, split_dir / name / seq.info.im_dir, predictor,
                                info=seq.info, info_path=split_dir / name / "seqinfo.ini")
        n = int(seq.info.seq_length)  # every gt / det row lies in 1 .. seqLength (checked when read)
        out.append(Sequence(name, int(seq.info.im_width), int(seq.info.im_height), n, seq.gt, det,
                            classes=tuple(data.get("classes") or (1,)), detect_seconds=secs,
                            frame_dir=_frames(split_dir / name / seq.info.im_dir),
                            frame_rate=float(seq.info.frame_rate)))
    return out


def load_visdrone(data, split_dir: Path, predictor=None) -> list[Sequence]:
    ann = split_dir / "annotations"
    if not ann.is_dir():
        raise FileNotFoundError(f"data: expected VisDrone annotations in {ann}")
    names = sorted(p.stem for p in ann.glob("*.txt"))
    out = []
    for name in _wanted(data, names, ann):
        gt_all = visfmt.read_visdrone(ann / f"{name}.txt")
        _require_gt(gt_all, ann / f"{name}.txt")
        regions = gt_all.select(np.isin(gt_all.category, list(visfmt.IGNORE_REGION_CATEGORIES)))
        gt = gt_all.objects()
        det, secs = _detections(data, name, None, split_dir, split_dir / "sequences" / name, predictor)
        w, h = _image_size(data, split_dir / "sequences" / name, name)
        out.append(Sequence(name, w, h, _num_frames(gt_all, det), gt, det, ignore=regions,
                            classes=tuple(data.get("classes") or sorted(visfmt.EVAL_CATEGORIES)), detect_seconds=secs,
                            frame_dir=_frames(split_dir / "sequences" / name)))
    return out


def load_uavdt(data, split_dir: Path, predictor=None) -> list[Sequence]:
    names = sorted(p.name[:-len(uavdtfmt.GT_SUFFIX)] for p in split_dir.glob(f"*{uavdtfmt.GT_SUFFIX}"))
    out = []
    for name in _wanted(data, names, split_dir):
        raw = uavdtfmt.read_uavdt_sequence(split_dir, name)
        _require_gt(raw.gt, split_dir / f"{name}{uavdtfmt.GT_SUFFIX}")
        gt = uavdtfmt.cars_only(raw.gt)
        det, secs = _detections(data, name, None, split_dir, split_dir / name, predictor)
        w, h = _image_size(data, split_dir / name, name)
        out.append(Sequence(name, w, h, _num_frames(gt, det), gt, det, ignore=raw.ignore,
                            classes=(uavdtfmt.CAR,), detect_seconds=secs, frame_dir=_frames(split_dir / name)))
    return out


def load_split(data, split: str, predictor=None) -> list[Sequence]:
    """The sequences of ``data.<split>_split`` (``split`` = ``train`` or ``eval``) under ``data.root``
    (``predictor``: the detector for ``data.detections=detector``)."""
    fmt = data.get("format")
    if fmt not in FORMATS:
        raise ConfigError(f"data.format: expected one of {FORMATS}, got {fmt!r}")
    if not data.get("root"):
        raise ConfigError("data.root: expected the data set's directory (data.root=PATH)")
    key = f"{split}_split"
    split_dir = Path(str(data.root)) / str(data.get(key))
    if not split_dir.is_dir():
        raise FileNotFoundError(f"data.{key}: {split_dir} is not a directory")
    loader = {"mot": load_mot, "visdrone": load_visdrone, "uavdt": load_uavdt}[fmt]
    sequences = loader(data, split_dir, predictor)
    if not sequences:
        raise FileNotFoundError(f"data.{key}: no {fmt} sequences found in {split_dir}")
    return sequences
