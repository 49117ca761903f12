"""Typed simulator configuration, built from a Hydra/OmegaConf node or a plain dict.

Unknown keys and out-of-range values raise ``ConfigError`` naming the full key (``env.uav.v_max_xy``) and
what was expected; nothing is silently clamped.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, Mapping

from omegaconf import OmegaConf

from envs.dynamics import MOTION_MODELS, UAV_MODELS
from tracking_rl.core import schema as S
from tracking_rl.core.config import ConfigError
from tracking_rl.geometry.camera import Camera


def requirement(prefix: str):
    """``need(cond, key, expected, value)``: raise ``ConfigError("<prefix>.<key>: expected ..., got ...")`` unless
    ``cond`` (the validators' one check)."""
    def need(cond: bool, key: str, expected: str, value: Any) -> None:
        if not cond:
            raise ConfigError(f"{prefix}.{key}: expected {expected}, got {value!r}")

    return need


#: the UAV's, the targets' and the occluders' keys and defaults are the config schema's (one source); pairs arrive as
#: tuples (``_sim_value``). Occluders: horizontal discs (table tops) between the ground and the camera. With
#: ``placement="path"`` disc ``k`` lies on the tracked target's initial motion (``p0 + v t_k + a t_k^2 / 2``, ``t_k``
#: drawn in ``path_time`` seconds) shifted sideways by up to ``lateral`` radii, so that the target meets it;
#: ``"uniform"`` draws centres in a square of half-size ``spread`` metres around the target's start. With
#: ``clear_at_reset`` a disc whose shadow would cover the tracked target at reset is pushed away from it along the
#: line joining them, just far enough; without it a target may start hidden. A scene without an ``occluders``
#: section has none (``num = 0``).
UAVConfig = S.UAVConfig
TargetConfig = S.TargetsConfig
OccluderConfig = S.OccludersConfig
WindConfig = S.WindConfig
RandomizeConfig = S.RandomizeConfig
DropoutRanges = S.DropoutRanges


OCCLUDER_PLACEMENTS = ("path", "uniform")


@dataclass
class SimConfig:
    num_envs: int = 1
    dt: float = 0.1
    max_steps: int = 150
    device: str = "cpu"
    uav: UAVConfig = field(default_factory=UAVConfig)
    wind: WindConfig = field(default_factory=WindConfig)
    camera: Camera = field(default_factory=Camera)
    targets: TargetConfig = field(default_factory=TargetConfig)
    occluders: OccluderConfig = field(default_factory=lambda: OccluderConfig(num=0))
    randomize: RandomizeConfig = field(default_factory=RandomizeConfig)

    @property
    def randomized(self) -> bool:
        """Whether any ``randomize`` range is set (all null: the fixed values, no extra draws)."""
        r = self.randomize
        return any(v is not None for v in (r.attitude_tau, r.wind_speed, r.gust_std, r.latency, r.dropout.p_enter,
                                           r.dropout.p_exit, r.dropout.miss_bad))

    def validate(self, prefix: str = "env") -> "SimConfig":
        need = requirement(prefix)

        need(isinstance(self.num_envs, int) and self.num_envs >= 1, "num_envs", "an integer >= 1", self.num_envs)
        need(self.dt > 0, "dt", "a positive time step in seconds", self.dt)
        need(isinstance(self.max_steps, int) and self.max_steps >= 1, "max_steps", "an integer >= 1", self.max_steps)
        u = self.uav
        for k in ("v_max_xy", "v_max_z"):
            need(getattr(u, k) > 0, f"uav.{k}", "a positive speed (m/s)", getattr(u, k))
        need(u.tau >= 0, "uav.tau", "a lag time constant >= 0 (s)", u.tau)
        need(0 < u.z_min < u.z_max, "uav.z_min/z_max", "0 < z_min < z_max", (u.z_min, u.z_max))
        lo, hi = u.init_altitude
        need(u.z_min <= lo <= hi <= u.z_max, "uav.init_altitude", f"a range inside [z_min, z_max] = [{u.z_min}, {u.z_max}]", u.init_altitude)
        need(0 <= u.init_offset < 1, "uav.init_offset", "a fraction of the half-image in [0, 1)", u.init_offset)
        need(u.model in UAV_MODELS, "uav.model", f"one of {' | '.join(UAV_MODELS)}", u.model)
        need(_is_int(u.action_latency) and u.action_latency >= 0, "uav.action_latency", "an integer >= 0",
             u.action_latency)
        need(u.drag >= 0, "uav.drag", "a linear drag coefficient >= 0 (1/s)", u.drag)
        need(u.vel_gain > 0, "uav.vel_gain", "a positive velocity-loop gain (1/s)", u.vel_gain)
        need(u.attitude_tau >= 0, "uav.attitude_tau", "an attitude time constant >= 0 (s)", u.attitude_tau)
        need(0 < u.tilt_max_deg < 90, "uav.tilt_max_deg", "a tilt limit in (0, 90) degrees", u.tilt_max_deg)
        need(u.thrust_max_g >= 1, "uav.thrust_max_g", "a thrust-to-weight ratio >= 1 (the UAV must hover)",
             u.thrust_max_g)
        need(u.yaw_rate_max > 0, "uav.yaw_rate_max", "a positive yaw rate limit (rad/s)", u.yaw_rate_max)
        w = self.wind
        need(len(w.mean) == 2 and all(math.isfinite(x) for x in w.mean), "wind.mean",
             "a finite (east, north) pair in m/s", w.mean)
        need(w.gust_std >= 0, "wind.gust_std", "a gust standard deviation >= 0 (m/s)", w.gust_std)
        need(w.gust_tau > 0, "wind.gust_tau", "a positive gust correlation time (s)", w.gust_tau)
        t = self.targets
        need(isinstance(t.num, int) and t.num >= 1, "targets.num", "an integer >= 1", t.num)
        need(t.motion in MOTION_MODELS + ("mixed",), "targets.motion", f"one of {MOTION_MODELS + ('mixed',)}", t.motion)
        need(0 <= t.speed[0] <= t.speed[1] <= t.speed_max, "targets.speed", f"a range 0 <= lo <= hi <= speed_max={t.speed_max}", t.speed)
        need(0 <= t.turn_prob <= 1, "targets.turn_prob", "a probability in [0, 1]", t.turn_prob)
        need(0 <= t.stop_prob <= 1, "targets.stop_prob", "a probability in [0, 1]", t.stop_prob)
        need(t.stop_mean_s >= self.dt, "targets.stop_mean_s",
             f"a mean stop duration >= dt={self.dt} s (the restart probability dt / stop_mean_s is at most 1)",
             t.stop_mean_s)
        need(0 < t.length[0] <= t.length[1], "targets.length", "a positive range (m)", t.length)
        need(0 < t.width[0] <= t.width[1], "targets.width", "a positive range (m)", t.width)
        need(t.num_classes >= 1, "targets.num_classes", "an integer >= 1", t.num_classes)
        need(t.arena_half > 0, "targets.arena_half", "a positive half-size (m)", t.arena_half)
        o = self.occluders
        need(isinstance(o.num, int) and o.num >= 0, "occluders.num", "an integer >= 0", o.num)
        need(0 < o.radius[0] <= o.radius[1], "occluders.radius", "a positive range (m)", o.radius)
        need(0 < o.height[0] <= o.height[1], "occluders.height", "a positive range (m)", o.height)
        need(
            o.num == 0 or o.height[1] < u.z_min, "occluders.height",
            f"heights below the lowest camera altitude uav.z_min={u.z_min} m (a camera at or below a disc has no "
            "defined line of sight over it)", o.height,
        )
        need(o.placement in OCCLUDER_PLACEMENTS, "occluders.placement", f"one of {OCCLUDER_PLACEMENTS}", o.placement)
        need(0 <= o.path_time[0] <= o.path_time[1], "occluders.path_time", "a range 0 <= lo <= hi (s)", o.path_time)
        need(o.lateral >= 0, "occluders.lateral", "a sideways offset >= 0 (in radii)", o.lateral)
        need(o.spread > 0, "occluders.spread", "a positive half-size (m)", o.spread)
        self._validate_randomize(need, prefix)
        return self

    def _validate_randomize(self, need, prefix: str) -> None:
        """``randomize``'s ranges: ``[low, high]`` with ``low <= high`` inside each parameter's own domain."""
        r, d = self.randomize, self.randomize.dropout
        _range(need, "randomize.attitude_tau", r.attitude_tau, "values >= 0 (s)", 0.0)
        need(r.attitude_tau is None or self.uav.model == "quadrotor", "randomize.attitude_tau",
             f"null with {prefix}.uav.model={self.uav.model} (only the quadrotor has an attitude lag)", r.attitude_tau)
        _range(need, "randomize.wind_speed", r.wind_speed, "speeds >= 0 (m/s)", 0.0)
        _range(need, "randomize.gust_std", r.gust_std, "standard deviations >= 0 (m/s)", 0.0)
        need(r.latency is None or (isinstance(r.latency, (list, tuple)) and all(_is_int(k) for k in r.latency)),
             "randomize.latency", "[low, high] integers >= 0 (frames) with low <= high", r.latency)
        _range(need, "randomize.latency", r.latency, "integers >= 0 (frames)", 0)
        _range(need, "randomize.dropout.p_enter", d.p_enter, "probabilities in [0, 1]", 0.0, 1.0)
        _range(need, "randomize.dropout.p_exit", d.p_exit, "probabilities in (0, 1] (a bad spell must end)", 0.0, 1.0,
               open_low=True)
        _range(need, "randomize.dropout.miss_bad", d.miss_bad, "probabilities in [0, 1]", 0.0, 1.0)


def _range(need, key: str, value, what: str, lo: float, hi: float = math.inf, open_low: bool = False) -> None:
    """``value`` is null or a ``[low, high]`` pair with ``lo <= low <= high <= hi`` (``lo < low``: ``open_low``)."""
    if value is None:
        return
    expected = f"[low, high] with low <= high, {what}"
    ok = isinstance(value, (list, tuple)) and len(value) == 2 and all(
        isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in value)
    need(ok, key, expected, value)
    low, high = value
    need((lo < low if open_low else lo <= low) and low <= high <= hi, key, expected, list(value))


def _is_int(x) -> bool:
    return isinstance(x, int) and not isinstance(x, bool)


def build_dataclass(cls, node: Mapping[str, Any] | None, prefix: str, convert=None):
    """``cls(**node)`` for a (nested) mapping, with ``ConfigError`` naming ``<prefix>.<key>``: a key ``cls`` has
    no field for, a non-mapping node, or a ``ValueError`` of ``cls``. A field whose default is a dataclass
    (``field(default_factory=SubConfig)``, or any factory of a ``SubConfig``) is built from its sub-mapping the same
    way; every other value goes
    through ``convert(cls, key, value, full_key)`` when given (the caller's parsing of pairs, types ...).
    ``None`` gives ``cls()``; a ``cls`` instance is returned as it is."""
    if node is None:
        return cls()
    if dataclasses.is_dataclass(node):
        return node
    if not isinstance(node, Mapping):
        raise ConfigError(f"{prefix}: expected a mapping of {cls.__name__} fields, got {type(node).__name__}")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    kwargs = {}
    for key, value in node.items():
        full = f"{prefix}.{key}"
        if key not in fields:
            raise ConfigError(f"{full}: unknown key; expected one of {sorted(fields)}")
        factory = fields[key].default_factory
        sub = factory() if factory is not dataclasses.MISSING else None
        if dataclasses.is_dataclass(sub):
            value = build_dataclass(type(sub), value, full, convert)
        elif convert is not None:
            value = convert(cls, key, value, full)
        kwargs[key] = value
    try:
        return cls(**kwargs)
    except ValueError as err:
        # a message that names the key under this section (``camera.mount: ...`` for prefix ``env.camera``) is given
        # the full key (``env.camera.mount: ...``)
        head, _, last = prefix.rpartition(".")
        if head and str(err).startswith(f"{last}."):
            raise ConfigError(f"{head}.{err}") from err
        raise ConfigError(f"{prefix}: {err}") from err


def as_container(node):
    """An OmegaConf node as a plain container (other values unchanged)."""
    if node is not None and hasattr(node, "items") and not isinstance(node, dict):
        return OmegaConf.to_container(node, resolve=True)
    return node


def _sim_value(cls, key: str, value, full: str):
    """``SimConfig`` values: a tuple-typed field is a pair of numbers (``[low, high]``; ``wind.mean``: a vector)."""
    f = next(f for f in dataclasses.fields(cls) if f.name == key)
    if value is None and "Optional" in str(f.type):  # a randomize range left off
        return None
    if isinstance(f.default, tuple) or "tuple" in str(f.type) or "List[float]" in str(f.type):
        pair = "an [east, north] pair (m/s)" if cls is WindConfig else "a [low, high] pair"
        try:
            value = tuple(float(x) for x in value)
        except (TypeError, ValueError) as err:
            raise ConfigError(f"{full}: expected {pair}, got {value!r}") from err
        if len(value) != 2:
            raise ConfigError(f"{full}: expected {pair}, got {value!r}")
    return value


def sim_config(node: Mapping[str, Any] | SimConfig | None = None, prefix: str = "env") -> SimConfig:
    """Build and validate a ``SimConfig`` from a (possibly nested) mapping."""
    if isinstance(node, SimConfig):
        return node.validate(prefix)
    return build_dataclass(SimConfig, as_container(node), prefix, _sim_value).validate(prefix)
