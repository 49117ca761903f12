"""One source of defaults: the schema (tracking_rl/core/schema.py) is the only place a config default is written.

* A component of the library (a dataclass, a class's constructor, a function) whose defaulted parameters share at
  least two names with one schema node takes those values from that node: it may not give any of them a default
  of its own (it takes them as required arguments, or is, or derives from, the schema's dataclass). A ``None``
  default (the caller decides) is not a value and does not count.
* The code reads no schema key with a fallback: no ``.get("key", <value>)`` and no ``OmegaConf.select(...,
  default=<value>)`` on a key of the schema.
* A conf/ file holds only what its option changes: no value equal to the schema's default of the same key in the
  option's own schema node (conf/config.yaml against ``Config``; each group option against the schema its
  defaults list names).
"""
from __future__ import annotations

import ast
import dataclasses
import importlib
import inspect
import pkgutil
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]

#: names that say what a call's data is (an image's size, a class count), not a config value: a component is not
#: paired with a schema node by these alone
DATA_NAMES = {"width", "height", "num_classes"}

#: components whose defaults still repeat a schema node's: (qualified name, node) -> the shared names. The test
#: fails when one gains a name, and when an entry is stale (the duplicate resolved: remove it here)
KNOWN = {
    # the simulator built from a plain dict: one environment unless told (the schema's env.num_envs is training's 8)
    ("envs.config.SimConfig", "EnvConfig"): ["dt", "max_steps", "num_envs"],
    # frozen (a non-frozen schema class cannot be its base); test_config_schema pins its defaults to the schema's
    ("tracking_rl.geometry.camera.Camera", "CameraConfig"):
        ["height", "hfov_deg", "mount", "pitch_deg", "roll_deg", "width", "yaw_deg"],
    # the benchmark's own synthetic scene (tracking_rl.bench), not task.detector
    ("tracking_rl.bench.synthetic.synthetic_detections", "MOTDetector"): ["clutter", "jitter"],
    # predictors are also built off-config (perception_evaluate, the benchmark, the tests); perception= passes all
    ("tracking_rl.perception.classical_predictor.ClassicalPredictor", "UltralyticsPerception"):
        ["mask_size", "max_det", "segment"],
    ("tracking_rl.perception.nano_predictor.NanoPredictor", "UltralyticsPerception"):
        ["conf", "iou", "mask_size", "max_det", "segment"],
    ("tracking_rl.perception.ultralytics_adapter.UltralyticsPredictor", "UltralyticsPerception"):
        ["conf", "device", "iou", "mask_size", "max_det", "segment"],
    ("tracking_rl.transforms.render.RenderTransform", "RenderConfig"):
        ["background", "brightness_jitter", "noise_std", "target_texture"],
    # perception_evaluate's held-out sets call it with their own ranges; perception_train passes data.*
    ("tracking_rl.perception.dataset.render_dataset", "PerceptionTrainData"):
        ["altitude", "min_visible_px", "occluders", "targets"],
}

#: ``.get("key", value)`` calls on data that is not a config node although its key is also a schema key:
#: (file, key) -> what the data is
NOT_CONFIG = {
    ("tracking_rl/transforms/sensing.py", "p_enter"): "the dict of the randomize ranges that are set (absent: none)",
    ("tracking_rl/perception/dataset.py", "num_classes"): "a rendered data set's metadata (older files lack it)",
    ("tracking_rl/perception_evaluate.py", "render"): "a held-out set's results (eval.json), not its config",
    ("tracking_rl/perception_evaluate.py", "fuse"): "a held-out set's results (eval.json), not its config",
}


def _schema_nodes():
    from tracking_rl.core import schema as S

    return {name: cls for name, cls in vars(S).items()
            if inspect.isclass(cls) and dataclasses.is_dataclass(cls) and cls.__module__ == S.__name__}


def _library_modules():
    import envs
    import tracking_rl

    mods = []
    for pkg in (tracking_rl, envs):
        for info in pkgutil.walk_packages(pkg.__path__, pkg.__name__ + "."):
            if info.name == "tracking_rl.core.schema" or info.name.endswith(".__main__"):  # __main__ runs its app
                continue
            try:
                mods.append(importlib.import_module(info.name))
            except ImportError:  # an optional extra that is not installed
                continue
    return mods


def _field_default(f):
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return dataclasses.MISSING


def _own_defaults(obj) -> dict:
    """The defaults ``obj`` itself writes: a dataclass's fields annotated in its own body, else the parameters of
    the function (or of the class's ``__init__``)."""
    if inspect.isclass(obj) and dataclasses.is_dataclass(obj):
        own = obj.__dict__.get("__annotations__", {})
        out = {f.name: _field_default(f) for f in dataclasses.fields(obj) if f.name in own}
        # a nested section (a dataclass default) is checked as its own class
        return {k: v for k, v in out.items()
                if v is not dataclasses.MISSING and v is not None and not dataclasses.is_dataclass(v)}
    fn = obj.__dict__.get("__init__") if inspect.isclass(obj) else obj
    if fn is None or not callable(fn):
        return {}
    try:
        params = inspect.signature(fn).parameters.values()
    except (TypeError, ValueError):
        return {}
    return {p.name: p.default for p in params if p.default is not inspect.Parameter.empty and p.default is not None}


def _components():
    """(qualified name, own defaults) of every public class, function and method of the library."""
    seen, out = set(), []
    for mod in _library_modules():
        for name, obj in vars(mod).items():
            if name.startswith("_") or getattr(obj, "__module__", None) != mod.__name__:
                continue
            objs = [(name, obj)]
            if inspect.isclass(obj):
                objs += [(f"{name}.{k}", v) for k, v in vars(obj).items()
                         if inspect.isfunction(v) and not k.startswith("_")]
                objs += [(f"{name}.{k}", v.__func__) for k, v in vars(obj).items()
                         if isinstance(v, (classmethod, staticmethod)) and not k.startswith("_")]
            for qual, o in objs:
                if id(o) in seen or not (inspect.isclass(o) or inspect.isfunction(o)):
                    continue
                seen.add(id(o))
                defaults = _own_defaults(o)
                if defaults:
                    out.append((f"{mod.__name__}.{qual}", defaults))
    return out


def duplicated_defaults() -> dict:
    """(component, schema node) -> the names whose default both write."""
    nodes = {n: {f.name for f in dataclasses.fields(c)} for n, c in _schema_nodes().items()}
    found = {}
    for qual, defaults in _components():
        names = set(defaults) - DATA_NAMES
        best = max(nodes, key=lambda n: (len(names & nodes[n]), n))
        if len(names & nodes[best]) >= 2:
            found[(qual, best)] = sorted(set(defaults) & nodes[best])
    return found


def test_no_default_is_written_twice():
    found = duplicated_defaults()
    new = {k: v for k, v in found.items() if k not in KNOWN or set(v) - set(KNOWN[k])}
    assert new == {}, ("defaults written both in the schema and in a component (pass them as required arguments, "
                       "or use the schema's dataclass): " + "; ".join(f"{q} ~ schema {n}: {v}"
                                                                         for (q, n), v in sorted(new.items())))
    stale = sorted(set(KNOWN) - set(found))
    assert stale == [], f"resolved: remove them from KNOWN: {stale}"


def _schema_keys() -> set:
    return {f.name for c in _schema_nodes().values() for f in dataclasses.fields(c)}


def _fallbacks(path: Path):
    """``(line, key)`` of each ``x.get("key", value)`` and ``OmegaConf.select(x, "a.key", default=value)`` with a
    value other than None."""
    tree = ast.parse(path.read_text(), str(path))
    for node in ast.walk(tree):
        if not isinstance(node, ast.Call) or not isinstance(node.func, ast.Attribute):
            continue
        args = node.args
        if node.func.attr == "get" and len(args) == 2 and isinstance(args[0], ast.Constant) \
                and isinstance(args[0].value, str):
            default = args[1]
            key = args[0].value
        elif node.func.attr == "select" and len(args) == 2 and isinstance(args[1], ast.Constant) \
                and isinstance(args[1].value, str):
            default = next((k.value for k in node.keywords if k.arg == "default"), None)
            key = args[1].value.rsplit(".", 1)[-1]
        else:
            continue
        if default is None or (isinstance(default, ast.Constant) and default.value is None):
            continue
        yield node.lineno, key


def schema_key_fallbacks() -> list:
    keys, out = _schema_keys(), []
    for path in sorted([*ROOT.glob("tracking_rl/**/*.py"), *ROOT.glob("envs/**/*.py")]):
        rel = path.relative_to(ROOT).as_posix()
        for line, key in _fallbacks(path):
            if key in keys and (rel, key) not in NOT_CONFIG:
                out.append(f"{rel}:{line}: {key}")
    return out


def test_no_schema_key_is_read_with_a_fallback():
    assert schema_key_fallbacks() == [], "read the key itself: the schema gives every config its default"


# ---------------------------------------------------------------------------------------------------- conf/
def _schema_defaults(cls) -> dict:
    """The schema node as a nested dict of its defaults (MISSING values left out)."""
    from omegaconf import OmegaConf

    node = OmegaConf.structured(cls)
    return OmegaConf.to_container(node, resolve=False, throw_on_missing=False)


def _restated(values: dict, defaults: dict, prefix: str = "") -> list:
    out = []
    for key, value in values.items():
        if key in ("defaults", "hydra") or key not in defaults:
            continue
        default = defaults[key]
        if isinstance(value, dict) and isinstance(default, dict):
            out += _restated(value, default, f"{prefix}{key}.")
        elif value == default and not (isinstance(value, bool) ^ isinstance(default, bool)) and value != "???":
            out.append(f"{prefix}{key}: {value!r}")
    return out


def _option_schema(doc: dict):
    """The schema node an option's defaults list names first (``/schema/<group>/<name>@...``), or None."""
    from tracking_rl.core import schema as S

    stored = {f"/schema/{g}/{n}": node for g, n, node in S.GROUP_SCHEMAS}
    for entry in doc.get("defaults") or ():
        name = entry if isinstance(entry, str) else None
        if name and name.split("@")[0] in stored:
            return stored[name.split("@")[0]], name.partition("@")[2]
    return None, None


def conf_restatements() -> dict:
    """conf file -> its keys whose value is the schema's default: conf/config.yaml (``Config``) and every group
    option whose defaults list starts from a schema node (task, scene, perception, algo, buffer, logger, data)."""
    from tracking_rl.core import schema as S

    found = {}
    doc = yaml.safe_load((ROOT / "conf/config.yaml").read_text())
    found["conf/config.yaml"] = _restated(doc, _schema_defaults(S.Config))
    doc = yaml.safe_load((ROOT / "conf/perception_train.yaml").read_text())
    found["conf/perception_train.yaml"] = _restated(doc, _schema_defaults(S.PerceptionTrainConfig))
    for path in sorted(ROOT.glob("conf/*/*.yaml")):
        doc = yaml.safe_load(path.read_text()) or {}
        node, package = _option_schema(doc)
        if node is None:
            continue
        values = doc.get(package, {}) if package and package != "_here_" else doc
        found[path.relative_to(ROOT).as_posix()] = _restated(values, _schema_defaults(node))
    return {k: v for k, v in found.items() if v}


def test_conf_files_hold_only_what_an_option_changes():
    assert conf_restatements() == {}, "the schema's default: leave the key out of the file"


def test_the_checks_can_fail():
    """Each check finds a duplicate planted where it looks."""
    from dataclasses import dataclass

    @dataclass
    class Planted:  # the schema's FuseConfig keys with defaults of their own
        mode: str = "box"
        weight: float = 0.5
        mask_threshold: float = 0.5

    nodes = {n: {f.name for f in dataclasses.fields(c)} for n, c in _schema_nodes().items()}
    names = set(_own_defaults(Planted)) - DATA_NAMES
    assert max(nodes, key=lambda n: len(names & nodes[n])) == "FuseConfig"
    from tracking_rl.core import schema as S

    assert _restated({"mot": {"width": 1280, "height": 700}}, _schema_defaults(S.MOTScene)) == ["mot.width: 1280"]
    planted = ROOT / "tests" / "_planted_fallback.py"
    try:
        planted.write_text('cfg = {}\nn = cfg.get("video", 0)\nt = OmegaConf.select(cfg, "eval.visible_threshold", '
                           'default=0.5)\nm = cfg.get("video", None)\n')
        assert list(_fallbacks(planted)) == [(2, "video"), (3, "visible_threshold")]
    finally:
        planted.unlink()


@pytest.mark.parametrize("overrides", [[], ["task=mot"], ["task=mot", "scene=mot_crowd"], ["preset=realistic"]])
def test_the_schema_types_the_scene_mot_and_controller_nodes(overrides):
    """scene.mot is a typed node (MOTSceneParams) and the classical controllers' gains compose from the schema."""
    from omegaconf import OmegaConf

    from tracking_rl.core import schema as S
    from tracking_rl.tasks.gymnasium import compose_config

    cfg = compose_config(overrides)
    if "task=mot" in overrides:
        assert OmegaConf.get_type(cfg.scene.mot) is S.MOTSceneParams
    assert OmegaConf.get_type(cfg.controller.pid) is S.PIDController
