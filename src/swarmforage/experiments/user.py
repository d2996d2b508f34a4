"""User experiments from TOML: a base configuration plus axes to sweep, run by the same machinery.

::

    [experiment]
    name = "small-swarms"          # the store namespace of its runs (letters, digits, - and _)
    title = "RW vs RepAtt with few robots"
    reps = 10                      # repetitions per grid point (default 30)
    normalise = { algorithm = "rw" }   # optional: normalise by the point with these labels changed
    quick = { reps = 2, max_time = 600.0 }   # optional: what --quick uses

    [base]                         # a SimConfig table (profile + sections), as `show-config` prints
    profile = "paper"
    swarm = { n_robots = 9 }
    run = { max_time = 3600.0 }

    [axes]                         # swept in order; the grid is their product
    world = ["One50m", "Uniform50m"]          # named worlds (sets world.name and arena_side)
    algorithm = ["rw", "n0q1", "n100q40"]      # algorithm labels; RepAtt ones keep the base's gains
    "swarm.n_robots" = [4, 9]                  # any section.field of the configuration

The table has one row per grid point (runs, censored, mean t_90, 95 % CI, and the
normalised value when ``normalise`` is set); the figure draws those values as bars with
their CIs.
"""

from __future__ import annotations

import itertools
import re
import tomllib
from pathlib import Path
from typing import Any

from ..config import ConfigError, SimConfig, legacy_gains
from ..worlds import WORLDS
from .algorithms import algorithm_overrides, display_name
from .base import DEFAULT_REPS, Experiment, GridPoint, QuickSettings, Resolved
from .figures import grouped_bars, panel_axes
from .tables import CENSORING_NOTE, NORM_COLUMNS, normalisation_note, TIME_COLUMNS, Part, Table, normalise, time_rows

__all__ = ["load_user_experiment", "user_experiment"]

_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")
_EXPERIMENT_KEYS = {"name", "title", "reps", "normalise", "quick"}


def load_user_experiment(path: str | Path) -> Experiment:
    """Read a user experiment TOML file (see the module docstring)."""
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text())
    except UnicodeDecodeError:
        raise ConfigError("experiment file", str(path), "must be a UTF-8 text TOML file (this is not text)") from None
    except OSError as exc:
        raise ConfigError("experiment file", str(path), f"must be a readable TOML file ({exc.strerror})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError("experiment file", str(path), f"must be valid TOML ({exc})") from None
    return user_experiment(data, source=str(path))


def user_experiment(data: dict[str, Any], source: str = "<dict>") -> Experiment:
    """The :class:`Experiment` a parsed TOML table describes."""
    from .registry import names

    unknown = set(data) - {"experiment", "base", "axes"}
    if unknown:
        raise ConfigError(f"{source}", sorted(unknown)[0], "unknown table; allowed: experiment, base, axes")
    for table in ("experiment", "base", "axes"):
        if table in data and not isinstance(data[table], dict):
            raise ConfigError(table, data[table], f"must be a table ([{table}] in TOML)")
    meta = data.get("experiment") or {}
    for key in meta:
        if key not in _EXPERIMENT_KEYS:
            raise ConfigError(f"experiment.{key}", meta[key], "unknown key; allowed: " + ", ".join(sorted(_EXPERIMENT_KEYS)))
    name = meta.get("name")
    if not isinstance(name, str) or not _NAME.match(name):
        raise ConfigError("experiment.name", name, "must be a name of letters, digits, '-', '_' or '.'")
    if name in names():
        raise ConfigError("experiment.name", name, "is the name of a study experiment; choose another")
    reps = meta.get("reps", DEFAULT_REPS)
    if isinstance(reps, bool) or not isinstance(reps, int) or not 1 <= reps < 2**31:
        raise ConfigError("experiment.reps", reps, "must be an integer >= 1")
    title = meta.get("title")
    if title is not None and not isinstance(title, str):
        raise ConfigError("experiment.title", title, "must be a text, e.g. title = \"RW vs RepAtt\"")
    base = SimConfig.from_dict(data.get("base") or {})
    axes = data.get("axes") or {}
    if not isinstance(axes, dict) or not axes:
        raise ConfigError("axes", axes, "must list at least one axis, e.g. world = [\"One50m\", \"Two50m\"]")
    for axis, values in axes.items():
        if not isinstance(values, list) or not values:
            raise ConfigError(f"axes.{axis}", values, "must be a non-empty list of values")
        if axis not in ("world", "algorithm") and (axis.count(".") != 1):
            raise ConfigError(f"axes.{axis}", values, "must be world, algorithm or section.field (e.g. swarm.n_robots)")
        if len(set(map(repr, values))) != len(values):
            raise ConfigError(f"axes.{axis}", values, "must not repeat a value")
    if "world" in axes:
        for w in axes["world"]:
            if w not in WORLDS:
                raise ConfigError("axes.world", w, "must be one of " + ", ".join(WORLDS))
    if "algorithm" in axes:
        for a in axes["algorithm"]:
            algorithm_overrides(a)
    reference = meta.get("normalise")
    if reference is not None:
        if not isinstance(reference, dict) or not reference or any(k not in axes for k in reference):
            raise ConfigError("experiment.normalise", reference, "must map axis names to a value of that axis")
        for k, v in reference.items():
            if v not in axes[k]:
                raise ConfigError(f"experiment.normalise.{k}", v, f"must be one of the axis values {axes[k]}")
    quick = _quick_settings(meta.get("quick"), reps)
    keys = tuple(axes)

    def grid(r: Resolved) -> list[GridPoint]:
        values = {k: list(v) for k, v in axes.items()}
        if "world" in values:
            values["world"] = [w for w in values["world"] if w in r.worlds]
        if "algorithm" in values:
            values["algorithm"] = [a for a in values["algorithm"] if a in r.algorithms]
        points = []
        for combo in itertools.product(*values.values()):
            labels = dict(zip(keys, combo))
            points.append(GridPoint(labels, _point_config(base, labels, r.max_time).to_dict()))
        return points

    def table(runs) -> Table:
        rows = time_rows(runs, keys, name)
        columns = keys + TIME_COLUMNS
        notes = [CENSORING_NOTE]
        if reference is not None:
            rows = normalise(rows, lambda row: {**row, **reference}, keys)
            columns += NORM_COLUMNS
            notes.append(normalisation_note("the point with " + ", ".join(f"{k} = {v}" for k, v in reference.items())))
        return Table(name, meta.get("title") or f"{name}: user experiment from {source}",
                     (Part("per_point", columns, tuple(rows), "per grid point"),), tuple(notes))

    def plot(tab: Table, ax=None):
        rows = tab.part("per_point").rows
        value, low, high = ("normalised", "norm_ci_low", "norm_ci_high") if reference else ("mean_t90", "ci_low", "ci_high")
        groups = [", ".join(display_name(str(r[k])) if k == "algorithm" else str(r[k]) for k in keys) for r in rows]
        fig, (axis,) = panel_axes(ax, 1, panel_size=(max(6.0, 0.5 * len(rows) + 2), 4.0))
        grouped_bars(axis, groups, [(value, [r[value] for r in rows], [r[low] for r in rows], [r[high] for r in rows])],
                     reference_line=1.0 if reference else None)
        axis.set_ylabel(value.replace("mean_t90", "mean t_90 (s)"))
        axis.set_title(tab.title)
        return fig

    world_axis = tuple(axes.get("world", ()))
    algorithm_axis = tuple(axes.get("algorithm", ()))
    return Experiment(name=name, title=meta.get("title") or f"user experiment {name}", grid=grid, table=table,
                      plot=plot, worlds=world_axis, algorithms=algorithm_axis, default_reps=reps, quick=quick,
                      description=f"from {source}")


_QUICK_KEYS = ("reps", "max_time", "note")


def _quick_settings(q: Any, reps: int) -> QuickSettings:
    """``quick = { reps = 2, max_time = 600.0, note = "…" }``, each checked for its type."""
    if q is None:
        q = {}
    if not isinstance(q, dict):
        raise ConfigError("experiment.quick", q, "must be a table, e.g. quick = { reps = 2, max_time = 600.0 }")
    for key in q:
        if key not in _QUICK_KEYS:
            raise ConfigError(f"experiment.quick.{key}", q[key], "unknown key; allowed: " + ", ".join(_QUICK_KEYS))
    quick_reps = q.get("reps", min(reps, 2))
    if isinstance(quick_reps, bool) or not isinstance(quick_reps, int) or not 1 <= quick_reps < 2**31:
        raise ConfigError("experiment.quick.reps", quick_reps, "must be an integer >= 1")
    max_time = q.get("max_time")
    if max_time is not None and (isinstance(max_time, bool) or not isinstance(max_time, (int, float))
                                 or not 0 < max_time < float("inf")):
        raise ConfigError("experiment.quick.max_time", max_time, "must be a number of simulated seconds > 0")
    note = q.get("note", "")
    if not isinstance(note, str):
        raise ConfigError("experiment.quick.note", note, "must be a text")
    return QuickSettings(reps=quick_reps, max_time=None if max_time is None else float(max_time), note=note)


def _point_config(base: SimConfig, labels: dict[str, Any], max_time: float | None) -> SimConfig:
    """Base, then the world, then the algorithm, then each ``section.field`` axis, then ``--max-time``."""
    changes: dict[str, dict[str, Any]] = {}
    if "world" in labels:
        changes["world"] = {"name": labels["world"], "arena_side": WORLDS[labels["world"]].arena_side}
    if "algorithm" in labels:
        for section, values in algorithm_overrides(labels["algorithm"], legacy_gains(base.controller)).items():
            changes.setdefault(section, {}).update(values)
    for axis, value in labels.items():
        if "." in axis:
            section, fld = axis.split(".", 1)
            changes.setdefault(section, {})[fld] = value
    if max_time is not None:
        changes.setdefault("run", {})["max_time"] = float(max_time)
    try:
        return base.replace(**changes)
    except TypeError as exc:  # an unknown field name reaches the dataclass
        raise ConfigError("axes", labels, f"names a field the configuration does not have ({exc})") from None

