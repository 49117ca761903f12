"""task=mot end to end: the decision environment, training with every DQN-family algorithm and buffer, the
evaluation app, simulated sequences written and read back as MOTChallenge folders, and a data set on disk."""

import json

import cv2
import numpy as np
import pytest
import torch
from torchrl.envs.utils import check_env_specs

from envs.config import ConfigError
from tracking_rl.data import DataFormatError
from tracking_rl.data.mot import SeqInfo, read_mot_results, write_mot_det, write_mot_gt, write_seqinfo
from tracking_rl.data.tracks import Tracks
from tracking_rl.data.visdrone import write_visdrone
from tracking_rl.experiment.training import train
from tracking_rl.mot.datasets import load_split
from tracking_rl.mot.evaluation import (
    association_config,
    reward_config,
    run_tracker_on,
    score,
)
from tracking_rl.mot.play import play_sequence
from tracking_rl.mot.rewards import RewardBook, label_detections
from tracking_rl.mot.sources import TRAIN_OFFSET, eval_sequences, frame_predictor, simulated
from tracking_rl.mot_curves import plot
from tracking_rl.mot_evaluate import evaluate, tracker_names, write_sequences
from tracking_rl.perception.dataset import render_dataset
from tracking_rl.tasks import make_env
from tracking_rl.tracking.policy import ConstantPolicy
from tracking_rl.tracking.tracker import Tracker

MOT = ["experiment=mot_dddqn", "scene.mot.frames=12", "env.num_envs=2", "collector.total_frames=256",
       "collector.frames_per_batch=64", "collector.init_random_frames=64", "collector.learning_starts=64",
       "optim.updates_per_batch=2", "optim.batch_size=32", "eval.episodes=2", "eval.train_episodes=1",
       "eval.every_frames=128", "checkpointing.every_frames=128", "log.every_batches=1", "progress=false"]


def test_decision_env_specs_and_rewards_match_the_evaluation_path(compose):
    cfg = compose(*MOT)
    env = make_env(cfg, num_envs=2, seed=0)
    check_env_specs(env)
    # one env copy, always action 0 (UPDATE / COAST / START), over its first whole sequence ...
    env = make_env(cfg, num_envs=1, seed=0)
    td = env.reset()
    seq_index = int(td["mot", "sequence"])
    rewards, steps = [], 0
    while True:
        td["action"] = torch.zeros(1, dtype=torch.int64)
        td = env.step(td)
        rewards.append(float(td["next", "reward"]))
        steps += 1
        if bool(td["next", "done"]):
            break
        td = td["next"]
    # ... equals play_sequence of the same tracker with a constant policy and the same reward book
    assert seq_index == 0
    seq = simulated(cfg, TRAIN_OFFSET + seq_index)
    tracker = Tracker(seq.width, seq.height, ConstantPolicy(), config=association_config(cfg.task))
    _, stats = play_sequence(tracker, seq, RewardBook(seq.gt, seq.num_frames, reward_config(cfg.task)))
    assert steps == stats.decisions > 0
    assert sum(rewards) == pytest.approx(stats.reward)
    assert set(rewards) <= {1.0, -1.0, -2.0, -0.5}


@pytest.mark.parametrize("action,message", [
    ([0, -1], "[-1] in environments [1]"),
    ([2, 1], "[2] in environments [0]"),
    ([0.0, 0.7], "[0.7] in environments [1]"),                # used to pass, truncated to 0 (keep)
    ([float("nan"), 1.0], "[nan] in environments [0]"),       # used to pass: NaN fails both comparisons
], ids=["negative", "too-large", "fractional", "nan"])
def test_decision_env_rejects_a_bad_action(compose, action, message):
    env = make_env(compose(*MOT), num_envs=2, seed=0)
    td = env.reset().set("action", torch.tensor(action))
    with pytest.raises(ValueError) as e:
        env.step(td)
    assert str(e.value) == ("MOTDecisionEnv: action: expected integer indices in [0, 2) (0 keeps, 1 discards), got "
                            + message)


@pytest.mark.parametrize("overrides", ["algo=dqn", "algo=ddqn", "algo=dddqn buffer=prioritized"])
def test_every_dqn_family_algorithm_trains_on_mot(compose, tmp_path, overrides):
    cfg = compose(*MOT, *overrides.split())
    results = train(cfg, tmp_path)
    saved = json.loads((tmp_path / "eval.json").read_text())
    assert saved == results
    for key in ("HOTA", "DetA", "AssA", "MOTA", "IDF1", "decision_accuracy"):
        assert 0.0 <= saved[key] <= 1.0 or key == "MOTA"
    assert saved["episodes"] == 2 and saved["train_frames"] == 256
    assert saved["decisions"] > 0 and saved["fps_tracker"] > 0
    assert (tmp_path / "checkpoints" / "final.pt").is_file()


def test_mot_evaluate_app_writes_results_and_reloads_the_agent(compose, tmp_path):
    run = tmp_path / "run"
    results = train(compose(*MOT), run)
    cfg = compose(*MOT, "+tracker=[rl,bytetrack,sort,supervision,ocsort,botsort]", "+motmetrics=true",
                  f"+checkpoint={run / 'checkpoints' / 'final.pt'}")
    out = tmp_path / "eval"
    flat = evaluate(cfg, out, overrides=[])
    # the reloaded agent scores what the training run's own final evaluation scored, on the same sequences
    assert flat["rl/HOTA"] == pytest.approx(results["HOTA"]) and flat["rl/IDF1"] == pytest.approx(results["IDF1"])
    for name in ("rl", "bytetrack", "sort", "supervision", "ocsort", "botsort"):
        assert 0.0 <= flat[f"{name}/HOTA"] <= 1.0
        # py-motmetrics, fed the same matches, agrees with TrackEval's CLEAR and Identity numbers
        for key in ("MOTA", "IDF1", "IDSW"):
            assert flat[f"{name}/motmetrics/{key}"] == pytest.approx(flat[f"{name}/{key}"], abs=1e-9)
        assert flat[f"{name}/motmetrics/MOTP"] == pytest.approx(1.0 - flat[f"{name}/MOTP"], abs=1e-9)
        files = sorted((out / name).glob("*.txt"))
        assert len(files) == 2
        tracks = read_mot_results(files[0])
        assert tracks.frame.min() >= 1 and (tracks.id >= 1).all()
    assert "| bytetrack |" in (out / "report.md").read_text()
    assert json.loads((out / "eval.json").read_text()) == flat


def test_simulated_sequences_round_trip_through_motchallenge_folders(compose, tmp_path):
    cfg = compose(*MOT)
    seqs = eval_sequences(cfg, 2, 100_000)
    write_sequences(seqs, tmp_path / "train")
    write_sequences(seqs, tmp_path / "test")
    disk = compose(*MOT, "data=mot17", f"data.root={tmp_path}")
    loaded = eval_sequences(disk, 2, 0)
    assert [s.name for s in loaded] == [s.name for s in seqs]
    a = score(seqs, *run_tracker_on(cfg, "bytetrack", seqs))
    b = score(loaded, *run_tracker_on(disk, "bytetrack", loaded))
    for key in ("HOTA", "IDF1", "MOTA", "IDSW", "decision_accuracy"):
        assert a[key] == pytest.approx(b[key], abs=1e-6), key  # files keep boxes to 0.01 px


def test_training_on_a_visdrone_layout_on_disk(compose, tmp_path):
    """data=visdrone: annotations/<seq>.txt (10 columns), detections from a directory of MOTChallenge det files."""
    cfg = compose(*MOT)
    dets = tmp_path / "dets"
    dets.mkdir()
    for split, first in (("VisDrone2019-MOT-train", 0), ("VisDrone2019-MOT-val", 50)):
        (tmp_path / split / "annotations").mkdir(parents=True)
        for k in range(2):
            seq = simulated(cfg, first + k)
            gt = seq.gt
            n = len(gt)
            cat = np.where(np.arange(n) % 7 == 0, 5, 4)  # vans and cars: both scored categories
            region = Tracks(frame=[1], id=[-1], xywh=[[0, 0, 50, 50]], score=[0], category=[0])
            rows = Tracks(frame=np.r_[gt.frame, region.frame], id=np.r_[gt.id, region.id],
                          xywh=np.r_[gt.xywh, region.xywh], score=np.r_[np.ones(n), region.score],
                          category=np.r_[cat, region.category])
            name = f"uav{first + k:07d}"
            write_visdrone(tmp_path / split / "annotations" / f"{name}.txt", rows)
            write_mot_det(dets / f"{name}.txt", seq.detections)
    over = [*MOT, "data=visdrone", f"data.root={tmp_path}", f"data.detections={dets}", "data.image_size=[1280,720]"]
    results = train(compose(*over), tmp_path / "run")
    assert results["sequences"] == 2 and 0.0 <= results["HOTA"] <= 1.0
    assert "seq/uav0000050/HOTA" in results
    with pytest.raises(FileNotFoundError, match="data.detections"):
        eval_sequences(compose(*over[:-2], f"data.detections={tmp_path / 'nowhere'}", "data.image_size=[1280,720]"), 1, 0)


def test_mot_config_errors_name_the_key(compose):
    with pytest.raises(ConfigError, match="scene: task=mot needs a scene with a 'mot' section"):
        make_env(compose(*[o for o in MOT if not o.startswith("scene")], "scene=moving"))
    with pytest.raises(ConfigError, match="task.association"):
        association_config(compose(*MOT, "task.association.match_iou=1.5").task)
    with pytest.raises(ConfigError, match="tracker"):
        tracker_names(["deepsort"])


def test_training_curves_average_seeds_on_common_steps(tmp_path):
    for k, (algo, values) in enumerate([("dqn", [1, 2, 3]), ("dqn", [3, 4]), ("dddqn", [5, 6, 7])]):
        run = tmp_path / f"{k}"
        (run / ".hydra").mkdir(parents=True)
        (run / ".hydra" / "config.yaml").write_text(f"algo:\n  name: {algo}\n")
        rows = ["frames,train_return"] + [f"{100 * (i + 1)},{v}" for i, v in enumerate(values)] + ["400,nan"]
        (run / "metrics.csv").write_text("\n".join(rows) + "\n")
    png = plot(tmp_path)
    assert png.read_bytes()[:4] == b"\x89PNG"
    lines = (tmp_path / "curves_train_return.csv").read_text().splitlines()
    assert lines[0] == "algo.name,runs,frames,mean,min,max"
    # dqn: two runs, common steps 100 and 200: means 2 and 3; dddqn: one run, three steps
    assert lines[1:] == ["dddqn,1,100,5.0,5.0,5.0", "dddqn,1,200,6.0,6.0,6.0", "dddqn,1,300,7.0,7.0,7.0",
                         "dqn,2,100,2.0,1.0,3.0", "dqn,2,200,3.0,2.0,4.0"]


def test_detections_from_the_nano_detector_over_frames_on_disk(compose, tmp_path):
    """data.detections=detector: the shipped nano detector runs over a MOTChallenge folder's img1/ frames;
    its detections (C = P(class) P(object)) find the rendered targets of the ground truth."""
    ds = render_dataset(6, 128, 128, seed=4242, targets=(2, 4), occluders=0)
    for split in ("train", "test"):
        seq_dir = tmp_path / split / "REND-01"
        (seq_dir / "img1").mkdir(parents=True)
        (seq_dir / "gt").mkdir()
        write_seqinfo(seq_dir / "seqinfo.ini", SeqInfo(name="REND-01", frame_rate=10.0, seq_length=6, im_width=128,
                                                       im_height=128))
        rows = []
        for k in range(6):
            img = ds.images[k].permute(1, 2, 0).numpy()[:, :, ::-1]
            cv2.imwrite(str(seq_dir / "img1" / f"{k + 1:06d}.jpg"), img, [cv2.IMWRITE_JPEG_QUALITY, 98])
            lo, hi = int(ds.offsets[k]), int(ds.offsets[k + 1])
            for j in range(lo, hi):
                x1, y1, x2, y2 = ds.boxes[j].tolist()
                rows.append((k + 1, j + 1, x1, y1, x2 - x1, y2 - y1))
        r = np.array(rows, np.float64)
        write_mot_gt(seq_dir / "gt" / "gt.txt", Tracks(frame=r[:, 0], id=r[:, 1], xywh=r[:, 2:6], score=np.ones(len(r)),
                                                      category=np.ones(len(r)), visibility=np.ones(len(r))))
    cfg = compose(*MOT, "perception=nano", "data=mot17", f"data.root={tmp_path}", "data.detections=detector")
    seq = eval_sequences(cfg, 1, 0)[0]
    det = seq.detections
    assert seq.detect_seconds > 0 and len(det) > 0
    assert det.frame.min() >= 1 and det.frame.max() <= 6 and ((det.score > 0) & (det.score <= 1)).all()
    found = 0
    for k in range(1, 7):
        g = seq.gt.select(seq.gt.frame == k)
        d = det.select(det.frame == k)
        found += int((label_detections(d.xyxy, g.xyxy, g.id, 0.5) >= 0).sum())
    assert found >= 0.7 * len(seq.gt)        # the detector finds most rendered targets at IoU >= 0.5
    flat = score([seq], *run_tracker_on(cfg, "bytetrack", [seq]))
    assert flat["fps_detection"] > 0 and 0 < flat["HOTA"] <= 1


def test_detector_frames_must_match_seq_length(compose, tmp_path):
    """data.detections=detector: an img1/ with more (or fewer) images than seqLength used to extend (or pad)
    the sequence; now it names seqinfo.ini."""
    cfg = compose(*MOT, "perception=nano", "data=mot17", f"data.root={tmp_path}", "data.detections=detector")
    seq_dir = tmp_path / "test" / "REND-01"
    (seq_dir / "img1").mkdir(parents=True)
    (seq_dir / "gt").mkdir()
    write_seqinfo(seq_dir / "seqinfo.ini", SeqInfo(name="REND-01", frame_rate=10.0, seq_length=2, im_width=8,
                                                   im_height=8))
    (seq_dir / "gt" / "gt.txt").write_text("1,1,1,1,4,4,1,1,1\n")
    for k in range(3):
        (seq_dir / "img1" / f"{k + 1:06d}.jpg").write_bytes(b"")  # never read: the count is checked first
    with pytest.raises(DataFormatError) as e:
        load_split(cfg.data, "eval", frame_predictor(cfg))
    assert str(e.value) == (f"{seq_dir / 'seqinfo.ini'}: seqLength is 2 but {seq_dir / 'img1'} holds 3 frames; "
                            "expected one image per frame")
