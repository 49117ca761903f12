"""``python -m tracking_rl.mot_evaluate``: run MOT trackers over held-out sequences and score them.

    python -m tracking_rl.mot_evaluate                                     # ByteTrack rules on 20 table4 sequences
    python -m tracking_rl.mot_evaluate tracker=[rl,bytetrack,supervision] checkpoint=PATH/final.pt
    python -m tracking_rl.mot_evaluate tracker=bytetrack data=visdrone data.root=PATH data.detections=DETS

Every tracker sees identical detections. For each tracker the run directory gets ``<tracker>/<seq>.txt``
(MOTChallenge results, 1-based frames) and, in ``eval.json``, TrackEval's HOTA, DetA, AssA, MOTA, MOTP,
IDF1, IDSW, Frag ... combined over the sequences and per sequence, the decision rewards and accuracy, and the
frames per second of each stage (``fps_association``, ``fps_agent``, ``fps_tracker``; ``fps_detection`` when a
detector runs). With one tracker the keys are plain (``HOTA``); with several they are ``<tracker>/HOTA``,
and ``report.md`` tabulates them. With ``eval.video=N`` each tracker's first N sequences also become annotated
videos, ``videos/<tracker>/episode_<k>.webm`` (``video.*``; ``tracking_rl.mot.videos``; eval.json is the same
with and without them). ``motmetrics=true`` (default) adds py-motmetrics' overall MOTA, MOTP
(a distance), IDF1 and IDSW as ``motmetrics/<name>``, an independent check of the TrackEval numbers. Simulated sequences are also written as MOTChallenge folders under
``sequences/`` (``seqinfo.ini``, ``gt/gt.txt``, ``det/det.txt``), so other tools can score the same data.
With ``tracker=rl`` the agent and its task settings come from ``checkpoint``; overrides on the command line
(``task.fusion.alpha=0.5``) replace those parts.
"""

from __future__ import annotations

import logging
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, ListConfig

import tracking_rl.core.schema  # noqa: F401  (registers the config schema)
from tracking_rl.core import atomic
from tracking_rl.core.config import ConfigError, run_dir
from tracking_rl.core.errors import user_errors
from tracking_rl.core.rundir import open_run
from tracking_rl.data.mot import (
    SeqInfo,
    write_mot_det,
    write_mot_gt,
    write_mot_results,
    write_seqinfo,
)
from tracking_rl.experiment import checkpoint as ckpt
from tracking_rl.experiment.policies import (
    EVAL_ONLY,
    EVAL_OUTPUTS,
    load_agent,
    merged_config,
)
from tracking_rl.experiment.validate import validate
from tracking_rl.experiment.videos import video_dir
from tracking_rl.mot.evaluation import TRACKERS, run_tracker_on, score
from tracking_rl.mot.metrics import motmetrics_overall
from tracking_rl.mot.sources import data_config, eval_sequences
from tracking_rl.mot.videos import check_video_count, write_mot_videos
from tracking_rl.tasks import task_class
from tracking_rl.tasks.mot import MOTTask

log = logging.getLogger("tracking_rl.mot_evaluate")
HEADLINE = ("HOTA", "DetA", "AssA", "MOTA", "MOTP", "IDF1", "IDSW", "Frag", "FP", "FN", "decision_accuracy",
            "fps_tracker")


def tracker_names(value) -> list[str]:
    names = list(value) if isinstance(value, (list, tuple, ListConfig)) else [str(value)]
    bad = [n for n in names if n not in TRACKERS]
    if bad or not names:
        raise ConfigError(f"tracker: expected one or more of {TRACKERS}, got {names!r}")
    return names


def write_sequences(sequences, out: Path) -> None:
    for seq in sequences:
        d = out / seq.name
        (d / "gt").mkdir(parents=True, exist_ok=True)
        (d / "det").mkdir(exist_ok=True)
        write_seqinfo(d / "seqinfo.ini", SeqInfo(name=seq.name, frame_rate=30.0, seq_length=seq.num_frames,
                                                 im_width=seq.width, im_height=seq.height))
        write_mot_gt(d / "gt" / "gt.txt", seq.gt)
        write_mot_det(d / "det" / "det.txt", seq.detections)


def report_table(results: dict[str, dict]) -> str:
    keys = [k for k in HEADLINE if any(k in r for r in results.values())]
    lines = ["| tracker | " + " | ".join(keys) + " |", "|---" * (len(keys) + 1) + "|"]
    counts = {"IDSW", "Frag", "FP", "FN", "fps_tracker"}
    for name, r in results.items():
        cells = ["" if k not in r else f"{r[k]:.0f}" if k in counts else f"{r[k]:.3f}" for k in keys]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def evaluate(cfg: DictConfig, out: Path, overrides: list[str] | None = None) -> dict:
    names = tracker_names(cfg.tracker)
    actor, rl_cfg = None, cfg
    if "rl" in names:
        if not cfg.get("checkpoint"):
            raise ConfigError("checkpoint: tracker=rl needs a trained agent (checkpoint=outputs/.../checkpoints/final.pt)")

        payload = ckpt.load(cfg.checkpoint)
        keep = [o for o in (overrides or []) if not o.startswith((*EVAL_ONLY, "tracker"))]
        rl_cfg = merged_config(payload["config"], cfg, keep, cfg.checkpoint)
        if not issubclass(task_class(rl_cfg), MOTTask):
            raise ConfigError(f"checkpoint: {cfg.checkpoint} was trained on task={rl_cfg.task.name}, not mot")
        agent, rl_cfg = load_agent(cfg.checkpoint, rl_cfg, payload)
        actor = agent.actor
    sequences = eval_sequences(cfg, int(cfg.eval.episodes), int(cfg.eval.seed))
    videos = check_video_count(cfg.eval.video, len(sequences))
    if data_config(cfg) is None:
        write_sequences(sequences, out / "sequences")
    results = {}
    for name in names:
        preds, stats = run_tracker_on(rl_cfg if name == "rl" else cfg, name, sequences, actor)

        (out / name).mkdir(parents=True, exist_ok=True)
        for seq_name, tracks in preds.items():
            write_mot_results(out / name / f"{seq_name}.txt", tracks)
        results[name] = score(sequences, preds, stats)
        if cfg.motmetrics:
            results[name].update(motmetrics_overall(sequences, preds))
        log.info("%s: %s", name, {k: results[name].get(k) for k in HEADLINE})
        if videos:
            paths = write_mot_videos(rl_cfg if name == "rl" else cfg, name, sequences[:videos],
                                     video_dir(out / "videos" / name), actor=actor, preds=preds, video=cfg.video)
            log.info("%s videos: %s", name, ", ".join(str(p) for p in paths))
    flat = results[names[0]] if len(names) == 1 else {f"{n}/{k}": v for n, r in results.items() for k, v in r.items()}
    atomic.write_json(out / "eval.json", flat)
    atomic.write_text(out / "report.md", f"# MOT evaluation: {len(sequences)} sequences\n\n" + report_table(results))
    return flat


@hydra.main(config_path="../conf", config_name="mot_evaluate", version_base="1.3")
def main(cfg: DictConfig) -> float:
    with user_errors():
        validate(cfg)
    with user_errors(), open_run(run_dir(), cfg, outputs=EVAL_OUTPUTS, resume=False, overwrite=bool(cfg.overwrite),
                                 resumable=False) as out:
        flat = evaluate(cfg, out, list(HydraConfig.get().overrides.task))
    key = cfg.objective if cfg.objective in flat else next((k for k in flat if k.endswith(f"/{cfg.objective}")), None)
    return float(flat[key]) if key else float("nan")


if __name__ == "__main__":
    main()
