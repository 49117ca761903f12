"""The MOT videos (issue 15, ``task=mot``): the frame annotator and the track table draw what they say where they
say, recording a tracker's frames changes none of its results, and ``mot_evaluate`` / ``evaluate`` with
``eval.video=N`` write decodable videos of the first N sequences, with eval.json as without them."""

import json

import cv2
import numpy as np
import pytest
import torch

from tracking_rl.core.config import ConfigError
from tracking_rl.evaluate import checkpoint_config, evaluate_checkpoint
from tracking_rl.experiment.training import train
from tracking_rl.experiment.validate import validate
from tracking_rl.mot.evaluation import association_config, make_tracker, reward_config
from tracking_rl.mot.play import play_sequence
from tracking_rl.mot.policy import OBS_DIM, Fusion, QPolicy
from tracking_rl.mot.rewards import RewardBook
from tracking_rl.mot.sources import eval_sequences
from tracking_rl.mot.videos import record_sequence
from tracking_rl.mot_evaluate import evaluate, write_sequences
from tracking_rl.tasks.gymnasium import compose_config
from tracking_rl.tracking.policy import MATCHED, UNMATCHED_DETECTION, UNMATCHED_TRACK
from tracking_rl.tracking.tracker import Tracker
from tracking_rl.viz import draw
from tracking_rl.viz.mot import (
    CANVAS,
    ROW_H,
    MOTFrameView,
    TrackRow,
    annotate_mot,
    canvas,
    frame_errors,
    table_size,
    track_table,
)
from tracking_rl.viz.video import read_video, video_info

# the smallest MOT settings of tests/test_mot_task.py: 2 held-out sequences of 12 frames
SMALL = ["scene.mot.frames=12", "eval.episodes=2"]
TRAIN = ["experiment=mot_dddqn", *SMALL, "env.num_envs=2", "collector.total_frames=256",
         "collector.frames_per_batch=64", "collector.init_random_frames=64", "collector.learning_starts=64",
         "optim.updates_per_batch=2", "optim.batch_size=32", "eval.train_episodes=1", "eval.every_frames=128",
         "checkpointing.every_frames=128", "log.every_batches=1", "progress=false"]


def app_config(*overrides):
    return compose_config(list(overrides), config_name="mot_evaluate")


def without_timing(flat: dict) -> dict:
    """eval.json without the frames-per-second keys (wall-clock timings, different on every run)."""
    return {k: v for k, v in flat.items() if not k.rsplit("/", 1)[-1].startswith("fps_")}


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    run = tmp_path_factory.mktemp("mot_train")
    train(compose_config(TRAIN), run)
    return run / "checkpoints" / "final.pt"


# --------------------------------------------------------------------------------------------------
# the annotator and the table
# --------------------------------------------------------------------------------------------------
def test_a_track_label_is_backed_by_its_id_colour():
    img = canvas(320, 240)
    tracks = [TrackRow(3, "tracked", (100.0, 100.0, 180.0, 180.0)), TrackRow(7, "lost", (200.0, 150.0, 260.0, 200.0),
                                                                              output=False)]
    annotate_mot(img, MOTFrameView(frame=1, width=320, height=240, tracks=tracks, table=False))
    for t in tracks:
        colour = np.array(draw.id_colour(t.id), np.uint8)
        tw, th = draw.text_size(f"id {t.id} {t.state}", 0.4)
        x, y1 = int(t.box[0]), int(t.box[1])
        backing = img[y1 - th - 1:y1, x:x + tw + 1]          # the label's backing box: its bottom row is y1 - 1
        assert backing.shape[:2] == (th + 1, tw + 1)
        # its rim (the text lies inside, 2 px in) is exactly the id's colour, and most of it too
        for rim in (backing[0], backing[:, 0], backing[:, 1]):
            assert (rim == colour).all(), t.id
        assert (backing == colour).all(-1).mean() > 0.6
        assert not (img[y1 - th - 2, x:x + tw + 1] == colour).all(-1).any()   # nothing above it
        # the track's own outline is its id's colour: 2 px for an output track, 1 px for a lost one
        assert (img[y1, x + 10] == colour).all() and (img[y1 + 1, x + 10] == colour).all() == t.output
    assert draw.id_colour(3) != draw.id_colour(7)


def test_a_ground_truth_box_is_drawn_on_its_coordinates_and_a_miss_marked_around_it():
    img = canvas(320, 240)
    gt = np.array([[60.0, 50.0, 140.0, 120.0]])
    annotate_mot(img, MOTFrameView(frame=1, width=320, height=240, gt_boxes=gt, gt_ids=[1], table=False))
    white = np.array(draw.WHITE, np.uint8)
    assert (img[50, 60:141] == white).all() and (img[120, 60:141] == white).all()
    assert (img[50:121, 60] == white).all() and (img[50:121, 140] == white).all()
    assert (img[51:120, 61:140] == CANVAS).all()            # a one-pixel outline: the inside untouched
    assert (img[49, 60:141] == CANVAS).all() and (img[50:121, 59] == CANVAS).all()
    # no output matches it: a miss, a magenta dashed outline 3 px outside it (with gaps)
    magenta = (img[47, 57:144] == np.array(draw.MAGENTA, np.uint8)).all(-1)
    assert magenta[0] and magenta[-1] and 0.4 < magenta.mean() < 1.0


def test_false_positives_and_misses_are_one_to_one_matches_at_iou_one_half():
    gt = np.array([[0, 0, 10, 10], [20, 0, 30, 10], [40, 0, 50, 10]], np.float64)
    tracks = [TrackRow(1, "tracked", (0, 0, 10, 10)),            # on gt 0
              TrackRow(2, "tracked", (1, 0, 11, 10)),            # also on gt 0: the second is a false positive
              TrackRow(3, "tracked", (100, 100, 110, 110)),      # on nothing
              TrackRow(4, "tentative", (20, 0, 30, 10), output=False),   # not output: gt 1 stays a miss
              TrackRow(5, "tracked", (40, 0, 50, 10))]           # on gt 2, which the metrics ignore
    view = MOTFrameView(frame=1, width=64, height=64, tracks=tracks, gt_boxes=gt, gt_ids=[1, 2, 3],
                        gt_ignored=[False, False, True])
    fp, miss = frame_errors(view)
    assert sorted(tracks[k].id for k in fp) == [2, 3]
    assert miss.tolist() == [1]


def test_the_track_table_has_one_row_per_track_in_its_id_colour():
    rows = [TrackRow(i, s, (0, 0, 1, 1), age=a, hits=h, score=0.5) for i, s, a, h in
            [(1, "tracked", 9, 9), (2, "lost", 5, 3), (5, "tentative", 0, 1), (9, "tracked", 30, 28)]]
    img = canvas(400, 200)
    x1, y1, x2, y2 = track_table(img, rows, org=(10, 20))
    assert (x1, y1) == (10, 20) and (x2 - x1, y2 - y1) == table_size(rows)
    assert y2 - y1 == ROW_H * (len(rows) + 1) + 2
    # down the id column: one run of colour per row, in order, each that row's id colour
    column = img[y1:y2 + 1, x1 + 2]
    runs, last = [], None
    for px in map(tuple, column):
        if px != draw.BLACK and px != last:
            runs.append(px)
        last = px if px != draw.BLACK else None
    assert runs == [draw.id_colour(r.id) for r in rows]
    # default place: the top-right corner
    img = canvas(400, 200)
    x1, y1, x2, _ = track_table(img, rows)
    assert (x2, y1) == (400 - 4, 4)


# --------------------------------------------------------------------------------------------------
# recording a tracker's frames
# --------------------------------------------------------------------------------------------------
def test_recording_the_frames_changes_no_result_and_keeps_the_q_policys_numbers():
    cfg = compose_config(["experiment=mot_dddqn", *SMALL])
    seq = eval_sequences(cfg, 1, 100_000)[0]
    torch.manual_seed(0)
    net = torch.nn.Sequential(torch.nn.Linear(OBS_DIM, 16), torch.nn.ReLU(), torch.nn.Linear(16, 2))
    with torch.no_grad():  # keeping (action 0) mostly worth more than discarding: tracks live, all kinds occur
        net[2].bias.copy_(torch.tensor([0.6, 0.0]))
    fusion = Fusion(alpha=0.5, threshold=0.9, kinds=(MATCHED, UNMATCHED_DETECTION))
    assoc = association_config(cfg.task)

    def rl():
        return Tracker(seq.width, seq.height, QPolicy(net, fusion, tracker_config=assoc), config=assoc)

    def book():
        return RewardBook(seq.gt, seq.num_frames, reward_config(cfg.task))

    for make in (rl, lambda: make_tracker(cfg, "bytetrack", seq.width, seq.height)):
        plain, stats = play_sequence(make(), seq, book())
        recorded, views = record_sequence(make(), seq, book(), "x")
        assert recorded.equals(plain)
        assert [v.frame for v in views] == list(range(1, seq.num_frames + 1))
        assert views[-1].ret == pytest.approx(stats.reward)
        assert sum(len(v.decisions) for v in views) == stats.decisions
        # each frame's output tracks are the results file's rows of that frame
        for v in views:
            assert sorted(t.id for t in v.tracks if t.output) == sorted(plain.at_frame(v.frame).id.tolist())
    # the learned policy's decisions carry its Q-ratio, and F where Algorithm 2 rules the kind: the numbers it
    # decided on (accept iff F > threshold)
    decisions = [d for v in views_of(rl, seq, book()) for d in v.decisions]
    kinds = {d.kind for d in decisions}
    assert {MATCHED, UNMATCHED_TRACK, UNMATCHED_DETECTION} <= kinds
    ruled = set()
    for d in decisions:
        assert d.q_ratio is not None and d.reward is not None
        if d.kind in fusion.kinds:
            accepted = d.action in ("UPDATE", "START")
            assert accepted == (d.fusion > fusion.threshold)
            ruled.add(accepted)
        else:
            assert d.fusion is None
            assert (d.action == "COAST") == (d.q_ratio == 1.0)  # greedy: the accept action iff its ratio is 1
    assert ruled == {True, False}  # Algorithm 2 both kept and discarded


def views_of(make, seq, book):
    return record_sequence(make(), seq, book, "rl")[1]


# --------------------------------------------------------------------------------------------------
# the apps
# --------------------------------------------------------------------------------------------------
def test_mot_evaluate_writes_the_first_sequences_videos_per_tracker(checkpoint, tmp_path):
    base = [*SMALL, "tracker=[rl,bytetrack,supervision]", f"checkpoint={checkpoint}"]
    flats = {}
    for n in (0, 2):
        overrides = [*base, f"eval.video={n}"]
        cfg = app_config(*overrides)
        validate(cfg)
        flats[n] = evaluate(cfg, tmp_path / str(n), overrides)
    assert not (tmp_path / "0" / "videos").exists()
    assert without_timing(flats[2]) == without_timing(flats[0])
    assert without_timing(json.loads((tmp_path / "2" / "eval.json").read_text())) == without_timing(flats[0])
    sequences = eval_sequences(app_config(*SMALL), 2, 100_000)
    for name in ("rl", "bytetrack", "supervision"):
        files = sorted((tmp_path / "2" / "videos" / name).iterdir())
        assert [f.name for f in files] == ["episode_000.webm", "episode_001.webm"]
        for f, seq in zip(files, sequences):
            info = video_info(f)
            assert (info["codec"], info["frames"], info["width"], info["height"]) == \
                ("vp8", seq.num_frames, seq.width, seq.height)
            frames = read_video(f)
            assert frames.shape == (seq.num_frames, seq.height, seq.width, 3)
            assert frames[-1].std() > 5  # drawn on: boxes, labels, table, legend


def test_evaluate_writes_mot_videos_of_a_training_checkpoint(checkpoint, tmp_path):
    overrides = ["eval.video=1"]
    payload, cfg = checkpoint_config(compose_config([f"checkpoint={checkpoint}", *overrides]), overrides)
    results = evaluate_checkpoint(cfg, payload, tmp_path)
    assert results["episodes"] == 2
    assert sorted(p.name for p in (tmp_path / "videos").iterdir()) == ["episode_000.webm"]
    assert video_info(tmp_path / "videos" / "episode_000.webm")["frames"] == 12


def test_a_data_sets_frame_images_are_the_videos_background(tmp_path):
    seqs = eval_sequences(app_config(*SMALL), 2, 100_000)
    write_sequences(seqs, tmp_path / "test")
    frames = tmp_path / "test" / seqs[0].name / "img1"
    frames.mkdir()
    colour = (90, 140, 200)  # RGB
    for k in range(1, seqs[0].num_frames + 1):
        cv2.imwrite(str(frames / f"{k:06d}.png"), np.full((seqs[0].height, seqs[0].width, 3), colour[::-1], np.uint8))
    overrides = [*SMALL, "data=mot17", f"data.root={tmp_path}", "eval.video=2"]
    cfg = app_config(*overrides)
    validate(cfg)
    evaluate(cfg, tmp_path / "out", overrides)
    with_image = read_video(tmp_path / "out" / "videos" / "bytetrack" / "episode_000.webm")
    plain = read_video(tmp_path / "out" / "videos" / "bytetrack" / "episode_001.webm")
    assert np.abs(np.median(with_image[3].reshape(-1, 3), 0) - colour).max() <= 4
    assert np.abs(np.median(plain[3].reshape(-1, 3), 0) - CANVAS).max() <= 4
    # the data set's split has 2 sequences: 3 is too many, named once the split is read
    overrides[-1] = "eval.video=3"
    cfg = app_config(*overrides)
    validate(cfg)
    with pytest.raises(ConfigError, match=r"^eval\.video: expected an integer in \[0, 2\]"):
        evaluate(cfg, tmp_path / "out3", overrides)


@pytest.mark.parametrize("value", ["-1", "3"])
def test_a_video_count_outside_the_sequences_is_an_error_naming_the_key(value):
    with pytest.raises(ConfigError, match=r"^eval\.video: expected an integer in \[0, eval\.episodes=2\]"):
        validate(app_config(*SMALL, f"eval.video={value}"))
