"""Validated, frozen parameter objects for one simulation, with TOML in and out.

One frozen dataclass per component (world, swarm, controller, comm, vision, run limits),
each checked on construction; :class:`SimConfig` groups them. Values follow
``SPEC.md``; the two profiles (``paper``, the default, and ``original``) differ only in
the named switches of SPEC §9, each of which can be set on its own:

=====================  ==================  ==========================
switch                 paper               original
=====================  ==================  ==========================
comm.alpha             0.12 1/m            0.1039 1/m
swarm.speed            0.6 m/s             0.605 m/s
swarm.pause_before_turn 0 s                0.275 s
controller.broadcast_rule  "paper"         "original"
controller.escape_run  "every_bump"        "homing_or_abandon"
comm.noise_form        "paper"             "original"
controller.home_when_none_left  False      True
vision.fov_wrap_bug    False               True
=====================  ==================  ==========================

Stable keys. A configuration's key (:meth:`SimConfig.key`, the basis of every run's seed and
ledger entry) is the SHA-256 of its canonical JSON. So that a section can grow without moving
the keys of configurations that already exist, every field added after the first keys were
made is declared with :func:`added_field`: it is left out of :meth:`SimConfig.to_dict` (and
so of the key) while its value equals the default it was introduced with. Changing such a
default is therefore a key change and must never be done; give the field a new name instead.
A registered controller's section holds its ``kind`` and its own fields only, so registering
one moves no other configuration's key.

Plug-in kinds. ``controller.kind``, ``comm.noise_form`` and ``vision.detector`` are checked
against the registries of :mod:`swarmforage.core.registry`; this module imports neither the
controllers nor the models and registers nothing. A controller section is an instance of its
kind's config class (:func:`controller_config_class`); the built-ins' classes live beside their
controllers, in the numba-free ``controllers/repatt_config.py``, ``random_walk_config.py`` and
``route_config.py`` (``config.RepAttConfig`` etc. still resolve, through the registry).

Legacy serialisation of the built-in controllers. RepAtt, Random Walk and route following
each have their own class with their own fields (``RepAttConfig``, ``RandomWalkConfig``,
``RouteConfig``, all with the committed-motion fields of :class:`CommittedMotionConfig`). Keys were made when they shared one class, so their sections
serialise that class's field set, :data:`LEGACY_CONTROLLER_FIELDS`: a field of the set that a
built-in does not own is a *legacy field* — accepted and checked on input, kept apart in the
section's ``legacy`` tuple (values that differ from the old default), ignored by the
controller, written back by :meth:`SimConfig.to_dict` (its old default when not given); a
change of ``kind`` between built-ins carries the whole section, as the shared class did.
Every existing configuration therefore keeps its JSON and key byte for byte.
:func:`ControllerConfig` is the pre-redesign constructor (it builds the kind's class).

The study's notations parse both ways: gains ``A4m100d-R1m10d`` (:func:`parse_gains`,
:func:`format_gains`) and comm ``N100-Q40`` (:func:`parse_comm`, :func:`format_comm`).
"""

from __future__ import annotations

import hashlib
import json
import math
import numbers
import re
import tomllib
from dataclasses import dataclass, field, fields, is_dataclass
from pathlib import Path
from typing import Any

import tomli_w

from .core.errors import ConfigError
from .core.registry import CONTROLLERS as _CONTROLLERS, DETECTORS as _DETECTORS, NOISE_FORMS as _NOISE_FORMS

__all__ = [
    "ConfigError",
    "WorldConfig",
    "SwarmConfig",
    "ControllerConfig",
    "CommittedMotionConfig",
    "RepAttConfig",
    "RandomWalkConfig",
    "RouteConfig",
    "LEGACY_CONTROLLER_FIELDS",
    "legacy_gains",
    "CommConfig",
    "VisionConfig",
    "RunLimits",
    "SimConfig",
    "PROFILES",
    "CONTROLLERS",
    "parse_gains",
    "format_gains",
    "parse_comm",
    "format_comm",
    "profile_defaults",
    "added_field",
    "controller_config_class",
    "stationary_p_s",
    "MOTION_FIELDS",
    "check_number",
    "check_int",
    "check_choice",
    "check_bool",
]


PROFILES = ("paper", "original")
CONTROLLERS = ("rw", "repatt", "alns")  # the built-in kinds (the registry: core.registry.CONTROLLERS)
BROADCAST_RULES = ("paper", "original")
ESCAPE_RUNS = ("every_bump", "homing_or_abandon")
VISION_RATES_HZ = (40.0, 20.0, 10.0, 8.0, 5.0, 4.0, 2.0, 1.0)


# --------------------------------------------------------------------------- checks
def _check_number(name: str, value: Any, lo: float | None = None, hi: float | None = None,
                  lo_open: bool = False, hi_open: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(name, value, "must be a finite number")
    if lo is not None and (value < lo or (lo_open and value == lo)):
        raise ConfigError(name, value, _range_text(lo, hi, lo_open, hi_open))
    if hi is not None and (value > hi or (hi_open and value == hi)):
        raise ConfigError(name, value, _range_text(lo, hi, lo_open, hi_open))
    return float(value)


def _range_text(lo, hi, lo_open, hi_open) -> str:
    if hi is None:
        return f"must be {'>' if lo_open else '>='} {lo:g}"
    if lo is None:
        return f"must be {'<' if hi_open else '<='} {hi:g}"
    return f"must be in {'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"


def _check_int(name: str, value: Any, lo: int | None = None, hi: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        if isinstance(value, float) and value.is_integer():
            value = int(value)
        else:
            raise ConfigError(name, value, "must be an integer")
    if not -2**63 <= value < 2**63:
        raise ConfigError(name, value, "must be an integer that fits in 64 bits")
    if lo is not None and value < lo:
        raise ConfigError(name, value, f"must be an integer >= {lo}")
    if hi is not None and value > hi:
        raise ConfigError(name, value, f"must be an integer <= {hi}")
    return int(value)


def _check_choice(name: str, value: Any, choices: tuple) -> Any:
    if value not in choices:
        raise ConfigError(name, value, "must be one of " + ", ".join(map(str, choices)))
    return value


def _check_bool(name: str, value: Any) -> bool:
    if not isinstance(value, bool):
        raise ConfigError(name, value, "must be true or false")
    return value


def _points(name: str, value: Any, width: int) -> tuple[tuple[float, ...], ...]:
    """A list of points, each a list of ``width`` finite numbers (targets x, y; starts x, y, yaw)."""
    what = "[x, y]" if width == 2 else "[x, y, yaw]"
    if isinstance(value, (str, bytes, dict)) or not hasattr(value, "__iter__"):
        raise ConfigError(name, value, f"must be a list of points {what}")
    out = []
    for k, p in enumerate(value):
        if isinstance(p, (str, bytes, dict)) or not hasattr(p, "__iter__") or len(p := tuple(p)) != width or not all(
                isinstance(v, numbers.Real) and not isinstance(v, bool) and math.isfinite(v) for v in p):
            raise ConfigError(f"{name}[{k}]", p, f"must be a point {what} of finite numbers")
        out.append(tuple(float(v) for v in p))
    return tuple(out)


def _set(obj, name, value):
    object.__setattr__(obj, name, value)


def _check_world_geometry(world, swarm) -> None:
    from .worlds import check_world  # worlds imports this module's ConfigError

    check_world(world, swarm)


#: metadata key of fields declared with :func:`added_field`
ADDED = "swarmforage_added"


def added_field(default, **kwargs):
    """A dataclass field added after keys existed: left out of ``to_dict``/``key`` while it equals ``default``.

    Declare every new field of a config section this way (module docstring, "Stable keys").
    """
    return field(default=default, metadata={ADDED: True}, **kwargs)


def _serialised_fields(section) -> dict[str, Any]:
    """The fields of one section as they enter ``to_dict`` and the key: ``None`` and unchanged added fields left out."""
    out = {}
    for f in fields(section):
        v = getattr(section, f.name)
        if f.metadata.get(LEGACY):  # a built-in controller: the legacy field set, own fields or not
            legacy = dict(v)
            for name, default in LEGACY_CONTROLLER_FIELDS.items():
                if not hasattr(section, name) and legacy.get(name, default) is not None:
                    out[name] = legacy.get(name, default)
            continue
        if v is None:
            continue
        if f.metadata.get(ADDED) and v == f.default:
            continue
        if isinstance(v, tuple):
            v = [list(p) for p in v]
        elif is_dataclass(v):  # a sub-table: a registered detector's own fields
            v = _serialised_fields(v)
        out[f.name] = v
    return out


# --------------------------------------------------------------------------- notations
_GAINS_RE = re.compile(r"^A(\d+(?:\.\d+)?)m(\d+(?:\.\d+)?)d-R(\d+(?:\.\d+)?)m(\d+(?:\.\d+)?)d$")
_COMM_RE = re.compile(r"^N(\d+(?:\.\d+)?)-Q(\d+)$")


def _num_text(x: float) -> str:
    return str(int(x)) if float(x).is_integer() else repr(float(x))


def parse_gains(text: str) -> tuple[float, float, float, float]:
    """Parse the study's gain notation ``A{a_m}m{a_d}d-R{r_m}m{r_d}d`` into ``(a_m, a_d, r_m, r_d)``."""
    m = _GAINS_RE.match(str(text).strip())
    if not m:
        raise ConfigError("gains", text, "must look like A4m100d-R1m10d (A{a_m}m{a_d}d-R{r_m}m{r_d}d, each >= 1)")
    a_m, a_d, r_m, r_d = (float(g) for g in m.groups())
    for name, v in (("a_m", a_m), ("a_d", a_d), ("r_m", r_m), ("r_d", r_d)):
        if v < 1:
            raise ConfigError(f"gains.{name}", v, "must be >= 1")
    return a_m, a_d, r_m, r_d


def format_gains(a_m: float, a_d: float, r_m: float, r_d: float) -> str:
    """Inverse of :func:`parse_gains`."""
    return f"A{_num_text(a_m)}m{_num_text(a_d)}d-R{_num_text(r_m)}m{_num_text(r_d)}d"


def parse_comm(text: str) -> tuple[float, int]:
    """Parse ``N{x%}-Q{y}`` into ``(noise_level, queue)``; ``N100-Q40`` -> ``(1.0, 40)``."""
    m = _COMM_RE.match(str(text).strip())
    if not m:
        raise ConfigError("comm", text, "must look like N100-Q40 (N{noise %}-Q{queue size >= 1})")
    noise = float(m.group(1)) / 100.0
    queue = int(m.group(2))
    if queue < 1:
        raise ConfigError("comm.queue", queue, "must be an integer >= 1")
    return noise, queue


def format_comm(noise: float, queue: int) -> str:
    """Inverse of :func:`parse_comm`."""
    pct = round(noise * 100.0, 9)
    return f"N{_num_text(pct)}-Q{int(queue)}"


# --------------------------------------------------------------------------- components
@dataclass(frozen=True)
class WorldConfig:
    """Arena and target layout.

    Attributes
    ----------
    name : registry name (``One50m`` …) or ``"custom"``.
    arena_side : L, m; walls at ±L/2.
    targets : ``None`` to generate from the world's rule (SPEC §1) with ``layout_seed``,
        or the explicit target coordinates ``((x, y), ...)`` in m (a loaded CSV).
    starts : ``None`` for the ring formation of SPEC §1, or explicit poses
        ``((x, y, yaw), ...)`` in m, m, rad (one per robot).
    layout_seed : seed of the layout generator (the same for the 50 m and 100 m twins).
    nest_radius : m, the solid disc of the nest at the origin (SPEC §1).
    home_radius : m, a robot is home when its centre is this close to the origin.
    pick_radius : m, a target this close to a robot's centre, and in front, is grabbed.
    pick_half_angle_deg : deg, "in front": heading error below this.
    """

    name: str = "One50m"
    arena_side: float | None = None
    targets: tuple[tuple[float, float], ...] | None = None
    starts: tuple[tuple[float, float, float], ...] | None = None
    layout_seed: int = 2018
    nest_radius: float = added_field(0.45)
    home_radius: float = added_field(1.0)
    pick_radius: float = added_field(0.25)
    pick_half_angle_deg: float = added_field(30.0)

    def __post_init__(self):
        from .worlds import WORLDS  # registry lives with the layout rules

        if self.name != "custom" and self.name not in WORLDS:
            raise ConfigError("world.name", self.name, "must be one of " + ", ".join(WORLDS) + " or custom")
        if self.name == "custom" and self.targets is None:
            raise ConfigError("world.targets", None, "a custom world needs explicit targets")
        if self.arena_side is None:
            side = WORLDS[self.name].arena_side if self.name in WORLDS else None
            if side is None:
                raise ConfigError("world.arena_side", None, "a custom world needs arena_side (m)")
            _set(self, "arena_side", float(side))
        _set(self, "arena_side", _check_number("world.arena_side", self.arena_side, 2.0, None, lo_open=False))
        _check_int("world.layout_seed", self.layout_seed, 0)
        if self.targets is not None:
            pts = tuple((float(x), float(y)) for x, y in self.targets)
            if len(pts) == 0:
                raise ConfigError("world.targets", "[]", "must hold at least one target")
            half = self.arena_side / 2
            for k, (x, y) in enumerate(pts):
                if not (math.isfinite(x) and math.isfinite(y)) or abs(x) > half or abs(y) > half:
                    raise ConfigError(f"world.targets[{k}]", (x, y), f"must be finite and inside the arena [-{half:g}, {half:g}]^2")
            _set(self, "targets", pts)
        if self.starts is not None:
            poses = tuple((float(x), float(y), float(h)) for x, y, h in self.starts)
            _set(self, "starts", poses)
        _set(self, "nest_radius", _check_number("world.nest_radius", self.nest_radius, 0.0, self.arena_side / 2))
        _set(self, "home_radius", _check_number("world.home_radius", self.home_radius, 0.0, self.arena_side / 2,
                                                lo_open=True))
        _set(self, "pick_radius", _check_number("world.pick_radius", self.pick_radius, 0.0, 100.0, lo_open=True))
        _set(self, "pick_half_angle_deg", _check_number("world.pick_half_angle_deg", self.pick_half_angle_deg,
                                                        0.0, 180.0, lo_open=True))


@dataclass(frozen=True)
class SwarmConfig:
    """Robots: count, capacity, body and motion (SPEC §1–2)."""

    n_robots: int = 36
    capacity: int = 5
    radius: float = 0.25  # m
    speed: float = 0.6  # m/s (paper); original 0.605
    turn_rate: float = 1.51  # rad/s, in-place turns
    turn_threshold: float = 0.09  # rad; larger heading changes are turns in place
    pause_before_turn: float = 0.0  # s; original 0.275 (11 steps)

    def __post_init__(self):
        _set(self, "n_robots", _check_int("swarm.n_robots", self.n_robots, 1, 10_000))
        _set(self, "capacity", _check_int("swarm.capacity", self.capacity, 1))
        _set(self, "radius", _check_number("swarm.radius", self.radius, 0.0, 5.0, lo_open=True))
        _set(self, "speed", _check_number("swarm.speed", self.speed, 0.0, 100.0, lo_open=True))
        _set(self, "turn_rate", _check_number("swarm.turn_rate", self.turn_rate, 0.0, 1000.0, lo_open=True))
        _set(self, "turn_threshold", _check_number("swarm.turn_threshold", self.turn_threshold, 0.0, math.pi))
        _set(self, "pause_before_turn", _check_number("swarm.pause_before_turn", self.pause_before_turn, 0.0, 60.0))


#: The controller section as it was before each built-in had its own class: every field of
#: the one class RepAtt, Random Walk and route following shared, with its default. Every key
#: made so far was made from this field set (the legacy serialisation rule, module docstring).
LEGACY_CONTROLLER_FIELDS: dict[str, Any] = {
    "kind": "repatt", "a_m": 4.0, "a_d": 100.0, "r_m": 1.0, "r_d": 10.0, "base_tumble": 0.0025,
    "tumble_mean_deg": 180.0, "tumble_std_deg": 90.0, "pick_time": 5.0, "escape_min": 0.0, "escape_max": 1.0,
    "escape_run": "every_bump", "abandon_prob": 0.5, "broadcast_rule": "paper", "home_when_none_left": False,
    "plan_targets": None, "plan_iterations": 25_000, "plan_seed": 0,
}

#: metadata key of the built-ins' ``legacy`` field (values of the legacy field set a class does not own)
LEGACY = "swarmforage_legacy"


def _controller_value(name: str, value: Any, values: dict[str, Any]) -> Any:
    """One built-in controller field, checked (``values``: the section's other values, for ``escape_max``)."""
    f = f"controller.{name}"
    if name in ("a_m", "a_d", "r_m", "r_d"):
        return _check_number(f, value, 1.0, 1e12)
    if name == "base_tumble":
        return _check_number(f, value, 0.0, 1.0)
    if name == "tumble_mean_deg":
        return _check_number(f, value, -360.0, 360.0)
    if name == "tumble_std_deg":
        return _check_number(f, value, 0.0, 3600.0)
    if name == "pick_time":
        return _check_number(f, value, 0.0, 3600.0)
    if name == "escape_min":
        return _check_number(f, value, 0.0, 100.0)
    if name == "escape_max":
        return _check_number(f, value, values.get("escape_min", 0.0), 100.0)
    if name == "escape_run":
        return _check_choice(f, value, ESCAPE_RUNS)
    if name == "abandon_prob":
        return _check_number(f, value, 0.0, 1.0)
    if name == "broadcast_rule":
        return _check_choice(f, value, BROADCAST_RULES)
    if name == "home_when_none_left":
        return _check_bool(f, value)
    if name == "plan_targets":
        return None if value is None else _check_int(f, value, 1)
    if name in ("plan_iterations", "plan_seed"):
        return _check_int(f, value, 0)
    raise ConfigError(f, value, "is not a field of a built-in controller")


#: The fields of :class:`CommittedMotionConfig`, the engine's committed-motion settings; a
#: controller record names those its section sets (``Controller.committed_motion``).
MOTION_FIELDS: tuple[str, ...] = ("pick_time", "escape_min", "escape_max", "escape_run", "abandon_prob")


@dataclass(frozen=True)
class CommittedMotionConfig:
    """The fields of the engine's committed motions that every built-in controller has (SPEC §5.1).

    ``pick_time`` s standing at each pick; after a bump, a straight escape run of
    ``U[escape_min, escape_max]`` m — after every bump (``every_bump``, paper) or only when
    homing or when an acquiring robot abandons its target with probability ``abandon_prob``
    (``homing_or_abandon``, original).
    """

    pick_time: float = 5.0  # s
    escape_min: float = 0.0  # m
    escape_max: float = 1.0  # m
    escape_run: str = "every_bump"
    abandon_prob: float = 0.5
    legacy: tuple = field(default=(), repr=False, metadata={LEGACY: True})  # see LEGACY_CONTROLLER_FIELDS

    def __post_init__(self):
        own = {f.name for f in fields(self)} - {"kind", "legacy"}
        values = {name: getattr(self, name) for name in own}
        # the legacy set's fields are checked here; a field a subclass adds is checked by it
        for name in sorted(own & set(LEGACY_CONTROLLER_FIELDS), key=lambda n: n == "escape_max"):
            values[name] = _controller_value(name, values[name], values)
            _set(self, name, values[name])
        if "kind" in {f.name for f in fields(self)}:
            _check_choice("controller.kind", self.kind, (type(self).__dataclass_fields__["kind"].default,))
        legacy = dict(self.legacy)
        for name, value in legacy.items():
            if name in own or name not in LEGACY_CONTROLLER_FIELDS or name == "kind":
                raise ConfigError(f"controller.{name}", value, f"is not a legacy field of {type(self).__name__}")
            legacy[name] = _controller_value(name, value, legacy)
        # kept sorted, and only where they differ from the legacy default: equal sections compare equal
        _set(self, "legacy", tuple(sorted((k, v) for k, v in legacy.items() if v != LEGACY_CONTROLLER_FIELDS[k])))


def ControllerConfig(kind: str = "repatt", **values: Any):  # noqa: N802 - the pre-redesign constructor's name
    """The built-in controller section of ``kind`` from any fields of the legacy set (the pre-redesign constructor).

    ``ControllerConfig(kind="alns", plan_iterations=40)`` is ``RouteConfig(plan_iterations=40)``;
    a legacy field the kind does not own is kept for the key only (module docstring).
    """
    return _build_section("controller", {"kind": kind, **values})


def _builtin_controller(klass: type, values: dict[str, Any]):
    """A built-in's section from a dict: its own fields, the legacy fields it does not own kept apart."""
    own = {f.name for f in fields(klass)} - {"legacy"}
    legacy = {k: v for k, v in values.items() if k not in own}
    for key in legacy:
        if key not in LEGACY_CONTROLLER_FIELDS:
            raise ConfigError(f"controller.{key}", legacy[key],
                              "unknown field; allowed: " + ", ".join(sorted(LEGACY_CONTROLLER_FIELDS)))
    return klass(**{k: v for k, v in values.items() if k in own}, legacy=tuple(legacy.items()))


def legacy_gains(section) -> str:
    """The RepAtt gains a controller section carries: RepAtt's own, another built-in's legacy ones, else the default."""
    if isinstance(section, CommittedMotionConfig):
        have = {**LEGACY_CONTROLLER_FIELDS, **dict(section.legacy),
                **{n: getattr(section, n) for n in ("a_m", "a_d", "r_m", "r_d") if hasattr(section, n)}}
        return format_gains(have["a_m"], have["a_d"], have["r_m"], have["r_d"])
    d = LEGACY_CONTROLLER_FIELDS
    return format_gains(d["a_m"], d["a_d"], d["r_m"], d["r_d"])


@dataclass(frozen=True)
class CommConfig:
    """Sound model (SPEC §4): ``A = A0·exp(−α·d) + Ae`` per source, noise level x, average filter of size y."""

    noise: float = 1.0  # x: 0 = N0, 1 = N100
    queue: int = 40  # y
    A0: float = 299.18
    Ae: float = 48.18
    alpha: float = 0.12  # 1/m (paper); original 0.1039
    noise_rel_std: float = 0.06  # paper: ε ~ N(0, (noise_rel_std·x)²)
    noise_form: str = "paper"
    orig_noise_mean: float = 0.0583  # original: s ~ N(orig_noise_mean·x, orig_noise_std·x)
    orig_noise_std: float = 0.005
    noise_params: Any = added_field(None)  # a registered noise form's own fields (its config dataclass)

    def __post_init__(self):
        _set(self, "noise", _check_number("comm.noise", self.noise, 0.0, 100.0))
        _set(self, "queue", _check_int("comm.queue", self.queue, 1, 1_000_000))
        _set(self, "A0", _check_number("comm.A0", self.A0, 0.0))
        _set(self, "Ae", _check_number("comm.Ae", self.Ae, 0.0))
        _set(self, "alpha", _check_number("comm.alpha", self.alpha, 0.0))
        _set(self, "noise_rel_std", _check_number("comm.noise_rel_std", self.noise_rel_std, 0.0, 1e3))
        if not isinstance(self.noise_form, str) or self.noise_form not in _NOISE_FORMS:
            raise ConfigError("comm.noise_form", self.noise_form, _NOISE_FORMS.allowed())
        _set(self, "orig_noise_mean", _check_number("comm.orig_noise_mean", self.orig_noise_mean, 0.0))
        _set(self, "orig_noise_std", _check_number("comm.orig_noise_std", self.orig_noise_std, 0.0))
        _set(self, "noise_params", _check_noise_params(self.noise_form, self.noise_params))

    @property
    def notation(self) -> str:
        """``N{x%}-Q{y}``, e.g. ``N100-Q40``."""
        return format_comm(self.noise, self.queue)


def _own_fields(field: str, klass: type, given: Any):
    """A plug-in's own fields (``vision.detector_params``, ``comm.noise_params``) as its dataclass
    ``klass``: a table is built into it (an unknown field or a refused value is a ConfigError
    naming ``field.NAME``), an instance of ``klass`` is kept, anything else refused."""
    if given is None:
        given = {}
    if isinstance(given, dict):
        allowed = {f.name for f in fields(klass)}
        for key in given:
            if key not in allowed:
                raise ConfigError(f"{field}.{key}", given[key], "unknown field; allowed: " + ", ".join(sorted(allowed)))
        try:
            return klass(**given)
        except TypeError as exc:
            raise ConfigError(field, given, str(exc)) from None
    if not isinstance(given, klass):
        raise ConfigError(field, type(given).__name__, f"must be a {klass.__name__} or a table")
    return given


def _check_noise_params(form: str, given):
    """``comm.noise_params`` as the form's own dataclass (its record's ``config``,
    :mod:`swarmforage.core.registry`), or ``None`` for a form without."""
    klass = _NOISE_FORMS.config(form)
    if klass is None:
        if given not in (None, {}):
            raise ConfigError("comm.noise_params", given, f"noise form {form} has no own fields")
        return None
    return _own_fields("comm.noise_params", klass, given)


def read_toml(path: str | Path, what: str) -> dict[str, Any]:
    """The table of the TOML file ``path``; a :class:`ConfigError` on ``what`` (``"spec file"``,
    ``"experiment file"``, ...) naming the file and why when it cannot be read, is not UTF-8 text or
    is not valid TOML."""
    try:
        text = Path(path).read_text()
    except UnicodeDecodeError:
        raise ConfigError(what, str(path), "must be a UTF-8 text TOML file (this is not text)") from None
    except OSError as exc:
        raise ConfigError(what, str(path), f"must be a readable TOML file ({exc.strerror})") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(what, str(path), f"must be valid TOML ({exc})") from None


@dataclass(frozen=True)
class VisionConfig:
    """The detector (SPEC §3) and the geometry of the view.

    The default detector, ``markov``, is the study's two-state Markov chain per (robot,
    target), with long-run detection probability ``P_s = P_u2s / (P_u2s + 1 − P_s2s)``; its
    fields ``p_s2s`` and ``p_u2s`` stay at the top of the section (the layout keys were made
    with). Another registered model (``vision.detector``, :func:`swarmforage.models.vision.register_detector`)
    takes its own fields in ``detector_params`` — a table in TOML and JSON, an instance of
    the model's config dataclass here — and then ``p_s2s``/``p_u2s`` must keep their defaults.
    """

    p_s2s: float = 1.0  # the markov detector's fields
    p_u2s: float = 1.0
    rate_hz: float = 40.0  # vision updates per second (40 = every step)
    range_m: float = 3.0
    fov_deg: float = 360.0
    fov_wrap_bug: bool = False
    preset: str | None = None  # informational: the detector preset the numbers came from
    detector: str = added_field("markov")  # the detector model (models.vision.DETECTORS)
    detector_params: Any = added_field(None)  # a registered detector's own fields (its config dataclass)

    def __post_init__(self):
        _set(self, "p_s2s", _check_number("vision.p_s2s", self.p_s2s, 0.0, 1.0))
        _set(self, "p_u2s", _check_number("vision.p_u2s", self.p_u2s, 0.0, 1.0))
        _check_detector(self)
        rate = _check_number("vision.rate_hz", self.rate_hz, 0.0, None, lo_open=True)
        if rate not in VISION_RATES_HZ:
            raise ConfigError("vision.rate_hz", self.rate_hz,
                              "must divide the 40 Hz step rate: one of " + ", ".join(f"{r:g}" for r in VISION_RATES_HZ))
        _set(self, "rate_hz", rate)
        _set(self, "range_m", _check_number("vision.range_m", self.range_m, 0.0, 1000.0, lo_open=True))
        _set(self, "fov_deg", _check_number("vision.fov_deg", self.fov_deg, 0.0, 360.0, lo_open=True))
        _check_bool("vision.fov_wrap_bug", self.fov_wrap_bug)

    @property
    def p_s(self) -> float:
        """Stationary detection probability of the chain (:func:`stationary_p_s`)."""
        return stationary_p_s(self.p_s2s, self.p_u2s)


def stationary_p_s(p_s2s: float, p_u2s: float) -> float:
    """The markov detector's long-run detection probability ``P_s = P_u2s / (P_u2s + 1 − P_s2s)`` (SPEC §3);
    1 for the degenerate always-seen chain (denominator 0). Re-exported by :mod:`swarmforage.models.vision`."""
    den = p_u2s + (1.0 - p_s2s)  # 1 - p_s2s first: exact, so P_s never exceeds 1
    return 1.0 if den == 0.0 else p_u2s / den


def _check_detector(vision) -> None:
    """``vision.detector`` is registered and ``detector_params`` are its own fields (built into its dataclass)."""
    klass = _DETECTORS.config(vision.detector)  # a ConfigError naming the registered models if unknown
    given = vision.detector_params
    if klass is None:
        if given not in (None, {}):
            raise ConfigError("vision.detector_params", given,
                              f"detector {vision.detector} has no own fields (the markov chain's are vision.p_s2s, vision.p_u2s)")
        _set(vision, "detector_params", None)
        return
    for name in ("p_s2s", "p_u2s"):
        if getattr(vision, name) != 1.0:
            raise ConfigError(f"vision.{name}", getattr(vision, name),
                              f"is a field of the markov detector; detector {vision.detector} takes its own in "
                              "vision.detector_params (leave it at 1)")
    _set(vision, "detector_params", _own_fields("vision.detector_params", klass, given))


@dataclass(frozen=True)
class RunLimits:
    """Time step, stopping rule and time limit (SPEC §6)."""

    dt: float = 0.025  # s
    max_time: float = 36_000.0  # s of simulated time; reaching it marks the run censored
    stop_fraction: float = 0.9  # run ends when ceil(stop_fraction · T) targets are picked

    def __post_init__(self):
        _set(self, "dt", _check_number("run.dt", self.dt, 0.0, 1.0, lo_open=True))
        _set(self, "max_time", _check_number("run.max_time", self.max_time, 0.0, 1e9, lo_open=True))
        _set(self, "stop_fraction", _check_number("run.stop_fraction", self.stop_fraction, 0.0, 1.0, lo_open=True))

    def stop_count(self, n_targets: int) -> int:
        """Picks that end a run: ``min(T, ceil(stop_fraction·T))`` (a 1e-9 margin absorbs rounding of the product)."""
        return min(n_targets, int(math.ceil(self.stop_fraction * n_targets - 1e-9)))

    @property
    def metric_name(self) -> str:
        """Name of the run's time metric, the time of the stopping pick: ``t_90`` for ``stop_fraction = 0.9``."""
        pct = self.stop_fraction * 100.0
        return f"t_{pct:g}" if abs(pct - round(pct)) > 1e-9 else f"t_{int(round(pct))}"


def check_vision_steps(vision: "VisionConfig", run: RunLimits) -> None:
    """The vision rate must divide the step rate ``1/dt``: ``1/(rate_hz·dt)`` steps between updates, an integer."""
    steps = 1.0 / (vision.rate_hz * run.dt)
    if steps < 1.0 - 1e-9 or abs(steps - round(steps)) > 1e-6 * steps:
        raise ConfigError("vision.rate_hz", vision.rate_hz,
                          f"must divide the step rate 1/run.dt = {1.0 / run.dt:g} Hz (run.dt = {run.dt:g} s): "
                          f"1/(rate_hz·dt) = {steps:g} steps between updates is not a whole number")


# --------------------------------------------------------------------------- the whole
_SECTIONS: dict[str, type | None] = {
    "world": WorldConfig,
    "swarm": SwarmConfig,
    "controller": None,  # the class of the section's kind (controller_config_class)
    "comm": CommConfig,
    "vision": VisionConfig,
    "run": RunLimits,
}


def controller_config_class(kind: Any) -> type:
    """The config class of controller ``kind``, from the controller registry (``core.registry.CONTROLLERS``:
    the built-ins' numba-free config modules, registered controllers, and those listed in
    ``$SWARMFORAGE_CONTROLLERS``, loaded on a miss); a ConfigError naming the kinds if unknown."""
    klass = _CONTROLLERS.config(kind)
    assert klass is not None  # a controller record always has a config class
    return klass


def _default_controller():
    """The default section: the default kind's (``repatt``) class with its defaults."""
    return controller_config_class("repatt")()


def _section_class(name: str, values: dict[str, Any]) -> type:
    """The dataclass of section ``name`` (for ``controller``: the class of its ``kind``)."""
    if name == "controller":
        return controller_config_class(values.get("kind", "repatt"))
    klass = _SECTIONS[name]
    assert klass is not None
    return klass


def _accepted_fields(klass: type) -> set[str]:
    """The fields a section of ``klass`` takes from a dict (a built-in controller: the legacy set too)."""
    own = {f.name for f in fields(klass)}
    if issubclass(klass, CommittedMotionConfig):
        return (own - {"legacy"}) | set(LEGACY_CONTROLLER_FIELDS)
    return own


def _build_section(name: str, values: dict[str, Any]):
    """One section from a dict: unknown fields and wrong types are :class:`ConfigError`."""
    klass = _section_class(name, values)
    if name == "controller" and issubclass(klass, CommittedMotionConfig):
        try:
            return _builtin_controller(klass, values)
        except TypeError as exc:
            raise ConfigError(name, values, str(exc)) from None
    allowed = {f.name for f in fields(klass)}
    for key in values:
        if key not in allowed:
            raise ConfigError(f"{name}.{key}", values[key], "unknown field; allowed: " + ", ".join(sorted(allowed)))
    if name == "world":
        values = dict(values)
        for key in ("targets", "starts"):
            if values.get(key) is not None:
                values[key] = _points(f"world.{key}", values[key], 2 if key == "targets" else 3)
    try:
        return klass(**values)
    except TypeError as exc:  # wrong value types that the checks could not name
        raise ConfigError(name, values, str(exc)) from None


def profile_defaults(profile: str) -> dict[str, dict[str, Any]]:
    """The §9 switches of a profile, as ``{section: {field: value}}``."""
    _check_choice("profile", profile, PROFILES)
    if profile == "paper":
        return {
            "comm": {"alpha": 0.12, "noise_form": "paper"},
            "swarm": {"speed": 0.6, "pause_before_turn": 0.0},
            "controller": {"broadcast_rule": "paper", "escape_run": "every_bump", "home_when_none_left": False},
            "vision": {"fov_wrap_bug": False},
        }
    return {
        "comm": {"alpha": 0.1039, "noise_form": "original"},
        "swarm": {"speed": 0.605, "pause_before_turn": 0.275},
        "controller": {"broadcast_rule": "original", "escape_run": "homing_or_abandon", "home_when_none_left": True},
        "vision": {"fov_wrap_bug": True},
    }


@dataclass(frozen=True)
class SimConfig:
    """Everything one simulation needs besides its seed."""

    world: WorldConfig = field(default_factory=WorldConfig)
    swarm: SwarmConfig = field(default_factory=SwarmConfig)
    controller: Any = field(default_factory=_default_controller)  # the class of its kind (controller_config_class)
    comm: CommConfig = field(default_factory=CommConfig)
    vision: VisionConfig = field(default_factory=VisionConfig)
    run: RunLimits = field(default_factory=RunLimits)
    profile: str = "paper"  # informational: which profile the switches started from

    def __post_init__(self):
        _check_choice("profile", self.profile, PROFILES)
        for name, cls in _SECTIONS.items():
            cls = controller_config_class(getattr(self.controller, "kind", None)) if name == "controller" else cls
            if not isinstance(getattr(self, name), cls):
                raise ConfigError(name, type(getattr(self, name)).__name__, f"must be a {cls.__name__}")
        check_vision_steps(self.vision, self.run)
        if self.world.starts is not None and len(self.world.starts) != self.swarm.n_robots:
            raise ConfigError("world.starts", f"{len(self.world.starts)} poses",
                              f"must hold one pose per robot (swarm.n_robots = {self.swarm.n_robots})")
        _check_world_geometry(self.world, self.swarm)  # worlds.check_world (geometry.py): impossible worlds

    # -- construction -------------------------------------------------------------
    @classmethod
    def from_profile(cls, profile: str = "paper", **sections: dict[str, Any]) -> "SimConfig":
        """Build a config from a profile's switches plus per-section overrides.

        ``SimConfig.from_profile("original", comm={"noise": 0}, swarm={"n_robots": 9})``
        """
        merged: dict[str, Any] = {"profile": profile}  # from_dict applies the profile's switches first
        for name in _SECTIONS:
            merged[name] = dict(sections.pop(name, {}) or {})
        if sections:
            raise ConfigError("config", sorted(sections), "unknown sections; allowed: " + ", ".join(_SECTIONS))
        return cls.from_dict(merged)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> "SimConfig":
        """Inverse of :meth:`to_dict`; unknown sections or fields are errors, missing ones take defaults.

        A ``profile`` key supplies the §9 switches before the sections' own values.
        """
        if not isinstance(data, dict):
            raise ConfigError("config", type(data).__name__, "must be a table of sections")
        data = dict(data)
        profile = data.pop("profile", "paper")
        if not isinstance(profile, str):
            raise ConfigError("profile", profile, "must be one of " + ", ".join(PROFILES))
        base = profile_defaults(profile)
        unknown = set(data) - set(_SECTIONS)
        if unknown:
            raise ConfigError("config", sorted(unknown)[0], "unknown section; allowed: profile, " + ", ".join(_SECTIONS))
        built = {}
        for name in _SECTIONS:
            given = data.get(name)
            if given is not None and not isinstance(given, dict):
                raise ConfigError(name, given, f"must be a table of {name}.FIELD values, e.g. [{name}] in TOML")
            values = {**base.get(name, {}), **(given or {})}
            klass = _section_class(name, values)
            allowed = _accepted_fields(klass)
            # a profile switch the section's class lacks (another controller's) is dropped
            values = {k: v for k, v in values.items()
                      if k in allowed or k not in base.get(name, {}) or k in (given or {})}
            built[name] = _build_section(name, values)
        return cls(profile=profile, **built)

    @classmethod
    def from_toml(cls, path: str | Path) -> "SimConfig":
        """Read a config written by :meth:`to_toml` (or by hand): a file path, or the TOML text itself.

        A string with a line break is TOML text (``SimConfig.from_toml(cfg.to_toml())`` round-trips);
        anything else is a path.
        """
        if isinstance(path, str) and "\n" in path:
            return cls.loads(path)
        p = Path(path)
        try:
            text = p.read_text()
        except OSError as exc:
            raise ConfigError("config file", str(path), f"must be a readable TOML file ({exc.strerror})") from None
        except UnicodeDecodeError:
            raise ConfigError("config file", str(path), "must be a UTF-8 text TOML file (this is not text)") from None
        return cls.loads(text, source=str(path))

    @classmethod
    def loads(cls, text: str, source: str = "<text>") -> "SimConfig":
        """A config from TOML text (the inverse of :meth:`to_toml`)."""
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ConfigError("config file", source, f"must be valid TOML ({exc})") from None
        return cls.from_dict(data)

    # -- output -------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """Plain nested dict (JSON/TOML-ready); ``None`` values and unchanged added fields are left out."""
        out: dict[str, Any] = {"profile": self.profile}
        for name in _SECTIONS:
            out[name] = _serialised_fields(getattr(self, name))
        return out

    def to_toml(self) -> str:
        return tomli_w.dumps(self.to_dict())

    def to_json(self) -> str:
        """Canonical JSON (sorted keys, no spaces): the basis of :meth:`key`."""
        return json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))

    def key(self) -> str:
        """SHA-256 of the canonical JSON: equal configs have equal keys."""
        return hashlib.sha256(self.to_json().encode()).hexdigest()

    def replace(self, **sections: dict[str, Any]) -> "SimConfig":
        """A copy with some fields changed: ``cfg.replace(comm={"noise": 0})`` (validated again)."""
        data = self.to_dict()
        for name, values in sections.items():
            if name == "profile":
                data["profile"] = values
                continue
            if name not in _SECTIONS:
                raise ConfigError("config", name, "unknown section; allowed: " + ", ".join(_SECTIONS))
            if not isinstance(values, dict):
                raise ConfigError(name, values, "must be a table of fields")
            new_class = _section_class(name, {**data[name], **values}) if name == "controller" else None
            between_builtins = issubclass(type(self.controller), CommittedMotionConfig) and new_class is not None \
                and issubclass(new_class, CommittedMotionConfig)
            if new_class is not None and new_class is not type(self.controller) and not between_builtins:
                # a controller with another config class: the profile's switches it has, then the given values
                own = {f.name for f in fields(new_class)}
                switches = profile_defaults(self.profile).get("controller", {})
                data[name] = {**{k: v for k, v in switches.items() if k in own}, **values}
            else:
                data[name] = {**data[name], **values}
        # keep explicit values (including switches) rather than re-applying a profile's
        profile = data.pop("profile")
        built = {n: _build_section(n, data[n]) for n in _SECTIONS}
        return SimConfig(profile=profile, **built)

    # -- convenient views ---------------------------------------------------------
    @property
    def label(self) -> str:
        """Short human label: ``rw``, or ``repatt A4m100d-R1m10d N100-Q40``."""
        if self.controller.kind == "repatt":
            return f"repatt {self.controller.gains} {self.comm.notation}"
        return self.controller.kind


# --------------------------------------------------------------------------- names kept importable here
#: The field checks, for the config classes of controllers and other plug-ins: each returns the
#: checked value or raises a ConfigError naming the field, the value and what is allowed.
check_number, check_int, check_choice, check_bool = _check_number, _check_int, _check_choice, _check_bool

_BUILT_IN_CONFIGS = {"RepAttConfig": "repatt", "RandomWalkConfig": "rw", "RouteConfig": "alns"}


def __getattr__(name: str) -> Any:
    """The names this module had before the registry: the built-in controllers' config classes
    (now beside their controllers, found through the registry) and views of the registries."""
    if name in _BUILT_IN_CONFIGS:
        return controller_config_class(_BUILT_IN_CONFIGS[name])
    if name == "BUILTIN_CONTROLLER_CONFIGS":
        return {kind: controller_config_class(kind) for kind in _CONTROLLERS.built_in}
    if name == "CONTROLLER_CONFIGS":  # kind -> config class, of every kind known now
        return {kind: controller_config_class(kind) for kind in _CONTROLLERS}
    if name == "DETECTOR_CONFIGS":
        return {d: _DETECTORS.config(d) for d in _DETECTORS}
    if name == "NOISE_FORMS":
        return tuple(_NOISE_FORMS)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
