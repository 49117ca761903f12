"""tracking_rl.viz and the videos of the apps: pixels where the drawing says, byte-stable files, decoded frames
equal to the annotator's, the evaluation unchanged by recording, and bad input named by its key."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from tests import apps  # python -m commands from a fork server of pre-imported libraries (tests/apps.py)
import torch
from hydra import compose, initialize_config_dir

from tracking_rl.agents import classical
from tracking_rl.core.config import ConfigError
from tracking_rl.experiment.policies import classical_policy
from tracking_rl.experiment.validate import validate
from tracking_rl.experiment.videos import video_dir
from tracking_rl.tasks import make_task
from tracking_rl.viz import draw
from tracking_rl.viz.episodes import annotated_frames, episode_length, episode_pixels, video_renderer
from tracking_rl.viz.servo import ServoView, annotate_servo
from tracking_rl.viz.video import CODECS, VideoWriter, available_codecs, check_codec, read_video, video_info

ROOT = Path(__file__).resolve().parents[1]
CONF = str(ROOT / "conf")


def _cfg(*overrides):
    with initialize_config_dir(config_dir=CONF, version_base=None):
        return compose("config", overrides=list(overrides))


def _psnr(a: np.ndarray, b: np.ndarray) -> float:
    mse = float(((a.astype(np.float64) - b.astype(np.float64)) ** 2).mean())
    return float("inf") if mse == 0 else 10 * np.log10(255.0 ** 2 / mse)


# ------------------------------------------------------------------------------------------------ primitives
@pytest.mark.parametrize("thickness", [1, 3])
def test_box_edges_are_at_its_coordinates(thickness):
    img = np.zeros((60, 80, 3), np.uint8)
    draw.box(img, (10.2, 20.7, 50.4, 40.0), draw.RED, thickness)
    red = (img == np.array(draw.RED, np.uint8)).all(-1)
    x1, y1, x2, y2 = 10, 21, 50, 40
    assert red[y1:y2 + 1, x1].all() and red[y1:y2 + 1, x2].all()       # left and right edge columns
    assert red[y1, x1:x2 + 1].all() and red[y2, x1:x2 + 1].all()       # top and bottom edge rows
    assert not red[:, :x1].any() and not red[:, x2 + 1:].any()          # nothing outside the box
    assert not red[:y1].any() and not red[y2 + 1:].any()
    inner = red[y1 + thickness:y2 - thickness + 1, x1 + thickness:x2 - thickness + 1]
    assert inner.size and not inner.any()                                # hollow, drawn inwards
    assert red[y1 + thickness - 1, x1 + thickness - 1] and not red[y1 + thickness, x1 + thickness]


def test_box_outside_the_image_draws_nothing_and_a_clipped_one_draws_its_visible_edges():
    img = np.zeros((30, 30, 3), np.uint8)
    draw.box(img, (40, 40, 50, 50), draw.GREEN)
    draw.box(img, (float("nan"), 0, 5, 5), draw.GREEN)
    assert not img.any()
    draw.box(img, (-10, 5, 10, 20), draw.GREEN)
    green = (img == np.array(draw.GREEN, np.uint8)).all(-1)
    assert green[5:21, 10].all() and green[5, 0:11].all() and not green[:, 11:].any()


def test_text_sits_on_its_backing_box_and_id_colours_are_stable_and_distinct():
    img = np.full((40, 120, 3), 255, np.uint8)
    right, bottom = draw.text(img, "id 7", (3, 5), draw.WHITE, backing=draw.id_colour(7))
    patch = img[5:bottom, 3:right]
    backing = (patch == np.array(draw.id_colour(7), np.uint8)).all(-1)
    assert backing.mean() > 0.5 and (patch != 255).any()                # the label's backing in the id's colour
    assert draw.id_colour(7) == draw.id_colour(7 + len(draw.PALETTE))
    assert len({draw.id_colour(i) for i in range(len(draw.PALETTE))}) == len(draw.PALETTE)


def test_box_mask_pastes_a_mask_into_its_box():
    prob = np.zeros((28, 28), np.float32)
    prob[:, :14] = 1.0                                                   # the left half of the box
    m = draw.box_mask(prob, (20.0, 10.0, 60.0, 30.0), 50, 80)
    assert m[10:30, 20:38].all() and not m[10:30, 42:60].any() and not m[:10].any() and not m[31:].any()


# ------------------------------------------------------------------------------------------------ the writer
def _frames(n=12, w=96, h=64):
    out = []
    for t in range(n):
        f = np.zeros((h, w, 3), np.uint8)
        f[:, :, 1] = 60
        draw.box(f, (5 + 3 * t, 10, 35 + 3 * t, 40), draw.YELLOW, 2)
        out.append(f)
    return out


def test_same_frames_give_the_same_bytes_and_decode_close_to_the_input(tmp_path):
    frames = _frames()
    for name in ("a.webm", "b.webm"):
        with VideoWriter(tmp_path / name, 96, 64, 10) as w:
            for f in frames:
                w.write(f)
    a, b = (tmp_path / "a.webm").read_bytes(), (tmp_path / "b.webm").read_bytes()
    assert a == b and a[:4] == b"\x1a\x45\xdf\xa3"                        # EBML: a Matroska / WebM file
    info = video_info(tmp_path / "a.webm")
    assert (info["codec"], info["width"], info["height"], info["frames"]) == ("vp8", 96, 64, len(frames))
    assert info["fps"] == pytest.approx(10.0)
    dec = read_video(tmp_path / "a.webm")
    assert dec.shape == (len(frames), 64, 96, 3)
    # lossy (4:2:0 chroma on one-pixel coloured edges), but each decoded frame is its own source frame
    assert min(_psnr(d, f) for d, f in zip(dec, frames)) > 25.0
    nearest = [int(np.argmax([_psnr(d, f) for f in frames])) for d in dec]
    assert nearest == list(range(len(frames)))
    assert not list(tmp_path.glob(".*.tmp"))                             # no temporary file left behind


def test_a_failed_write_leaves_no_file(tmp_path):
    with pytest.raises(ValueError, match="expected uint8 frames"):
        with VideoWriter(tmp_path / "x.webm", 96, 64, 10) as w:
            w.write(np.zeros((64, 96, 3), np.float32))
    assert not list(tmp_path.iterdir())


def test_codec_errors_name_the_key_and_list_what_works():
    assert "vp8" in available_codecs()
    with pytest.raises(ConfigError, match=r"video.codec: expected one of vp8, vp9, h264, got 'av1'"):
        check_codec("av1")
    with pytest.raises(ValueError, match="should end in .webm"):
        VideoWriter("x.mp4", 96, 64, 10, codec="vp8")
    assert CODECS["vp8"].mime == "video/webm"


# ------------------------------------------------------------------------------------------------ UAV episodes
@pytest.fixture(scope="module")
def occlusion_rollout():
    cfg = _cfg("task=occlusion", "scene=occluders", "policy=ibvs", "eval.episodes=2", "env.max_steps=40")
    task = make_task(cfg, action_adapter=classical.action_adapter)
    metrics, traces = task.evaluate(classical_policy(cfg, task))
    return cfg, task, metrics, traces


def test_annotated_frames_show_the_target_box_and_the_hud(occlusion_rollout):
    cfg, task, _, traces = occlusion_rollout
    td, env = traces["rollout"], traces["env"]
    view = ServoView.from_env(env, cfg.task.desired_area_frac, horizon_s=cfg.task.horizon_s)
    frames = list(annotated_frames(td[0], view, video_renderer(env, 0)))
    assert len(frames) == episode_length(td[0]) and frames[0].shape == (480, 640, 3)
    for t in (0, len(frames) - 1):
        step = td[0, t]
        green = (frames[t] == np.array(draw.GREEN, np.uint8)).all(-1)
        if bool(step.get(("ibvs", "found"))):
            x1, y1, x2, y2 = (int(round(float(v))) for v in step.get(("ibvs", "box")))
            assert green[max(y1, 0):min(y2, 479) + 1, x1].all() or x1 < 0   # the target's left edge, in green
        assert (frames[t][4:20, 4:200] == 0).mean() > 0.3                     # the head-up line's dark backing
        s = view.inset_px
        inset = frames[t][480 - s - 4:480 - 4, 640 - s - 4:640 - 4]
        assert (inset[s // 2, s // 2 - 5:s // 2 + 6] == 255).all()            # the UAV's cross at the inset's centre
    # one TensorDict step, annotated on its own, is the frame of the whole-episode path
    t = 7
    px = episode_pixels(td[0], t + 1, video_renderer(env, 0))[t].copy()
    ret = float(td[0, :t + 1].get(("next", "reward")).sum())
    trail = td[0, :t + 1].get(("targets", "position")).float().numpy()
    alone = annotate_servo(px, td[0, t], view, index=t, ret=ret, trail=trail)
    assert np.array_equal(alone, frames[t])


def test_the_video_renderer_does_not_touch_the_evaluation(occlusion_rollout):
    cfg, task, metrics, traces = occlusion_rollout
    again, _ = task.evaluate(classical_policy(cfg, task))
    view = ServoView.from_env(traces["env"], cfg.task.desired_area_frac, horizon_s=cfg.task.horizon_s)
    list(annotated_frames(traces["rollout"][0], view, video_renderer(traces["env"], 0)))
    after, _ = task.evaluate(classical_policy(cfg, task))
    assert metrics == again == after


def _evaluate(tmp_path, name, *overrides):
    out = tmp_path / name
    proc = apps.run([sys.executable, "-m", "tracking_rl.evaluate", f"hydra.run.dir={out}", *overrides],
                          cwd=tmp_path, capture_output=True, text=True, timeout=900)
    return proc, out


@pytest.mark.parametrize("task", ["ibvs", "occlusion"])
def test_evaluate_writes_videos_equal_to_the_annotators_frames_and_byte_stable(tmp_path, task):
    args = ["policy=ibvs", f"task={task}", "eval.episodes=3", "eval.video=2", "env.max_steps=30"]
    args += ["scene=occluders"] if task == "occlusion" else []
    proc, out = _evaluate(tmp_path, "a", *args)
    assert proc.returncode == 0, proc.stderr[-2000:]
    videos = sorted((out / "videos").glob("*.webm"))
    assert [v.name for v in videos] == ["episode_000.webm", "episode_001.webm"]
    proc2, out2 = _evaluate(tmp_path, "b", *args)
    assert proc2.returncode == 0, proc2.stderr[-2000:]
    for v in videos:
        assert v.read_bytes() == (out2 / "videos" / v.name).read_bytes()   # same seed, same bytes
    # the decoded frames are the annotator's, from the same evaluation rebuilt in this process
    cfg = _cfg(*args)
    t = make_task(cfg, action_adapter=classical.action_adapter)
    _, traces = t.evaluate(classical_policy(cfg, t))
    view = ServoView.from_env(traces["env"], cfg.task.desired_area_frac,
                              horizon_s=cfg.task.horizon_s if "horizon_s" in cfg.task else None)
    for k, v in enumerate(videos):
        frames = np.stack(list(annotated_frames(traces["rollout"][k], view,
                                                video_renderer(traces["env"], cfg.eval.seed))))
        dec = read_video(v)
        assert dec.shape == frames.shape
        assert min(_psnr(d, f) for d, f in zip(dec, frames)) > 28.0
    # and recording changed nothing in eval.json
    proc3, out3 = _evaluate(tmp_path, "c", *[a for a in args if not a.startswith("eval.video")])
    assert proc3.returncode == 0 and (out3 / "eval.json").read_text() == (out / "eval.json").read_text()
    assert not (out3 / "videos").exists()


@pytest.mark.parametrize("bad, message", [
    ("eval.video=-1", r"eval.video: expected an integer in \[0, eval.episodes=3\]"),
    ("eval.video=4", r"eval.video: expected an integer in \[0, eval.episodes=3\]"),
    ("video.codec=av1", "video.codec: expected one of vp8, vp9, h264"),
    ("video.fps=0", "video.fps: expected null"),
    ("logger.video_every_frames=-5", "logger.video_every_frames: expected an integer >= 0"),
])
def test_bad_video_keys_are_named(bad, message):
    cfg = _cfg("eval.episodes=3", "eval.video=1", bad)
    with pytest.raises(ConfigError, match=message):
        validate(cfg)


def test_a_task_without_videos_and_an_unwritable_directory_are_named(tmp_path):
    with pytest.raises(ConfigError, match="eval.video: expected 0: task=gym writes no videos"):
        validate(_cfg("experiment=gym_cartpole_dqn", "eval.video=1"))
    (tmp_path / "videos").write_text("a file where the folder should be")
    with pytest.raises(ConfigError, match="eval.video: cannot write the videos into"):
        video_dir(tmp_path / "videos")


def test_training_videos_go_to_the_run_and_to_tensorboard_without_changing_training(tmp_path):
    base = ["collector.total_frames=1600", "collector.frames_per_batch=400", "eval.every_frames=800",
            "collector.learning_starts=400", "collector.init_random_frames=400", "optim.updates_per_batch=2",
            "optim.batch_size=32", "eval.episodes=2", "eval.train_episodes=2", "progress=false", "env.max_steps=40"]
    runs = {}
    for name, extra in (("plain", []), ("video", ["eval.video=1", "logger=tensorboard",
                                                  "logger.video_every_frames=800"])):
        out = tmp_path / name
        proc = apps.run([sys.executable, "-m", "tracking_rl.train", f"hydra.run.dir={out}", *base, *extra],
                              cwd=tmp_path, capture_output=True, text=True, timeout=900)
        assert proc.returncode == 0, proc.stderr[-2000:]
        runs[name] = out
    assert (runs["plain"] / "eval.json").read_text() == (runs["video"] / "eval.json").read_text()
    train = sorted(p.name for p in (runs["video"] / "videos" / "train").iterdir())
    assert train == ["frames_00000800.webm", "frames_00001600.webm"]
    assert (runs["video"] / "videos" / "episode_000.webm").is_file()
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator  # lazy: optional extra

    (events,) = list(runs["video"].rglob("events.out.tfevents.*"))
    acc = EventAccumulator(str(events.parent), size_guidance={"images": 0})
    acc.Reload()
    clips = acc.Images("validation_episode")
    assert [c.step for c in clips] == [800, 1600] and clips[0].width == 640 and clips[0].height == 480
