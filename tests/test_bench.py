"""``python -m tracking_rl.bench --quick``: the JSON report has every section with positive numbers.

No timing thresholds: the numbers depend on the machine."""
import json
import warnings

import pytest

with warnings.catch_warnings():
    # torchrl 0.15 warns about its *own* WeightUpdaterBase subclasses (VanillaWeightUpdater, ...) when torchrl.collectors is
    # first imported (tracking_rl.experiment.training imports it); not our code, and it would otherwise fail under
    # -W error::DeprecationWarning / pyproject's "error::DeprecationWarning:torchrl.*"
    warnings.filterwarnings("ignore", message="Creating .* which inherits from WeightUpdaterBase", category=DeprecationWarning)
    import torchrl.collectors  # noqa: F401

from tracking_rl import bench
from tracking_rl.bench.update import bench_update


def _positive(x):
    return isinstance(x, (int, float)) and not isinstance(x, bool) and x > 0


@pytest.fixture(scope="module")
def quick_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench") / "bench.json"
    report = bench.main(["--quick", "--sizes", "1,8", "--skip", "compile", "--out", str(out)])  # compile: below
    return report, out


def test_quick_report_has_every_key(quick_report, capsys):
    report, out = quick_report
    assert json.loads(out.read_text()) == json.loads(json.dumps(report))

    m = report["machine"]
    for key in ("torch", "torchrl", "tensordict", "python"):
        assert isinstance(m[key], str) and m[key]
    assert m["torch_threads"] == 1 and _positive(m["cpu_count"])

    assert report["settings"]["quick"] is True and report["settings"]["sizes"] == [1, 8]
    assert set(report["env"]) == {"1", "8"}
    for size, row in report["env"].items():
        for key in ("raw_steps_per_s", "env_steps_per_s", "wrapped_steps_per_s", "ratio", "env_overhead", "chain_cost"):
            assert _positive(row[key]), (size, key, row[key])
        assert row["ratio"] == pytest.approx(row["wrapped_steps_per_s"] / row["raw_steps_per_s"])

    assert set(report["occlusion"]) == {"1", "8"}
    for size, row in report["occlusion"].items():
        assert _positive(row["wrapped_steps_per_s"]) and _positive(row["chain_cost"]), size

    assert set(report["tracking"]) == {"10", "30", "100"}
    for n, row in report["tracking"].items():
        assert _positive(row["frames_per_s"]) and row["ms_per_frame"] == pytest.approx(1000.0 / row["frames_per_s"])

    render = report["render"]
    assert render["num_targets"] == 10
    for key in ("128x128", "128x128_3discs", "640x480", "640x480_3discs"):
        assert key in render
        assert _positive(render[key])

    perc = report["perception"]
    assert perc["batch"] == 8 and perc["weights"] == "shipped"
    for n in ("threads_1", "threads_2"):
        for part in ("detect_masks", "detect_only"):
            row = perc[n][part]
            assert _positive(row["frames_per_s_128x128"]) and _positive(row["latency_ms_640x480"]), (n, part)

    assert set(report["update"]) == {"dddqn", "td3", "ppo"}
    for algo, row in report["update"].items():  # ppo: a minibatch of experiment=ibvs_ppo, 8192 / 8 frames
        assert row["batch_size"] == (1024 if algo == "ppo" else 256) and row["rounds"] == 5
        assert _positive(row["project_updates_per_s"]) and _positive(row["plain_updates_per_s"])
        assert row["ratio"] == pytest.approx(row["project_updates_per_s"] / row["plain_updates_per_s"])
        assert "compiled_ratio" not in row  # --skip compile

    assert set(report["train"]) == {"dddqn", "td3", "ppo", "td3_recipe"}
    assert [report["train"][a]["agent"] for a in ("dddqn", "td3", "ppo", "td3_recipe")] == [
        "ValueAgent", "ActorCriticAgent", "PPOAgent", "ActorCriticAgent"]
    for algo, row in report["train"].items():
        for key in ("run_s", "frames_per_s", "train_frames_per_s", "updates", "update_s", "updates_per_s", "eval_s",
                    "learn_s", "collect_s", "other_s", "outside_s"):
            assert _positive(row[key]), (algo, key, row[key])
        assert row["validate_s"] >= 0 and row["update_s"] <= row["learn_s"]
        # the loop's figure: collection and learning only; the parts and what lies outside the loop make the run
        assert row["train_frames_per_s"] == pytest.approx(row["frames"] / (row["collect_s"] + row["learn_s"]))
        parts = row["collect_s"] + row["learn_s"] + row["validate_s"] + row["other_s"] + row["outside_s"]
        assert parts == pytest.approx(row["run_s"]) and row["train_frames_per_s"] > row["frames_per_s"]
    for algo in ("dddqn", "td3"):
        assert report["train"][algo]["frames"] == 400
        assert report["train"][algo]["updates"] == 2 * 5  # two batches past learning_starts, 5 updates each
    ppo = report["train"]["ppo"]  # 4 rollouts of 64 envs x 16 steps on realistic, 5 epochs x 4 minibatches each
    assert ppo["frames"] == 4 * 64 * 16 and ppo["updates"] == 4 * 5 * 4 and ppo["preset"] == "realistic"
    recipe = report["train"]["td3_recipe"]  # ibvs_td3_recipe at 16 envs: 5 batches (the first at random), 8 updates after each
    assert recipe["frames"] == 5 * 16 * 8 and recipe["updates"] == 5 * 8 and recipe["preset"] == "realistic"
    assert recipe["num_envs"] == 16 and recipe["batch_size"] == 64
    assert _positive(report["total_s"])


@pytest.mark.xdist_group("torch_compile")  # one worker: two compiles at once share inductor's cache dir
def test_update_section_with_compile():
    """The update section's ``optim.compile=true`` agent: its steps compile (timed) and it is timed beside the others."""
    row = bench_update("dddqn", min_time=0.01, quick=True, compile=True, rounds=1)
    assert _positive(row["compile_s"]) and _positive(row["compiled_updates_per_s"])
    assert row["compiled_ratio"] == pytest.approx(row["compiled_updates_per_s"] / row["plain_updates_per_s"])


def test_bad_sizes_rejected():
    with pytest.raises(SystemExit):
        bench.parse_args(["--sizes", "0"])


def test_the_plain_reference_clips_as_the_library_reads_algo_grad_clip():
    """bench/reference.py's yardstick follows ``algo.grad_clip``: a bound clips the gradient norm to it, 0 leaves
    the gradients as they are (the library's ``Agent._step``)."""
    import torch

    from tracking_rl.bench.reference import _clip

    for bound, expected in ((1.0, 1.0), (0.0, 5.0)):
        p = torch.nn.Parameter(torch.zeros(2))
        p.grad = torch.tensor([3.0, 4.0])  # norm 5
        _clip([p], bound)
        assert p.grad.norm().item() == pytest.approx(expected)


def test_the_plain_ppo_reference_has_the_agents_tanh_gaussian():
    """PlainPPO's log-prob of an action in the bounds is TorchRL's TanhNormal's (the distribution of algo=ppo's
    actor) for the same mean and scale."""
    import torch
    from omegaconf import OmegaConf
    from torchrl.modules import TanhNormal

    from tracking_rl.bench.reference import PlainPPO

    cfg = OmegaConf.create({"hidden": [8], "init_log_std": -0.5, "lr": 1e-3})
    low, high = torch.tensor([-1.0, -2.0]), torch.tensor([1.0, 0.5])
    plain = PlainPPO(cfg, 3, low, high, None)
    obs = torch.randn(5, 3, generator=torch.Generator().manual_seed(0))
    act = low + (high - low) * torch.rand(5, 2, generator=torch.Generator().manual_seed(1))
    with torch.no_grad():
        ours = plain.log_prob(obs, act)
        theirs = TanhNormal(plain.actor(obs), plain.log_std.exp().expand(5, 2), low=low, high=high).log_prob(act)
    assert torch.allclose(ours, theirs, atol=1e-4)
