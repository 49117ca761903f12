"""Stored policies: rebuild a trained agent from a checkpoint, and merge an evaluation's overrides into the
config it was trained with (the evaluation apps' shared part); build a classical controller for a task."""
from __future__ import annotations

import contextlib
import logging
from pathlib import Path
from typing import Iterator

from hydra.core.default_element import ConfigDefault, GroupDefault
from hydra.core.global_hydra import GlobalHydra
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.initialize import get_gh_backup, initialize_config_dir, restore_gh_from_backup
from omegaconf import DictConfig, ListConfig, OmegaConf, open_dict

from tracking_rl.agents import classical, dodge_kf, make_agent
from tracking_rl.core.config import ConfigError
from tracking_rl.experiment import checkpoint as ckpt
from tracking_rl.tasks import make_env
from tracking_rl.tasks.gymnasium import CONFIG_DIR

log = logging.getLogger("tracking_rl.evaluate")

#: keys of the command line that say where and how to evaluate, not what was trained
EVAL_ONLY = ("checkpoint", "policy", "overwrite")
#: what marks a directory as holding an evaluation already (a failed attempt may be retried in place)
EVAL_OUTPUTS = ("eval.json", "videos")
#: the sections that define the trained agent: always the checkpoint's (a command line that changes them is refused)
AGENT_SECTIONS = ("algo", "buffer", "tuned")
#: the key that names an option of each agent section
_AGENT_NAME = {"algo": "algo.name", "buffer": "buffer.kind", "tuned": "tuned"}


def _leaves(node, prefix: str = ""):
    """The dotted keys of the values (not the dicts) below ``node``; an empty dict is a value."""
    if isinstance(node, DictConfig) and not node._is_none() and len(node) > 0:
        for key in node.keys():
            yield from _leaves(node._get_node(key), f"{prefix}.{key}" if prefix else str(key))
    else:
        yield prefix


def written_by(repo, group: str, option: str) -> tuple[list[str], list[str]]:
    """What the group option ``group=option`` writes into a composed config: ``(keys, nodes)``, the dotted keys of
    its values and the nodes it replaces whole. An option in its group's own package (``algo=td3``) replaces that
    node; a ``_global_`` one (``preset=``, ``ablate=``, ``experiment=``) writes its values where they stand, and what
    the groups and configs of its defaults list write (``override /algo: dddqn``, ``- mot_dddqn``)."""
    result = repo.load_config(f"{group}/{option}")
    if result is None:  # Hydra composed it, so this is only reached for an option that is not a file
        raise ConfigError(f"{group}: no option {option!r} in conf/{group}/")
    package = result.header.get("package")
    package = group.replace("/", ".") if package in (None, "_group_") else package
    package = package.replace("_group_", group.replace("/", ".")).replace("_name_", option)
    package = package.removeprefix("_global_").lstrip(".")
    if package:
        return [], [package]
    keys, nodes = [k for k in _leaves(result.config) if k], []
    for default in result.defaults_list or []:
        if isinstance(default, GroupDefault):
            sub = default.group.lstrip("/") if default.group.startswith("/") else f"{group}/{default.group}"
            options = default.value if isinstance(default.value, (list, ListConfig)) else [default.value]
        elif isinstance(default, ConfigDefault) and not default.is_self():
            path = default.path.lstrip("/") if default.path.startswith("/") else f"{group}/{default.path}"
            sub, _, name = path.rpartition("/")
            options = [name]
        else:
            continue
        if sub == "hydra" or sub.startswith(("hydra/", "schema/")):
            continue  # the launcher / sweeper, not the job's config; a schema only types the keys
        for name in options:
            if name is not None and "${" not in str(name):
                more_keys, more_nodes = written_by(repo, sub, str(name))
                keys += more_keys
                nodes += more_nodes
    return keys, nodes


def _plain(value):
    return OmegaConf.to_container(value, resolve=True) if isinstance(value, (DictConfig, ListConfig)) else value


@contextlib.contextmanager
def config_repository() -> Iterator:
    """Hydra's repository of config groups: the running app's, or (a library call outside any app) one read from
    the project's ``conf/`` for the block's duration, Hydra left as it was found."""
    if GlobalHydra.instance().is_initialized():
        yield GlobalHydra.instance().config_loader().repository
        return
    backup = get_gh_backup()
    try:
        with initialize_config_dir(version_base="1.3", config_dir=str(CONFIG_DIR)):
            yield GlobalHydra.instance().config_loader().repository
    finally:
        restore_gh_from_backup(backup)


def merged_config(saved: dict, current: DictConfig, overrides: list[str], checkpoint: str | Path = "the checkpoint"
                  ) -> DictConfig:
    """The checkpoint's config with every key that ``overrides`` (the evaluation's command line, without
    ``EVAL_ONLY``) sets taken from ``current`` (that command line's composed config): a ``key=value`` sets its key;
    a group option every key and node it writes (``written_by``), so ``preset=realistic`` evaluates on the whole
    realistic preset. The agent's sections (``AGENT_SECTIONS``) stay the checkpoint's: a command line that changes
    them is a ``ConfigError`` (``algo=dddqn`` on a TD3 checkpoint), a group option's values there are left out
    (``preset=realistic``'s tuned TD3 settings)."""
    with config_repository() as repo:
        explicit, from_groups, nodes = _written(repo, overrides)
    return _merge(OmegaConf.create(saved), current, explicit, from_groups, nodes, checkpoint)


def _written(repo, overrides: list[str]) -> tuple[list[str], list[str], list[str]]:
    """The keys the command line sets itself, those its group options set, and the group nodes they choose."""
    explicit, from_groups, nodes = [], [], []
    for override in OverridesParser.create().parse_overrides(overrides):
        key = override.key_or_group
        if key == "hydra" or key.startswith("hydra.") or key.startswith("hydra/"):
            continue
        if repo.group_exists(key):
            value = override.value()
            for name in value if isinstance(value, list) else [value]:
                if name is not None:
                    more_keys, more_nodes = written_by(repo, key, str(name))
                    from_groups += more_keys
                    nodes += more_nodes
        else:
            explicit.append(key)
    return explicit, from_groups, nodes


def _merge(cfg: DictConfig, current: DictConfig, explicit: list[str], from_groups: list[str], nodes: list[str],
           checkpoint) -> DictConfig:
    """``cfg`` (the checkpoint's) with those keys and nodes taken from ``current``; the agent's sections kept."""
    with open_dict(cfg):
        for key in nodes:
            section = key.split(".")[0]
            if section in AGENT_SECTIONS:
                name_key = _AGENT_NAME[section]
                trained, given = OmegaConf.select(cfg, name_key), OmegaConf.select(current, name_key)
                if trained != given:
                    raise ConfigError(f"{section}: {checkpoint} was trained with {section}={trained}; {section} cannot "
                                      f"change at evaluation, got {section}={given}")
                continue
            OmegaConf.update(cfg, key, _plain(OmegaConf.select(current, key)), merge=False, force_add=True)
        for key in explicit:
            value = _plain(OmegaConf.select(current, key))
            if key.split(".")[0] in AGENT_SECTIONS:
                trained = _plain(OmegaConf.select(cfg, key))
                if trained != value:
                    raise ConfigError(f"{key}: {checkpoint} was trained with {key}={trained!r}; the agent's settings "
                                      f"cannot change at evaluation, got {value!r}")
                continue
            OmegaConf.update(cfg, key, value, merge=False, force_add=True)
        kept = sorted({k for k in from_groups if k.split(".")[0] in AGENT_SECTIONS})
        for key in from_groups:
            if key.split(".")[0] not in AGENT_SECTIONS:
                OmegaConf.update(cfg, key, _plain(OmegaConf.select(current, key)), merge=False, force_add=True)
        if kept:
            log.info("the agent's settings stay the checkpoint's (not the command line's groups'): %s", ", ".join(kept))
        cfg.checkpoint = current.checkpoint
    return cfg


def _changes(old, new, prefix: str):
    """``(key, old, new)`` for each dotted key below ``prefix`` whose value differs between two plain configs."""
    if isinstance(old, dict) and isinstance(new, dict):
        for key in sorted(set(old) | set(new), key=str):
            yield from _changes(old.get(key), new.get(key), f"{prefix}.{key}")
    elif old != new:
        yield prefix, old, new


def load_agent(path: str | Path, cfg: DictConfig | None = None, payload: dict | None = None):
    """Rebuild the agent stored at ``path`` (a ``last.pt`` or ``final.pt``; ``payload`` if already loaded)
    and return ``(agent, cfg)``."""
    payload = ckpt.load(path) if payload is None else payload
    cfg = cfg if cfg is not None else OmegaConf.create(payload["config"])
    env = make_env(cfg, num_envs=1)
    agent = make_agent(cfg.algo, env)
    state = payload["agent"]
    try:
        agent.load_policy_state_dict(state)
    except (RuntimeError, KeyError) as err:  # torch lists every key: name the first mismatch only
        lines = [ln.strip() for ln in str(err).splitlines() if ln.strip()]
        first = next((ln for ln in lines if ln.startswith(("size mismatch", "Missing key", "Unexpected key"))),
                     lines[0] if lines else repr(err))
        changed = [f"{key} ({was} -> {now})" for key, was, now in _changes(payload["config"].get("task") or {},
                                                                         _plain(cfg.task), "task")]
        cause = (f"this evaluation changes {', '.join(changed)}" if changed
                 else f"its networks differ from this config's ({first[:300]})")
        raise ValueError(f"checkpoint: {path} does not fit algo={cfg.algo.name} on task={cfg.task.name}: {cause}; "
                         "evaluate with the observation it was trained with") from err
    env.close()
    return agent, cfg


def classical_policy(cfg: DictConfig, task):
    """``policy=pid | ibvs | dodge_kf`` for ``task`` (built with ``classical.action_adapter``): hands a one-env copy
    of its simulator to ``tracking_rl.agents.classical.classical_policy`` (``dodge_kf``:
    ``tracking_rl.agents.dodge_kf.dodge_kf_policy``), which reads what the law needs from it."""
    env = task.make_env(num_envs=1)
    if cfg.policy in dodge_kf.POLICIES:
        policy = dodge_kf.dodge_kf_policy(cfg, env.base_env)
    else:
        policy = classical.classical_policy(cfg.policy, cfg, env.base_env)
    env.close()
    return policy
