"""``hydra.callbacks.study._target_: tracking_rl.experiment.studies.ResumeStudy``: an Optuna sweep whose study
continues where a killed sweep stopped (the ``tune_*`` agent experiments).

Hydra's Optuna sweeper loads an existing study (``load_if_exists``) but then runs ``hydra.sweeper.n_trials``
*more* trials, and a trial killed with its sweep stays ``RUNNING`` in the storage for ever. Before the sweeper is
made (``on_multirun_start``), with an RDB storage (``hydra.sweeper.storage``, for example
``sqlite:///outputs/studies/tune_td3_realistic.db``) this callback

* creates the directory of a ``sqlite:///`` database file;
* holds ``<db>.lock`` (``flock``, until the sweep ends or its process dies), so two sweeps never write one study;
* refuses to continue a study with other overrides than those it was started with (kept in the study's user
  attribute ``overrides``; an error naming ``hydra.sweeper.study_name``): trials of another frame budget or preset
  are not comparable (``progress`` and ``logger``, which change no number, are left out of the comparison);
* marks the trials left ``RUNNING`` by a killed sweep as ``FAIL`` (with the system attribute ``KILLED``): they
  never reported, and they run again;
* makes ``n_trials`` the study's total: the sweep runs only the trials the study still lacks (complete, pruned
  and failed trials count as spent budget, killed ones do not). Rerunning the same command continues a killed
  sweep; rerunning a finished one runs no trial and writes its ``optimization_results.yaml`` again;
* seeds the continued study's sampler with ``hydra.sweeper.sampler.seed`` plus the number of trials the study
  already holds. Re-seeded with the seed alone, the sampler would draw its random start-up suggestions again from
  the beginning and repeat the trials already run (deterministic training then scores them identically: budget
  spent twice on one setting). The suggestions are reproducible per launch (the seed and the study's history fix
  them), not those an uninterrupted sweep would have made.

Each launch writes its own sweep directory (``hydra.sweep.dir``), whose job directories start again at 0.
"""
from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf, open_dict

from tracking_rl.core import atomic
from tracking_rl.core.config import ConfigError
from tracking_rl.core.rundir import RunDirInUse, RunLock

log = logging.getLogger(__name__)

SQLITE = "sqlite:///"
OVERRIDES = "overrides"  # the study's user attribute: the task overrides it was started with
KILLED = "tracking_rl:killed"  # a trial's system attribute: left running by a killed sweep, so not spent budget
#: overrides that change how a run looks, not what it computes: a study continues whatever they are
COSMETIC = ("progress", "logger", "logger.backend")


def sqlite_path(storage: str) -> Path | None:
    """The database file of a ``sqlite:///`` URL (relative to the working directory), else ``None``."""
    if not storage.startswith(SQLITE) or storage[len(SQLITE):] in ("", ":memory:"):
        return None
    return Path(storage[len(SQLITE):])


def spent_trials(study) -> int:
    """The trials of ``study`` that finished (complete, pruned or failed, but not killed), after marking those
    left running by a killed sweep as failed and killed."""
    from optuna.trial import TrialState  # lazy: optuna is the optional `sweep` extra

    spent = 0
    for trial in study.get_trials(deepcopy=False):
        if trial.state == TrialState.RUNNING:
            study._storage.set_trial_system_attr(trial._trial_id, KILLED, True)  # before: a finished trial is frozen
            study._storage.set_trial_state(trial._trial_id, TrialState.FAIL)  # never reported: runs again
            log.warning("study %s: trial %d was left running by a killed sweep; marked failed", study.study_name,
                        trial.number)
        elif trial.state in (TrialState.COMPLETE, TrialState.PRUNED, TrialState.FAIL) and \
                not trial.system_attrs.get(KILLED):
            spent += 1
    return spent


def check_overrides(study, overrides: list[str], storage: str) -> None:
    """A study continues only with the task overrides it was started with (module docstring)."""
    def relevant(items) -> list[str]:
        return sorted(str(a) for a in items if str(a).lstrip("+~").split("=", 1)[0] not in COSMETIC)

    given = relevant(overrides)
    kept = study.user_attrs.get(OVERRIDES)
    if kept is None:
        study.set_user_attr(OVERRIDES, given)
    elif relevant(kept) != given:
        raise ConfigError(f"hydra.sweeper.study_name: study {study.study_name!r} in {storage} was started with the "
                          f"overrides {list(kept)}, this sweep has {given}; rerun it with those to continue it, or "
                          "name a new study (hydra.sweeper.study_name=...)")


class ResumeStudy(Callback):
    """The Hydra callback of the module docstring."""

    def __init__(self) -> None:
        self.lock: RunLock | None = None

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        # Hydra turns a callback's exception into a warning and sweeps on: a bad study ends the sweep here instead,
        # as tracking_rl.core.errors.user_errors ends an app (one line, status 2)
        try:
            self._prepare(config)
        except ConfigError as err:
            print(f"error: {err}", file=sys.stderr, flush=True)
            raise SystemExit(2) from None

    def _prepare(self, config: DictConfig) -> None:
        import optuna  # lazy: optuna is the optional `sweep` extra

        sweeper = config.hydra.sweeper
        storage, name = sweeper.get("storage"), sweeper.get("study_name")
        if not storage:
            return
        if not isinstance(storage, str) or not name:
            raise ConfigError("hydra.sweeper.storage: expected an RDB URL (e.g. sqlite:///outputs/studies/NAME.db) "
                              f"with hydra.sweeper.study_name set, got storage={storage!r}, study_name={name!r}")
        db = sqlite_path(storage)
        lock_dir, lock_name = (db.parent, db.name + ".lock") if db is not None else (Path("outputs/studies"),
                                                                                     f"{name}.lock")
        lock = RunLock(lock_dir, name=lock_name)
        try:
            lock.acquire()  # creates the database's directory too
        except RunDirInUse:
            raise ConfigError(f"hydra.sweeper.storage: study {name!r} in {storage} is being run by another sweep "
                              f"(lock {lock.path}); wait for it to end") from None
        self.lock = lock
        direction = sweeper.direction
        directions = [str(d) for d in direction] if not isinstance(direction, str) else [str(direction)]
        study = optuna.create_study(study_name=name, storage=storage, directions=directions, load_if_exists=True)
        check_overrides(study, list(config.hydra.overrides.task), storage)
        total = int(sweeper.n_trials)
        spent = spent_trials(study)
        left = max(0, total - spent)
        log.info("study %s: %d of %d trials done, %d to run", name, min(spent, total), total, left)
        held = len(study.get_trials(deepcopy=False))
        with open_dict(sweeper):
            sweeper.n_trials = left
            if held and sweeper.get("sampler") is not None and sweeper.sampler.get("seed") is not None:
                sweeper.sampler.seed = int(sweeper.sampler.seed) + held  # no repeat of the start-up trials
        # the sweeper writes optimization_results.yaml there even when it launches nothing
        Path(config.hydra.sweep.dir).mkdir(parents=True, exist_ok=True)

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        if self.lock is not None:
            self.lock.release()
            self.lock = None


def tuned_yaml(study, storage: str) -> str:
    """``conf/tuned/<task>_<algo>_<buffer>_<preset>.yaml`` from ``study``'s best trial: its parameters as a
    ``# @package _global_`` config, and ``tuned:`` naming the study and the trial (the reports' ``tuned`` column)."""
    from optuna.trial import TrialState  # lazy: optuna is the optional `sweep` extra

    done = [t for t in study.get_trials(deepcopy=False) if t.state == TrialState.COMPLETE]
    if not done:
        raise ConfigError(f"{storage}: study {study.study_name!r} has no complete trial to export")
    best = study.best_trial
    tree = OmegaConf.create({"tuned": f"{study.study_name}/trial_{best.number}"})
    for key, value in sorted(best.params.items()):
        OmegaConf.update(tree, key, value, force_add=True)
    head = (f"# @package _global_\n"
            f"# The best of the {len(done)} complete trials of study {study.study_name} ({storage}): trial "
            f"{best.number}, {study.direction.name.lower()}d objective {best.value:.6g} on the validation episodes.\n"
            f"# The study's overrides: {' '.join(study.user_attrs.get(OVERRIDES, [])) or '(not recorded)'}\n"
            f"# Written by: python -m tracking_rl.experiment.studies {storage} --out <this file>\n")
    return head + OmegaConf.to_yaml(tree)


def main(argv: list[str] | None = None) -> int:
    """``python -m tracking_rl.experiment.studies STORAGE [--study NAME] [--out FILE]``: the study's best trial as
    a ``conf/tuned/`` file, printed or written to a new FILE (an existing one is never replaced)."""
    import optuna  # lazy: optuna is the optional `sweep` extra

    parser = argparse.ArgumentParser(prog="python -m tracking_rl.experiment.studies", description=main.__doc__)
    parser.add_argument("storage", help="the study's RDB URL, e.g. sqlite:///outputs/studies/tune_td3_realistic.db")
    parser.add_argument("--study", help="the study's name (default: the database's only study)")
    parser.add_argument("--out", type=Path, help="write the config here (a new file) instead of printing it")
    args = parser.parse_args(argv)
    try:
        db = sqlite_path(args.storage)
        if db is not None and not db.is_file():
            raise ConfigError(f"{args.storage}: expected an existing study database, got no file {db}")
        names = [s.study_name for s in optuna.get_all_study_summaries(args.storage)]
        name = args.study or (names[0] if len(names) == 1 else None)
        if name not in names:
            raise ConfigError(f"--study: expected one of the studies in {args.storage}, {names}, got {args.study!r}")
        text = tuned_yaml(optuna.load_study(study_name=name, storage=args.storage), args.storage)
        if args.out is None:
            print(text, end="")
        elif args.out.exists():
            raise ConfigError(f"--out: {args.out} exists; it is never replaced (delete it first, or name another)")
        else:
            atomic.write_text(args.out, text)
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
