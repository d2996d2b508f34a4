"""Search spaces: which configuration fields a tuner may change, and over what values.

A space is a dict keyed by a dotted field of :class:`~swarmforage.config.SimConfig`
(``"controller.a_m"``, ``"comm.queue"``, ``"controller.mu"`` of a registered controller) or by
one of the two grid labels ``"world"`` (a named world; sets ``world.name`` and its arena) and
``"algorithm"`` (a study algorithm label, :func:`~swarmforage.experiments.algorithms.algorithm_overrides`).
Each value is a dimension:

- a list, or :class:`Categorical` — one of these values (the study's gain grid is categorical);
- :class:`Integer` ``(lo, hi, log=False)`` — an integer in ``[lo, hi]``;
- :class:`Real` ``(lo, hi, log=False)`` — a number in ``[lo, hi]``.

``log=True`` spreads samples evenly in ``ln x`` (``lo`` must be > 0). Each numeric dimension
maps to the unit interval and back (:meth:`Real.to_unit`, :meth:`Real.from_unit`):
``u = (x − lo) / (hi − lo)``, or ``u = (ln x − ln lo) / (ln hi − ln lo)`` on a log scale, which
is where a tuner samples around a survivor.

:func:`check_space` validates a space against a base configuration before any run: every key
must name a field the section has (a registered controller's own fields too) and every value
(each categorical value, and both ends of a range) must be accepted by that field's own
check; otherwise a :class:`ConfigError` names ``space.<field>``, the value and what is allowed.
:func:`configure` builds the configuration of one assignment ``{field: value}``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any, Mapping, Union

from ..config import (CommittedMotionConfig, ConfigError, LEGACY_CONTROLLER_FIELDS, SimConfig,
                      controller_config_class)

__all__ = ["Categorical", "Integer", "Real", "Dimension", "Space", "as_dimensions", "check_space", "configure",
           "LABELS"]

#: Keys of a space that are grid labels rather than ``section.field`` (the same as a sweep's axes).
LABELS = ("world", "algorithm")


def _number(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(name, value, "must be a finite number")
    return value


@dataclass(frozen=True, init=False)
class Categorical:
    """One of a fixed list of values (no order assumed)."""

    values: tuple

    def __init__(self, values):
        if isinstance(values, (str, bytes, Mapping)) or not hasattr(values, "__iter__"):
            raise ConfigError("Categorical", values, "must be a list of values")
        vals = tuple(values)
        if not vals:
            raise ConfigError("Categorical", [], "must hold at least one value")
        if len(set(map(repr, vals))) != len(vals):
            raise ConfigError("Categorical", list(vals), "must not repeat a value")
        object.__setattr__(self, "values", vals)

    def __len__(self) -> int:
        return len(self.values)

    def index(self, value: Any) -> int:
        """Position of ``value`` in :attr:`values` (compared by ``repr`` as well, so 1 and 1.0 differ)."""
        for k, v in enumerate(self.values):
            if v == value and type(v) is type(value):
                return k
        raise ConfigError("Categorical", value, "must be one of " + ", ".join(map(repr, self.values)))

    def sample(self, rng) -> Any:
        """A value drawn uniformly (``rng`` a :class:`numpy.random.Generator`)."""
        return self.values[int(rng.integers(len(self.values)))]

    def contains(self, value: Any) -> bool:
        return any(v == value and type(v) is type(value) for v in self.values)

    def grid(self) -> list:
        return list(self.values)


@dataclass(frozen=True)
class Real:
    """A number in ``[lo, hi]``; ``log=True`` samples ``ln x`` uniformly (needs ``lo > 0``)."""

    lo: float
    hi: float
    log: bool = False

    def __post_init__(self):
        kind = type(self).__name__
        _number(f"{kind}.lo", self.lo)
        _number(f"{kind}.hi", self.hi)
        if not self.hi > self.lo:
            raise ConfigError(f"{kind}.hi", self.hi, f"must be > lo = {self.lo}")
        if not isinstance(self.log, bool):
            raise ConfigError(f"{kind}.log", self.log, "must be true or false")
        if self.log and not self.lo > 0:
            raise ConfigError(f"{kind}.lo", self.lo, "must be > 0 on a log scale")

    def to_unit(self, value: float) -> float:
        """``u`` in [0, 1]: ``(x − lo)/(hi − lo)``, or the same of ``ln x`` on a log scale."""
        if self.log:
            return (math.log(value) - math.log(self.lo)) / (math.log(self.hi) - math.log(self.lo))
        return (value - self.lo) / (self.hi - self.lo)

    def from_unit(self, u: float) -> Any:
        """The value at ``u`` (clipped to [0, 1]); inverse of :meth:`to_unit`."""
        u = min(1.0, max(0.0, float(u)))
        if self.log:
            x = math.exp(math.log(self.lo) + u * (math.log(self.hi) - math.log(self.lo)))
        else:
            x = self.lo + u * (self.hi - self.lo)
        return min(float(self.hi), max(float(self.lo), x))

    def sample(self, rng) -> Any:
        return self.from_unit(float(rng.random()))

    def contains(self, value: Any) -> bool:
        return not isinstance(value, bool) and isinstance(value, (int, float)) and self.lo <= value <= self.hi

    def ends(self) -> list:
        return [self.from_unit(0.0), self.from_unit(1.0)]


@dataclass(frozen=True)
class Integer(Real):
    """An integer in ``[lo, hi]`` (both included); ``log=True`` samples ``ln x`` uniformly (needs ``lo >= 1``).

    The unit interval maps to the integers by rounding ``x`` of :meth:`Real.from_unit` on the
    interval ``[lo − 0.5, hi + 0.5]``, so each integer has an equal share (in ``x`` or ``ln x``).
    """

    lo: int
    hi: int

    def __post_init__(self):
        for name in ("lo", "hi"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int):
                raise ConfigError(f"Integer.{name}", v, "must be an integer")
        if not self.hi >= self.lo:
            raise ConfigError("Integer.hi", self.hi, f"must be >= lo = {self.lo}")
        if not isinstance(self.log, bool):
            raise ConfigError("Integer.log", self.log, "must be true or false")
        if self.log and self.lo < 1:
            raise ConfigError("Integer.lo", self.lo, "must be >= 1 on a log scale")

    def _edges(self) -> tuple[float, float]:
        lo, hi = self.lo - 0.5, self.hi + 0.5
        if self.log:
            return math.log(max(lo, 0.5)), math.log(hi)
        return lo, hi

    def to_unit(self, value: float) -> float:
        a, b = self._edges()
        x = math.log(value) if self.log else float(value)
        return min(1.0, max(0.0, (x - a) / (b - a)))

    def from_unit(self, u: float) -> Any:
        u = min(1.0, max(0.0, float(u)))
        a, b = self._edges()
        x = a + u * (b - a)
        return int(min(self.hi, max(self.lo, round(math.exp(x) if self.log else x))))

    def contains(self, value: Any) -> bool:
        return not isinstance(value, bool) and isinstance(value, int) and self.lo <= value <= self.hi

    def ends(self) -> list:
        return [self.lo, self.hi]


Dimension = Union[Categorical, Integer, Real]
#: A search space as given: ``{field: list | Categorical | Integer | Real}``.
Space = Mapping[str, Any]


def as_dimensions(space: Space) -> dict[str, Dimension]:
    """The space with every list turned into a :class:`Categorical` (order kept)."""
    if not isinstance(space, Mapping) or not space:
        raise ConfigError("space", space, "must map at least one field (e.g. controller.a_m) to values or a range")
    out: dict[str, Dimension] = {}
    for key, dim in space.items():
        if isinstance(dim, (Categorical, Real)):
            out[key] = dim
        elif isinstance(dim, (list, tuple)):
            try:
                out[key] = Categorical(dim)
            except ConfigError as exc:
                raise ConfigError(f"space.{key}", exc.value, exc.allowed) from None
        else:
            raise ConfigError(f"space.{key}", dim, "must be a list of values, Categorical, Integer(lo, hi) "
                              "or Real(lo, hi, log=False)")
    return out


def configure(base: SimConfig, assignment: Mapping[str, Any]) -> SimConfig:
    """``base`` with every field of ``assignment`` set: ``world`` (name and arena side), then
    ``algorithm`` (its overrides, keeping the base's gains), then each ``section.field``.

    The same rule as a user experiment's grid point (:mod:`swarmforage.experiments.user`).
    """
    from ..experiments.user import _point_config  # one rule for grid points and candidates

    return _point_config(base, dict(assignment), None)


def _section_fields(base: SimConfig, section: str, kinds: list[str]) -> set[str]:
    """Fields ``section`` accepts: of every controller kind in ``kinds`` for the controller (a
    built-in's legacy fields too, config.py "Legacy serialisation")."""
    if section != "controller":
        return {f.name for f in fields(getattr(base, section))}
    allowed: set[str] = set()
    for kind in kinds:
        klass = controller_config_class(kind)
        own = {f.name for f in fields(klass)} - {"legacy"}
        allowed |= (own | set(LEGACY_CONTROLLER_FIELDS)) if issubclass(klass, CommittedMotionConfig) else own
    return allowed


def check_space(base: SimConfig, space: Space) -> dict[str, Dimension]:
    """Validate ``space`` against ``base`` and return it as dimensions (:func:`as_dimensions`).

    Each key must be ``world``, ``algorithm`` or ``section.field`` with a field the section
    has (for ``controller``: the base's kind, or every kind a ``controller.kind`` dimension
    lists); each categorical value and both ends of a range must pass the field's own check
    when set on ``base``. A failure is a :class:`ConfigError` naming ``space.<key>``, the
    value and what is allowed.
    """
    if not isinstance(base, SimConfig):
        raise ConfigError("base", type(base).__name__, "must be a SimConfig")
    dims = as_dimensions(space)
    sections = [f.name for f in fields(SimConfig) if f.name != "profile"]
    kind_dim = dims.get("controller.kind")
    kinds = [base.controller.kind]
    if kind_dim is not None:
        if not isinstance(kind_dim, Categorical):
            raise ConfigError("space.controller.kind", kind_dim, "must be a list of controller names")
        for k in kind_dim.values:
            try:
                controller_config_class(k)
            except ConfigError as exc:
                raise ConfigError("space.controller.kind", k, exc.allowed) from None
        kinds = list(kind_dim.values)
    for key, dim in dims.items():
        if not isinstance(key, str):
            raise ConfigError("space", key, "keys must be texts: world, algorithm or section.field")
        if key not in LABELS:
            section, _, name = key.partition(".")
            if section not in sections or not name or "." in name:
                raise ConfigError(f"space.{key}", _shown(dim), "must be world, algorithm or section.field with "
                                  "section one of " + ", ".join(sections))
            allowed = _section_fields(base, section, kinds)
            if name not in allowed:
                raise ConfigError(f"space.{key}", _shown(dim), f"{section} has no field {name}; allowed: "
                                  + ", ".join(sorted(allowed)))
        if isinstance(dim, Categorical):
            values = list(dim.values)
        elif key in LABELS:
            raise ConfigError(f"space.{key}", _shown(dim), "must be a list of values (a label is categorical)")
        else:
            values = dim.ends()
        for value in values:
            if key == "world":
                from ..worlds import WORLDS

                if not isinstance(value, str) or value not in WORLDS:
                    raise ConfigError("space.world", value, "must be one of " + ", ".join(WORLDS))
            try:
                config = configure(base, {key: value})
            except ConfigError as exc:
                raise ConfigError(f"space.{key}", value, f"is not allowed ({exc})") from None
            if isinstance(dim, Real) and key not in LABELS:
                _check_numeric_field(key, value, config)
    return dims


def _check_numeric_field(key: str, value: Any, config: SimConfig) -> None:
    """A range must set a numeric field (a text or flag field would accept nothing of a range)."""
    section, _, name = key.partition(".")
    current = getattr(getattr(config, section), name, None)
    if current is not None and (isinstance(current, bool) or not isinstance(current, (int, float))):
        raise ConfigError(f"space.{key}", value, "a range needs a numeric field; use a list of values")


def _shown(dim: Dimension) -> Any:
    return list(dim.values) if isinstance(dim, Categorical) else dim
