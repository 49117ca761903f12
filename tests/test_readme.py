"""Every ``python -m tracking_rl...`` command of the README and the docs pages runs as written, on a tiny budget.

The commands are read from README.md and from every page of docs/ (``PAGES``: each ``*.md`` under it), the same
rules for each: every line of a fenced code block that holds ``python -m tracking_rl`` (the set-up lines'
``.venv/bin/python -m tracking_rl.train`` after ``&&`` included), and every inline code span that is a whole
command (an abbreviated one, ending in ``...``, is a reference to the lines around it, not a command). A command
shown on several pages is one case. Each runs as one case, in a fresh directory, with this interpreter:

* the command's own words, kept as written (quoting included), with its placeholders (``<run>``, ``<sweep>``,
  ``data.root=PATH``, ...) replaced by artefacts this module makes first (a tiny training run, sweep,
  perception training, and small MOTChallenge / VisDrone data sets written with the project's own writers),
  copied into the case's directory under the same relative paths (``PLACEHOLDERS``);
* then a tiny budget (``BUDGETS``, keyed by app and task; later overrides win in Hydra). The gymnasium lines
  keep the default ``env.num_envs``.
* a sweep (``-m``): every job of its grid is composed in process first (Hydra's compose API, each job's overrides
  as the sweeper makes them) and passes the apps' start-up check (``validate``); then the command runs
  ``RUN_JOBS`` of its jobs (``sweep_plan``: Hydra's grid cut to the first ``RUN_JOBS`` values of its first swept
  key and the first of every other, Optuna's study to ``RUN_JOBS`` trials), with its own sweeper and launcher
  (tests/test_sweeps.py runs whole grids on each launcher: jobs side by side, their directories, the report).

A case passes when the command exits 0, leaves the file it is meant to produce (``eval.json`` for train /
evaluate / mot.evaluate, one per job run for ``-m``, ``report.md`` for report, ``nano.pt`` for perception.train
...) and, for train, prints no warning. A command that an artefact already runs as written (with its budget, in a
fresh directory: ``COMMAND_ARTEFACTS``) is checked on that artefact's run rather than trained a second time. A
command that cannot run here is an explicit skip in ``SKIPS``, with why. The guard test keeps the parser and the
tables honest: no command of any page left out, no table entry unused.

Under pytest-xdist the artefacts are made once per test run, by the first worker that needs each (a file lock),
and the SLURM command runs on the worker that has the cluster (``xdist_group``, tests/slurm_cluster.py).
"""
from __future__ import annotations

import contextlib
import fcntl
import json
import os
import re
import shlex
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import pytest
import yaml

from tests import apps  # python -m commands from a fork server of pre-imported libraries (tests/apps.py)
from tests import slurm_cluster as slurm

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
DOCS = ROOT / "docs"
#: the pages whose commands run: the README, then every page of docs/ (tests/test_docs.py builds them)
PAGES = [README, *sorted(DOCS.rglob("*.md"))]
CONF = ROOT / "conf"
APP = re.compile(r"(?:\S*/)?python\s+-m\s+(tracking_rl[\w.]*)")
MENTION = re.compile(r"python\s+-m\s+tracking_rl")

# ---------------------------------------------------------------------------------------------------------------
# Tables
# ---------------------------------------------------------------------------------------------------------------

#: tests/test_train.py's TINY (copied: the README test must not move when that one does)
TINY = ["env.num_envs=4", "env.max_steps=30", "collector.total_frames=400", "collector.frames_per_batch=40",
        "collector.init_random_frames=80", "collector.learning_starts=80", "optim.updates_per_batch=2",
        "optim.batch_size=32", "eval.episodes=3", "eval.train_episodes=2", "eval.every_frames=200",
        "checkpointing.every_frames=200", "log.every_batches=2", "progress=false"]
#: gymnasium: the default env.num_envs (8, or the experiment's), short episodes (tests/test_gym_task.py)
GYM = [o for o in TINY if not o.startswith(("env.num_envs", "env.max_steps"))] + ["task.max_episode_steps=50"]
#: task=mot: tests/test_mot_task.py's MOT without its experiment=mot_dddqn (the command names its own)
MOT = ["scene.mot.frames=12", "env.num_envs=2", "collector.total_frames=256", "collector.frames_per_batch=64",
       "collector.init_random_frames=64", "collector.learning_starts=64", "optim.updates_per_batch=2",
       "optim.batch_size=32", "eval.episodes=2", "eval.train_episodes=1", "eval.every_frames=128",
       "checkpointing.every_frames=128", "log.every_batches=1", "progress=false"]
EVAL = ["env.max_steps=30", "eval.episodes=3"]
#: tests/test_perception_train.py's TINY
PERCEPTION_TRAIN = ["data.train_frames=48", "data.val_frames=16", "train.epochs=2", "train.batch_size=16",
                    "train.warmup_steps=2", "model.width=8", "threads=1"]

#: (app, task) -> the tiny budget appended to the command; task None: the app has no task
BUDGETS: dict[tuple[str, str | None], list[str]] = {
    ("tracking_rl.train", "ibvs"): TINY,
    ("tracking_rl.train", "occlusion"): TINY,
    ("tracking_rl.train", "gym"): GYM,
    ("tracking_rl.train", "mot"): MOT,
    ("tracking_rl.evaluate", "ibvs"): EVAL,
    ("tracking_rl.evaluate", "occlusion"): EVAL,
    ("tracking_rl.mot_evaluate", "mot"): ["scene.mot.frames=12", "eval.episodes=2"],
    ("tracking_rl.perception_train", None): PERCEPTION_TRAIN,
    ("tracking_rl.perception_evaluate", None): ["sets.standard.num_frames=8", "sets.crowded.num_frames=8",
                                                "sets.default_res.num_frames=8"],
    ("tracking_rl.report", None): [],
    ("tracking_rl.mot_curves", None): [],
    # the compile section's minute of torch.compile is tests/test_bench.py's (test_update_section_with_compile)
    ("tracking_rl.bench", None): ["--quick", "--skip", "compile"],
}
#: an override of the command -> more budget after the app's (the sweeper's own counts)
EXTRA_BUDGETS: dict[str, list[str]] = {
    # (an Optuna sweep's trial count is sweep_plan's: RUN_JOBS)
    # the artefact run is finished, and resuming a finished run does nothing: extend it, so the resume trains on
    "resume=true": ["collector.total_frames=480"],
    # their 8 or 32 minibatches would not all divide the budget's 40-frame rollouts
    "experiment=ibvs_ppo": ["algo.minibatches=4"],
    "experiment=ibvs_ppo_recipe": ["algo.minibatches=4"],
    "experiment=ibvs_ppo_ablation": ["algo.minibatches=4"],
    "experiment=tune_ppo": ["algo.minibatches=4"],
}
#: the task an app runs when the command names none (its config's default)
DEFAULT_TASK = {"tracking_rl.mot_evaluate": "mot"}
TASKLESS = ("tracking_rl.perception_train", "tracking_rl.perception_evaluate", "tracking_rl.report",
            "tracking_rl.mot_curves", "tracking_rl.bench")

#: (the command holds, placeholder, artefact, replacement): applied in order, the first that fits wins
PLACEHOLDERS: list[tuple[str, str, str, str]] = [
    ("tracking_rl.mot_evaluate", "outputs/train/<run>", "mot_run", "{path}"),
    ("tracking_rl.mot_evaluate", "<...>", "mot_run", "{path}/checkpoints"),
    ("perception.weights=outputs/perception_train/", "outputs/perception_train/<run>", "perception_run", "{path}"),
    ("", "outputs/train/<run>", "ibvs_td3_run", "{path}"),
    ("", "<ibvs_td3 run>", "ibvs_td3_run", "{path}"),
    ("", "outputs/sweeps/<sweep>", "sweep", "{path}"),
    ("data=visdrone", "data.root=PATH", "visdrone", "data.root={path}"),
    ("data=visdrone", "DIR_OF_SEQ_TXT", "visdrone_detections", "{path}"),
    ("data=mot17", "data.root=PATH", "mot17", "data.root={path}"),
    ("perception=ultralytics", "PATH/TO/best.pt", "yolo_weights", "{path}"),
]
UNRESOLVED = re.compile(r"<[^<>]*>|\bPATH\b|DIR_OF_SEQ_TXT")


def _ultralytics_missing() -> bool:
    try:
        import ultralytics  # noqa: F401
    except ImportError:
        return True
    return False


#: an override of the command -> (does it skip here?, why)
SKIPS: dict[str, tuple] = {
    # runs on the single-node cluster of tests/slurm_cluster.py (the slurm_cluster fixture), where it can be started
    "hydra/launcher=slurm": (lambda: slurm.skip_reason() is not None, slurm.unavailable() or ""),
    "perception=ultralytics": (_ultralytics_missing, ("needs the optional ultralytics extra "
                                                      "(pip install 'tracking-rl[ultralytics]'): import ultralytics fails")),
}

#: app -> the file a (single) run leaves; a -m run leaves one eval.json per job
PRODUCTS = {
    "tracking_rl.train": "eval.json",
    "tracking_rl.evaluate": "eval.json",
    "tracking_rl.mot_evaluate": "eval.json",
    "tracking_rl.report": "report.md",
    "tracking_rl.perception_train": "nano.pt",
    "tracking_rl.perception_evaluate": "report.md",
    "tracking_rl.mot_curves": "curves_train_return.png",
    "tracking_rl.bench": None,  # prints its JSON on stdout
}
WARNING = re.compile(r"warning", re.IGNORECASE)

# ---------------------------------------------------------------------------------------------------------------
# The pages' commands (README.md, docs/)
# ---------------------------------------------------------------------------------------------------------------

FENCE = re.compile(r"^```[^\n]*\n(.*?)^```", re.MULTILINE | re.DOTALL)


def _cut(text: str) -> str:
    """``text`` up to its first unquoted ``#`` comment (after a blank), ``&&``, ``;`` or ``|``."""
    quote = None
    for i, ch in enumerate(text):
        if quote:
            quote = None if ch == quote else quote
        elif ch in "'\"":
            quote = ch
        elif (ch == "#" and (i == 0 or text[i - 1].isspace())) or ch in ";|" or text.startswith("&&", i):
            return text[:i].strip()
    return text.strip()


def _normalise(text: str) -> str | None:
    text = " ".join(text.split())
    m = APP.search(text)
    if not m:
        return None
    return _cut("python -m " + text[m.start(1):])


def fenced_commands(readme: str) -> tuple[list[str], int]:
    """The commands of the fenced code blocks, and how many times the blocks mention ``python -m tracking_rl``."""
    cmds, mentions = [], 0
    for block in FENCE.findall(readme):
        mentions += len(MENTION.findall(block))
        for line in block.splitlines():
            if MENTION.search(line):
                cmds.append(_normalise(line))
    return cmds, mentions


def inline_commands(readme: str) -> tuple[list[str], list[str], int]:
    """Inline code spans outside the fenced blocks: (whole commands, abbreviated ones, mentions)."""
    prose = FENCE.sub("", readme)
    cmds, abbreviated, mentions = [], [], 0
    for span in re.findall(r"`([^`]+)`", prose):
        mentions += len(MENTION.findall(" ".join(span.split())))
        cmd = _normalise(span) if " ".join(span.split()).startswith("python -m tracking_rl") else None
        if cmd is None:
            continue
        (abbreviated if "..." in cmd.split() else cmds).append(cmd)  # "... tracker=rl ...": not a command
    return cmds, abbreviated, mentions


def page_commands(text: str) -> list[str]:
    """The commands of one page: its fenced ones, then its inline ones."""
    fenced, _ = fenced_commands(text)
    inline, _, _ = inline_commands(text)
    return fenced + inline


def readme_commands() -> list[str]:
    """The commands of every page (``PAGES``), in page order, each command once."""
    return list(dict.fromkeys(cmd for page in PAGES for cmd in page_commands(page.read_text())))


COMMANDS = readme_commands()

# ---------------------------------------------------------------------------------------------------------------
# What a command needs: placeholders, budget, skip, expected jobs
# ---------------------------------------------------------------------------------------------------------------


def app_of(cmd: str) -> str:
    return APP.match(cmd).group(1)


def resolve(cmd: str) -> tuple[str, list[int]]:
    """``cmd`` with each placeholder replaced by ``{artefact}`` markers, and the PLACEHOLDERS rows used."""
    used = []
    for i, (context, placeholder, artefact, replacement) in enumerate(PLACEHOLDERS):
        if context in cmd and placeholder in cmd:
            cmd = cmd.replace(placeholder, replacement.replace("{path}", "{" + artefact + "}"))
            used.append(i)
    return cmd, used


def _last(args: list[str], key: str) -> str | None:
    values = [a.split("=", 1)[1] for a in args if a.startswith(key + "=")]
    return values[-1] if values else None


def experiment_yaml(name: str) -> dict:
    return yaml.safe_load((CONF / "experiment" / f"{name}.yaml").read_text()) or {}


def experiment_task(name: str) -> str | None:
    """The task an experiment config selects (following the experiments it includes)."""
    for entry in experiment_yaml(name).get("defaults", []):
        if isinstance(entry, dict) and "override /task" in entry:
            return entry["override /task"]
        if isinstance(entry, str) and entry != "_self_":
            task = experiment_task(entry)
            if task:
                return task
    return None


def budget_key(cmd: str) -> tuple[str, str | None]:
    app = app_of(cmd)
    if app in TASKLESS:
        return app, None
    args = shlex.split(cmd)
    task = _last(args, "task")
    if task is None and _last(args, "experiment"):
        task = experiment_task(_last(args, "experiment"))
    return app, task or DEFAULT_TASK.get(app, "ibvs")


def extra_budget(cmd: str) -> list[str]:
    words = cmd.split()
    return [o for key, extra in EXTRA_BUDGETS.items() if key in words for o in extra]


def skip_reason(cmd: str) -> str | None:
    words = cmd.split()
    for key, (applies, reason) in SKIPS.items():
        if key in words and applies():
            return reason
    return None


#: a sweep (``-m``) runs this many of its jobs; every job of its grid is composed and validated first (sweep_plan)
RUN_JOBS = 1
#: app -> its Hydra config (conf/<name>.yaml): the apps that sweep
CONFIG_NAME = {"tracking_rl.train": "config", "tracking_rl.evaluate": "config", "tracking_rl.mot_evaluate": "mot_evaluate"}


def _is_hydra(override: str) -> bool:
    return override.startswith(("hydra.", "hydra/"))


@contextlib.contextmanager
def app_composer(app: str):
    """A function composing ``app``'s config with overrides (Hydra's compose API, as tests/conftest.py's
    ``compose``), its ``hydra`` node included where ``hydra_config``; the compositions share one initialisation
    (and its config cache); Hydra is left as it was found."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from hydra.initialize import get_gh_backup, restore_gh_from_backup

    backup = get_gh_backup()
    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(version_base="1.3", config_dir=str(CONF)):
            yield lambda overrides, hydra_config=False: compose(
                config_name=CONFIG_NAME[app], overrides=list(overrides), return_hydra_config=hydra_config)
    finally:
        restore_gh_from_backup(backup)


@dataclass
class SweepPlan:
    """What a ``-m`` command sweeps: ``jobs``, the overrides of each job of its grid (Hydra's basic sweeper: all of
    them, in its order; Optuna: the first value of each searched key, then each other choice or interval end, one key
    at a time), and ``restrict``, the overrides appended to the command so that it runs ``runs`` of them."""

    sweeper: str
    hydra: list[str]
    jobs: list[list[str]]
    restrict: list[str]
    runs: int


def _values(override) -> list[str]:
    """A swept override's values as Hydra writes them: each choice, or an interval's two ends."""
    if override.is_discrete_sweep():
        return list(override.sweep_string_iterator())
    if override.is_interval_sweep():
        return [repr(override.value().start), repr(override.value().end)]
    raise AssertionError(f"{override.input_line}: a sweep this test does not know")


def sweep_plan(app: str, overrides: list[str]) -> SweepPlan:
    """The sweep of ``python -m APP -m OVERRIDES``: the master config (composed with the command's fixed overrides)
    names the sweeper and its ``hydra.sweeper.params``, which come before the command line's (the last value of a
    key wins, as in Hydra's sweepers)."""
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra.core.override_parser.overrides_parser import OverridesParser

    parser = OverridesParser.create()
    hydra_ovs = [o for o in overrides if _is_hydra(o)]
    task = [o for o in overrides if not _is_hydra(o)]
    fixed = [o.input_line for o in parser.parse_overrides(task) if not o.is_sweep_override()]
    with app_composer(app) as compose:
        sweeper = compose(hydra_ovs + fixed, hydra_config=True).hydra.sweeper
    params = [f"{k}={v}" for k, v in (sweeper.get("params") or {}).items()]
    parsed = parser.parse_overrides(params + task)
    if sweeper._target_.endswith("BasicSweeper"):
        jobs = BasicSweeper.split_arguments(parsed, None)[0]
        axes = {o.get_key_element(): _values(o) if o.is_sweep_override() else None for o in parsed}  # last wins
        swept = [(key, values) for key, values in axes.items() if values and len(values) > 1]
        restrict = [f"{key}={','.join(values[:RUN_JOBS] if i == 0 else values[:1])}"
                    for i, (key, values) in enumerate(swept)]
        run = BasicSweeper.split_arguments(parser.parse_overrides(params + task + restrict), None)[0]
        assert all(job in jobs for job in run), (run, jobs)
        return SweepPlan("basic", hydra_ovs, jobs, restrict, len(run))
    assert sweeper._target_.endswith("OptunaSweeper"), sweeper._target_
    axes = {o.get_key_element(): _values(o) if o.is_sweep_override() else [o.get_value_element_as_str()]
            for o in parsed}
    first = {key: values[0] for key, values in axes.items()}
    points = [first] + [dict(first, **{key: v}) for key, values in axes.items() for v in values[1:]]
    jobs = [[f"{k}={v}" for k, v in point.items()] for point in points]
    return SweepPlan("optuna", hydra_ovs, jobs, [f"hydra.sweeper.n_trials={RUN_JOBS}"], RUN_JOBS)


def check_sweep_jobs(app: str, plan: SweepPlan) -> None:
    """Every job of the plan composes, resolves and passes the apps' start-up check (``validate``)."""
    from omegaconf import OmegaConf

    from tracking_rl.experiment.validate import validate

    with app_composer(app) as compose:
        for job in plan.jobs:
            try:
                cfg = compose(plan.hydra + job)
                OmegaConf.to_container(cfg, resolve=True)
                validate(cfg)
            except Exception as e:  # noqa: BLE001  (the job and its error, whatever it is)
                raise AssertionError(f"job {shlex.join(job)} of the sweep does not compose: "
                                     f"{type(e).__name__}: {e}") from e


# ---------------------------------------------------------------------------------------------------------------
# Artefacts the placeholders stand for, made once per test run on first use
# ---------------------------------------------------------------------------------------------------------------


def _run(args: list[str], cwd: Path, timeout: float = 900) -> subprocess.CompletedProcess:
    env = dict(os.environ, HYDRA_FULL_ERROR="1")
    return apps.run([sys.executable, *args], cwd=cwd, env=env, capture_output=True, text=True,
                    timeout=timeout, check=False)


def command_args(cmd: str) -> list[str]:
    """What a case runs for the command ``cmd`` (placeholders resolved), after ``python``: its words, then
    its budget."""
    return shlex.split(cmd)[1:] + BUDGETS[budget_key(cmd)] + extra_budget(cmd)


#: commands that make an artefact: the artefact is made by running the command as its case would (its words
#: and budget, in a fresh directory), and the case checks that run instead of training the same thing again
COMMAND_ARTEFACTS = {
    "python -m tracking_rl.train experiment=ibvs_td3": "ibvs_td3_run",
    "python -m tracking_rl.train experiment=mot_dddqn": "mot_run",
    "python -m tracking_rl.perception_train": "perception_run",
}
VISDRONE_DETECTIONS = "data/visdrone_detections"
RUN_RECORD = "readme_case.json"  # beside a command artefact's outputs/: its command, exit status and output


def _app(base: Path, args: list[str]) -> None:
    proc = _run(args, base)
    (base / RUN_RECORD).write_text(json.dumps({"args": args, "returncode": proc.returncode, "stdout": proc.stdout,
                                               "stderr": proc.stderr}))
    assert proc.returncode == 0, f"artefact: python {shlex.join(args)} failed:\n{proc.stderr[-4000:]}"


def _new_dir(base: Path, parent: str, make) -> str:
    before = set((base / parent).glob("*")) if (base / parent).is_dir() else set()
    make()
    new = sorted(set((base / parent).glob("*")) - before)
    assert len(new) == 1, f"artefact: expected one new directory in {base / parent}, found {new}"
    return str(new[0].relative_to(base))


def _command_of(artefact: str) -> str:
    return next(cmd for cmd, name in COMMAND_ARTEFACTS.items() if name == artefact)


class Artefacts:
    """Each artefact is made in a directory of its own, ``root/<name>`` (its base), at a path relative to it, the
    path the README's placeholder names; ``install`` copies it into a case's directory at the same path.

    ``root`` is shared by pytest-xdist's workers: the first worker to need an artefact makes it, holding
    ``<name>.lock``, and records it in ``<name>.json``; the others wait on the lock and use it."""

    def __init__(self, root: Path):
        self.root = root
        self.paths: dict[str, tuple[Path, str]] = {}

    def path(self, name: str) -> tuple[Path, str]:
        """``(base, relative path)`` of the artefact ``name``, made if no worker has made it yet."""
        if name not in self.paths:
            self.root.mkdir(parents=True, exist_ok=True)
            record = self.root / f"{name}.json"
            with open(self.root / f"{name}.lock", "w") as lock:
                fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file closes
                if not record.is_file():
                    base = self.root / name
                    shutil.rmtree(base, ignore_errors=True)  # what an earlier, failed attempt left
                    base.mkdir()
                    made = getattr(self, "make_" + name)(base)
                    base, rel = made if isinstance(made, tuple) else (base, made)
                    record.write_text(json.dumps({"base": str(base), "rel": rel}))
                info = json.loads(record.read_text())
            self.paths[name] = (Path(info["base"]), info["rel"])
        return self.paths[name]

    def install(self, name: str, cwd: Path) -> str:
        base, rel = self.path(name)
        src, dst = base / rel, cwd / rel
        if not dst.exists():
            dst.parent.mkdir(parents=True, exist_ok=True)
            (shutil.copytree if src.is_dir() else shutil.copy2)(src, dst)
        return rel

    def command_run(self, cmd: str) -> tuple[dict, Path]:
        """The run of the command ``cmd`` that made its artefact: its record, and the directory it ran in."""
        base, _ = self.path(COMMAND_ARTEFACTS[cmd])
        return json.loads((base / RUN_RECORD).read_text()), base

    # -- runs -----------------------------------------------------------------------------------------------
    def make_ibvs_td3_run(self, base: Path) -> str:
        """``outputs/train/<run>``: experiment=ibvs_td3 on TINY (the resume line continues it with that budget)."""
        return _new_dir(base, "outputs/train", lambda: _app(base, command_args(_command_of("ibvs_td3_run"))))

    def make_mot_run(self, base: Path) -> str:
        return _new_dir(base, "outputs/train", lambda: _app(base, command_args(_command_of("mot_run"))))

    def make_sweep(self, base: Path) -> str:
        return _new_dir(base, "outputs/sweeps",
                        lambda: _app(base, ["-m", "tracking_rl.train", "-m", "algo=dqn", "seed=0,1", *TINY]))

    def make_perception_run(self, base: Path) -> str:
        rel = _new_dir(base, "outputs/perception_train",
                       lambda: _app(base, command_args(_command_of("perception_run"))))
        assert (base / rel / "nano.pt").is_file()
        return rel

    # -- data sets ------------------------------------------------------------------------------------------
    def make_visdrone(self, base: Path) -> str:
        """VisDrone2019-MOT layout: simulated table4 sequences as annotations/<seq>.txt, frames in sequences/<seq>/,
        and their noisy detections as a directory of MOTChallenge <seq>.txt files (``visdrone_detections``)."""
        import cv2
        import numpy as np

        from tracking_rl.tasks.gymnasium import compose_config
        from tracking_rl.data.mot import write_mot_det
        from tracking_rl.data.tracks import Tracks
        from tracking_rl.data.visdrone import write_visdrone
        from tracking_rl.mot.sources import simulated

        cfg = compose_config(["experiment=mot_dddqn", *MOT])
        root, dets = base / "data" / "visdrone", base / VISDRONE_DETECTIONS
        dets.mkdir(parents=True)
        for split, first in (("VisDrone2019-MOT-train", 0), ("VisDrone2019-MOT-val", 50)):
            (root / split / "annotations").mkdir(parents=True)
            for k in range(2):
                seq = simulated(cfg, first + k)
                gt, n = seq.gt, len(seq.gt)
                cat = np.where(np.arange(n) % 7 == 0, 5, 4)  # vans and cars, both scored
                region = Tracks(frame=[1], id=[-1], xywh=[[0, 0, 50, 50]], score=[0], category=[0])
                rows = Tracks(frame=np.r_[gt.frame, region.frame], id=np.r_[gt.id, region.id],
                              xywh=np.r_[gt.xywh, region.xywh], score=np.r_[np.ones(n), region.score],
                              category=np.r_[cat, region.category])
                name = f"uav{first + k:07d}_00000_v"
                write_visdrone(root / split / "annotations" / f"{name}.txt", rows)
                write_mot_det(dets / f"{name}.txt", seq.detections)
                frames = root / split / "sequences" / name
                frames.mkdir(parents=True)
                blank = np.zeros((seq.height, seq.width, 3), np.uint8)
                for f in range(1, seq.num_frames + 1):
                    cv2.imwrite(str(frames / f"{f:07d}.jpg"), blank)
        return str(root.relative_to(base))

    def make_visdrone_detections(self, base: Path) -> tuple[Path, str]:
        """Made with ``visdrone``, in its directory."""
        return self.path("visdrone")[0], VISDRONE_DETECTIONS

    def make_mot17(self, base: Path) -> str:
        """MOTChallenge layout, train/ and test/: rendered frames in img1/, their boxes as gt.txt and det.txt
        (so ``data.detections=det`` and ``data.detections=detector`` both have what they read)."""
        import cv2
        import numpy as np

        from tracking_rl.data.mot import (
            SeqInfo,
            write_mot_det,
            write_mot_gt,
            write_seqinfo,
        )
        from tracking_rl.data.tracks import Tracks
        from tracking_rl.perception.dataset import render_dataset

        ds = render_dataset(6, 128, 128, seed=4242, targets=(2, 4), occluders=0)
        root = base / "data" / "mot17"
        for split in ("train", "test"):
            seq_dir = root / split / "REND-01"
            for sub in ("img1", "gt", "det"):
                (seq_dir / sub).mkdir(parents=True)
            write_seqinfo(seq_dir / "seqinfo.ini", SeqInfo(name="REND-01", frame_rate=10.0, seq_length=6,
                                                           im_width=128, im_height=128))
            rows = []
            for k in range(6):
                img = ds.images[k].permute(1, 2, 0).numpy()[:, :, ::-1]
                cv2.imwrite(str(seq_dir / "img1" / f"{k + 1:06d}.jpg"), img, [cv2.IMWRITE_JPEG_QUALITY, 98])
                for j in range(int(ds.offsets[k]), int(ds.offsets[k + 1])):
                    x1, y1, x2, y2 = ds.boxes[j].tolist()
                    rows.append((k + 1, j + 1, x1, y1, x2 - x1, y2 - y1))
            r = np.array(rows, np.float64)
            ones = np.ones(len(r))
            write_mot_gt(seq_dir / "gt" / "gt.txt", Tracks(frame=r[:, 0], id=r[:, 1], xywh=r[:, 2:6], score=ones,
                                                          category=ones, visibility=ones))
            write_mot_det(seq_dir / "det" / "det.txt", Tracks(frame=r[:, 0], id=-ones, xywh=r[:, 2:6], score=0.9 * ones))
        return str(root.relative_to(base))

    def make_yolo_weights(self, base: Path) -> str:
        """Your own YOLOv8 weights: an untrained yolov8n-seg built from its YAML (nothing downloaded)."""
        os.environ.setdefault("YOLO_OFFLINE", "1")
        from ultralytics import YOLO

        path = base / "data" / "yolo" / "best.pt"
        path.parent.mkdir(parents=True)
        YOLO("yolov8n-seg.yaml").save(str(path))
        return str(path.relative_to(base))


@pytest.fixture(scope="module")
def artefacts(tmp_path_factory):
    if os.environ.get("PYTEST_XDIST_WORKER"):  # one directory for all the workers of this run (their basetemp's parent)
        return Artefacts(tmp_path_factory.getbasetemp().parent / "readme-artefacts")
    return Artefacts(tmp_path_factory.mktemp("readme-artefacts"))


# ---------------------------------------------------------------------------------------------------------------
# Tests
# ---------------------------------------------------------------------------------------------------------------


def test_the_readme_command_list_and_its_tables_are_complete():
    assert README in PAGES and len(PAGES) > 1 and all(p.is_relative_to(DOCS) for p in PAGES[1:])
    assert set(PAGES[1:]) == set(DOCS.rglob("*.md")), "a docs page whose commands are not read"
    every_fenced, every_inline = set(), set()
    for page in PAGES:  # each page: every mention of python -m tracking_rl parsed as a command (or an abbreviation)
        text = page.read_text()
        fenced, mentions = fenced_commands(text)
        assert len(fenced) >= mentions, f"{page.name}: {mentions} mentions of python -m tracking_rl, {len(fenced)} read"
        inline, abbreviated, inline_mentions = inline_commands(text)
        assert len(inline) + len(abbreviated) >= inline_mentions, f"{page.name}: an inline mention not parsed"
        every_fenced.update(fenced)
        every_inline.update(inline)
    assert fenced_commands(README.read_text())[0], "the README shows no command"
    assert all(c.startswith("python -m tracking_rl") and c.split()[2] in {a for a, _ in BUDGETS} for c in COMMANDS)
    assert set(COMMANDS) == every_fenced | every_inline and len(COMMANDS) == len(set(COMMANDS))
    # every command's placeholders are in the table, and every table row serves some command
    used_placeholders, used_budgets, used_extra, used_skips = set(), set(), set(), set()
    for cmd in COMMANDS:
        resolved, rows = resolve(cmd)
        assert not UNRESOLVED.search(re.sub(r"\{\w+\}", "", resolved)), f"unresolved placeholder in {cmd!r}"
        used_placeholders.update(rows)
        key = budget_key(cmd)
        assert key in BUDGETS, f"no budget for {key} ({cmd!r})"
        used_budgets.add(key)
        used_extra.update(k for k in EXTRA_BUDGETS if k in cmd.split())
        used_skips.update(k for k in SKIPS if k in cmd.split())
    assert used_placeholders == set(range(len(PLACEHOLDERS))), \
        f"unused PLACEHOLDERS rows: {[PLACEHOLDERS[i] for i in set(range(len(PLACEHOLDERS))) - used_placeholders]}"
    assert used_budgets == set(BUDGETS), f"unused BUDGETS: {set(BUDGETS) - used_budgets}"
    assert used_extra == set(EXTRA_BUDGETS), f"unused EXTRA_BUDGETS: {set(EXTRA_BUDGETS) - used_extra}"
    assert used_skips == set(SKIPS), f"unused SKIPS: {set(SKIPS) - used_skips}"
    assert set(PRODUCTS) == {a for a, _ in BUDGETS}
    assert set(COMMAND_ARTEFACTS) <= set(COMMANDS), f"not commands of a page: {set(COMMAND_ARTEFACTS) - set(COMMANDS)}"
    assert all(not resolve(cmd)[1] and not skip_reason(cmd) for cmd in COMMAND_ARTEFACTS)


def test_a_sweep_plan_composes_every_job_and_runs_run_jobs_of_them():
    """sweep_plan on the two sweepers: Hydra's grid (experiment params first, the command line's last value of a
    key winning) and an Optuna study."""
    plan = sweep_plan("tracking_rl.train", ["experiment=mot_algos", "seed=0,1", "hydra/launcher=parallel", "algo.gamma=0.9"])
    assert plan.sweeper == "basic" and plan.hydra == ["hydra/launcher=parallel"] and len(plan.jobs) == 3 * 2
    assert plan.jobs[0] == ["algo=dqn", "seed=0", "experiment=mot_algos", "algo.gamma=0.9"]
    assert plan.restrict == [f"algo={','.join(['dqn', 'ddqn', 'dddqn'][:RUN_JOBS])}", "seed=0"] and plan.runs == RUN_JOBS
    plan = sweep_plan("tracking_rl.train", ["experiment=tune_ddpg", "preset=ideal"])
    assert plan.sweeper == "optuna" and plan.restrict == [f"hydra.sweeper.n_trials={RUN_JOBS}"]
    # the first point, then each other gamma and each other interval end, one key at a time
    assert len(plan.jobs) == 1 + 2 + 1 + 1 + 1 and "algo.actor_lr=0.001" in plan.jobs[3]
    assert plan.jobs[0][:2] == ["algo.gamma=0.9", "algo.actor_lr=0.0001"]


ERROR_LINE = re.compile(r"^(error: |[\w.]*(Error|Exception)\b)")


def first_error(stderr: str) -> str | None:
    """The app's own ``error: ...`` line, else the first exception line of the traceback."""
    lines = stderr.splitlines()
    for line in lines:
        if line.startswith("error: "):
            return line
    return next((line for line in lines if ERROR_LINE.match(line)), lines[-1] if lines else None)


def _files(cwd: Path) -> dict[Path, int]:
    return {p: p.stat().st_mtime_ns for p in cwd.rglob("*") if p.is_file()}


def _case(cmd: str):
    """The SLURM command runs on the worker that holds the cluster (tests/slurm_cluster.py)."""
    marks = [pytest.mark.xdist_group(slurm.XDIST_GROUP)] if "hydra/launcher=slurm" in cmd.split() else []
    return pytest.param(cmd, marks=marks, id=cmd)


@pytest.mark.parametrize("cmd", [_case(cmd) for cmd in COMMANDS])
def test_readme_command_runs_as_written(cmd, artefacts, tmp_path, request, monkeypatch):
    reason = skip_reason(cmd)
    if reason:
        pytest.skip(reason)
    app = app_of(cmd)
    if cmd in COMMAND_ARTEFACTS:  # made an artefact, as this case would run it: check that run
        record, cwd = artefacts.command_run(cmd)
        assert record["args"] == command_args(cmd)
        proc = subprocess.CompletedProcess(record["args"], record["returncode"], record["stdout"], record["stderr"])
        check_case(app, record["args"], proc, sorted(p for p in cwd.rglob("*") if p.is_file()), seconds=None)
        return
    if "hydra/launcher=slurm" in cmd.split():  # sbatch, squeue, sacct: the fixture's cluster (its partition: cpu)
        request.getfixturevalue("slurm_cluster").use(monkeypatch)
    template, _ = resolve(cmd)
    names = re.findall(r"\{(\w+)\}", template)
    paths = {name: artefacts.install(name, tmp_path) for name in names}
    for name, path in paths.items():
        template = template.replace("{" + name + "}", path)
    args = shlex.split(template)[1:] + BUDGETS[budget_key(cmd)] + extra_budget(cmd)  # "python" dropped: ours runs it
    runs = None
    if "-m" in args[2:]:  # a multirun (args[:2] is "-m <app>"): every job composes, RUN_JOBS of them run
        plan = sweep_plan(app, [a for a in args[2:] if a != "-m"])
        check_sweep_jobs(app, plan)
        args += plan.restrict
        runs = plan.runs
    before = _files(tmp_path)
    t0 = time.time()
    proc = _run(args, tmp_path)
    seconds = time.time() - t0
    after = _files(tmp_path)
    made = sorted(p for p, t in after.items() if before.get(p) != t)
    check_case(app, args, proc, made, seconds, runs)


def check_case(app: str, args: list[str], proc: subprocess.CompletedProcess, made: list[Path],
               seconds: float | None, runs: int | None = None) -> None:
    """The case's command exited 0, left its product (one per job run, for a sweep) and, for train, no warning."""
    shown = "python " + shlex.join(args)
    took = f" after {seconds:.0f} s" if seconds is not None else ""
    assert proc.returncode == 0, (f"{shown}\nexited {proc.returncode}{took}; first error line: "
                                  f"{first_error(proc.stderr)!r}; stderr tail:\n"
                                  f"{proc.stderr[-4000:]}\nstdout tail:\n{proc.stdout[-1500:]}")
    product = PRODUCTS[app]
    if product is None:
        # bench: the whole of stdout is one JSON object, its train section's training logs notwithstanding
        assert isinstance(json.loads(proc.stdout), dict), f"{shown}\nstdout is not one JSON object"
    else:
        produced = [p for p in made if p.name == product]
        if runs is not None:
            assert len(produced) == runs, f"{shown}\nexpected {runs} jobs with {product}, found {produced}"
        else:
            assert produced, f"{shown}\nleft no new {product}; files written: {[str(p) for p in made][:30]}"
    if app == "tracking_rl.train":
        warnings = [line for line in (proc.stdout + proc.stderr).splitlines() if WARNING.search(line)]
        assert not warnings, f"{shown}\nwarnings in the log:\n" + "\n".join(warnings[:20])
