"""timing.json: the training loop's wall-clock seconds per part, summed over a resumed run's sessions, and the
report's train_seconds column (the equal wall-clock comparisons)."""
import json

import pytest

from test_train import TINY  # the end-to-end tests' tiny budget (tests/ is on sys.path under pytest)
from tracking_rl.experiment.report import write_report
from tracking_rl.experiment.training import TIMING, train

SHORT = [o for o in TINY if not o.startswith("collector.total_frames")]


def test_timing_json_splits_the_loops_seconds_and_a_resume_adds_to_them(compose, tmp_path):
    """One run of 200 frames, then resume=true to 400: timing.json's parts add up to train_seconds, the
    frames/s are the frames over collection and learning, and the resumed run counts on from its checkpoint."""
    train(compose(*SHORT, "collector.total_frames=200"), tmp_path)
    first = json.loads((tmp_path / "timing.json").read_text())
    assert set(first) == {"train_seconds", "train_frames", "train_frames_per_s", *(f"{k}_seconds" for k in TIMING)}
    parts = [first[f"{k}_seconds"] for k in TIMING]
    assert all(p > 0 for p in parts[:3]) and parts[3] >= 0  # collect, learn and one validation at 200 frames
    assert first["train_seconds"] == pytest.approx(sum(parts))
    assert first["train_frames"] == 200
    assert first["train_frames_per_s"] == pytest.approx(200 / (first["collect_seconds"] + first["learn_seconds"]))

    (tmp_path / "eval.json").unlink()  # a run continued to a longer budget (collector.total_frames may change)
    train(compose(*SHORT, "collector.total_frames=400", "resume=true"), tmp_path)
    second = json.loads((tmp_path / "timing.json").read_text())
    assert second["train_frames"] == 400
    for k in TIMING:
        assert second[f"{k}_seconds"] >= first[f"{k}_seconds"]
    assert second["learn_seconds"] > first["learn_seconds"]

    rows, metrics = write_report(tmp_path, ["algo.name"], ["mean_return", "train_frames", "train_seconds"])
    assert metrics == ["mean_return", "train_frames", "train_seconds"]
    assert rows[0]["train_seconds_mean"] == pytest.approx(second["train_seconds"])
    assert rows[0]["train_frames_mean"] == 400 and (tmp_path / "report.md").is_file()
