"""User experiments from TOML: a base configuration plus axes to sweep, run by the same machinery.

::

    [experiment]
    name = "small-swarms"          # the store namespace of its runs (letters, digits, - and _)
    title = "RW vs RepAtt with few robots"
    reps = 10                      # repetitions per grid point (default 30)
    normalise = { algorithm = "rw" }   # optional: normalise by the point with these labels changed
    quick = { reps = 2, max_time = 600.0 }   # optional: what --quick uses
    collect = 40                   # optional: per-step data every 40 steps, stored beside each run
    metrics = ["metrics.py:delivered_share"]  # optional: custom metrics (file relative to this TOML, or a registered name)
    metric = "delivered_share"     # optional: what the table and figure show instead of t_90
    plugins = ["laplace.py"]       # optional: files (relative to this TOML) or modules that register
                                   # controllers, noise forms or detectors when imported, or define
                                   # them at their top level (then registered under their names)

    [base]                         # a SimConfig table (profile + sections), as `show-config` prints
    profile = "paper"
    swarm = { n_robots = 9 }
    run = { max_time = 3600.0 }

    [axes]                         # swept in order; the grid is their product
    world = ["One50m", "Uniform50m"]          # named worlds (sets world.name and arena_side)
    algorithm = ["rw", "n0q1", "n100q40"]      # algorithm labels; RepAtt ones keep the base's gains;
                                               # a registered controller's name is one too
    "swarm.n_robots" = [4, 9]                  # any section.field of the configuration

The table has one row per grid point (runs, censored, mean t_90, 95 % CI, and the
normalised value when ``normalise`` is set); the figure draws those values as bars with
their CIs. With ``metric``, the rows give the mean of that custom metric over the runs that
stored it (``mean``, 95 % t-interval ``ci_low``/``ci_high``) instead of t_90.

``plugins`` are imported before the base is read, so the base and the axes may name what
they register; the plug-ins the grid names travel to the workers with the run function
(:mod:`swarmforage.plugins`).
"""

from __future__ import annotations

import itertools
import re
from pathlib import Path
from typing import Any

from ..config import ConfigError, SimConfig, legacy_gains, read_toml
from ..plugins import named_by
from ..worlds import WORLDS
from .algorithms import algorithm_overrides, display_name
from .base import DEFAULT_REPS, Experiment, GridPoint, QuickSettings, Resolved
from .figures import grouped_bars, panel_axes
from .registry import get, names
from .tables import CENSORING_NOTE, NORM_COLUMNS, normalisation_note, TIME_COLUMNS, Part, Table, normalise, time_rows

__all__ = ["load_user_experiment", "user_experiment", "resolve_experiment"]

_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")
_EXPERIMENT_KEYS = {"name", "title", "reps", "normalise", "quick", "collect", "metrics", "metric", "plugins"}
#: Columns of a metric table (the ``metric`` option).
METRIC_COLUMNS = ("runs", "mean", "ci_low", "ci_high")


def load_user_experiment(path: str | Path, collect: int | None = None, metric: str | None = None) -> Experiment:
    """Read a user experiment TOML file (see the module docstring).

    ``collect`` (steps) and ``metric`` override the file's ``collect`` and ``metric``
    (``experiment --collect``, ``table --metric``)."""
    p = Path(path)
    data = read_toml(p, "experiment file")
    if isinstance(data.get("experiment"), dict):
        if collect is not None:
            data["experiment"]["collect"] = collect
        if metric is not None:
            data["experiment"]["metric"] = metric
    return user_experiment(data, source=str(path))


def resolve_experiment(name_or_path: str) -> Experiment:
    """A registered name (:mod:`.registry`), or a path to a user experiment TOML file."""
    if name_or_path in names():
        return get(name_or_path)
    if name_or_path.endswith(".toml") or Path(name_or_path).is_file():
        return load_user_experiment(name_or_path)
    return get(name_or_path)


def user_experiment(data: dict[str, Any], source: str = "<dict>") -> Experiment:
    """The :class:`Experiment` a parsed TOML table describes."""
    unknown = set(data) - {"experiment", "base", "axes"}
    if unknown:
        raise ConfigError(f"{source}", sorted(unknown)[0], "unknown table; allowed: experiment, base, axes")
    for section in ("experiment", "base", "axes"):
        if section in data and not isinstance(data[section], dict):
            raise ConfigError(section, data[section], f"must be a table ([{section}] in TOML)")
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
    _import_plugins(meta.get("plugins", []), source)
    base = SimConfig.from_dict(data.get("base") or {})
    axes = data.get("axes") or {}
    if not isinstance(axes, dict) or not axes:
        raise ConfigError("axes", axes, "must list at least one axis, e.g. world = [\"One50m\", \"Two50m\"]")
    for axis, values in axes.items():
        if not isinstance(values, list) or not values:
            raise ConfigError(f"axes.{axis}", values, "must be a non-empty list of values")
        if axis not in ("world", "algorithm") and axis.count(".") not in (1, 2):
            raise ConfigError(f"axes.{axis}", values, "must be world, algorithm, section.field (e.g. swarm.n_robots) "
                              "or section.table.field (e.g. comm.noise_params.p)")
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
    run = _run_function(meta, source, named_by(base, axes))
    metric = meta.get("metric")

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
        if metric is not None:
            rows, columns, notes = metric_rows(runs, keys, metric), keys + METRIC_COLUMNS, [
                f"mean of the custom metric {metric} over the runs that stored it, with its 95 % t-interval"]
        else:
            rows, columns, notes = time_rows(runs, keys, name), keys + TIME_COLUMNS, [CENSORING_NOTE]
        if reference is not None:
            value = ("mean", "ci_low", "ci_high") if metric is not None else ("mean_t90", "ci_low", "ci_high")
            rows = normalise(rows, lambda row: {**row, **reference}, keys, *value)
            columns += NORM_COLUMNS
            notes.append(normalisation_note("the point with " + ", ".join(f"{k} = {v}" for k, v in reference.items())))
        return Table(name, meta.get("title") or f"{name}: user experiment from {source}",
                     (Part("per_point", columns, tuple(rows), "per grid point"),), tuple(notes))

    def plot(tab: Table, ax=None):
        rows = tab.part("per_point").rows
        value, low, high = ("normalised", "norm_ci_low", "norm_ci_high") if reference else (
            "mean" if metric is not None else "mean_t90", "ci_low", "ci_high")
        groups = [", ".join(display_name(str(r[k])) if k == "algorithm" else str(r[k]) for k in keys) for r in rows]
        fig, (axis,) = panel_axes(ax, 1, panel_size=(max(6.0, 0.5 * len(rows) + 2), 4.0))
        grouped_bars(axis, groups, [(value, [r[value] for r in rows], [r[low] for r in rows], [r[high] for r in rows])],
                     reference_line=1.0 if reference else None)
        axis.set_ylabel(f"mean {metric}" if value == "mean" else value.replace("mean_t90", "mean t_90 (s)"))
        axis.set_title(tab.title)
        return fig

    world_axis = tuple(axes.get("world", ()))
    algorithm_axis = tuple(axes.get("algorithm", ()))
    return Experiment(name=name, title=meta.get("title") or f"user experiment {name}", grid=grid, table=table,
                      plot=plot, worlds=world_axis, algorithms=algorithm_axis, default_reps=reps, quick=quick,
                      description=f"from {source}", run=run, warm=_warm() if run is not None else None)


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
            if "." in fld:  # a field of a sub-table (comm.noise_params.p): merged into the base's table
                table, sub = fld.split(".")
                given = changes.setdefault(section, {})
                if table not in given:
                    given[table] = dict(base.to_dict()[section].get(table) or {})
                given[table][sub] = value
            else:
                changes.setdefault(section, {})[fld] = value
    if max_time is not None:
        changes.setdefault("run", {})["max_time"] = float(max_time)
    try:
        return base.replace(**changes)
    except TypeError as exc:  # an unknown field name reaches the dataclass
        raise ConfigError("axes", labels, f"names a field the configuration does not have ({exc})") from None



def _relative_to(source: str, where: str) -> str:
    """A ``.py`` file named in the TOML file ``source``, relative to that file's folder."""
    if where.endswith(".py") and not Path(where).is_absolute():
        here = Path(source).parent if source.endswith(".toml") else Path(".")
        return str(here / where)
    return where


def _import_plugins(specs: Any, source: str) -> None:
    """Import each ``experiment.plugins`` entry (a file relative to the TOML, or a module) for its
    registrations, and register what it defines at its top level (:func:`~swarmforage.plugins.register_defined`)."""
    from ..core.imports import load_module
    from ..plugins import register_defined

    if not isinstance(specs, list) or not all(isinstance(m, str) for m in specs):
        raise ConfigError("experiment.plugins", specs, "must be a list of \"file.py\" or \"package.module\" texts")
    for spec in specs:
        register_defined(load_module(_relative_to(source, spec), "experiment.plugins", "swarmforage_plugins", spec)[0])


def _run_function(meta: dict[str, Any], source: str, plugins):
    """``None`` (the plain simulation) or a :class:`~.runners.SimulationWithExtras` for ``collect`` / ``metrics``
    / the ``plugins`` the runs name."""
    from ..collect import Collect
    from ..metrics import get_metric, load_metric

    every = meta.get("collect")
    collect = None
    if every is not None:
        if isinstance(every, bool) or not isinstance(every, int) or every < 1:
            raise ConfigError("experiment.collect", every, "must be a number of steps >= 1 (40 = 1 s at dt = 0.025 s)")
        collect = Collect(every=every)
    specs = meta.get("metrics", [])
    if not isinstance(specs, list) or not all(isinstance(m, str) for m in specs):
        raise ConfigError("experiment.metrics", specs, "must be a list of metric names or \"file.py:NAME\" texts")
    names = []
    for spec in specs:
        where, sep, fn_name = spec.rpartition(":")
        names.append(load_metric(f"{_relative_to(source, where)}:{fn_name}" if sep else spec))
    metric = meta.get("metric")
    if metric is not None and metric not in names:
        raise ConfigError("experiment.metric", metric, "must be one of experiment.metrics (" + ", ".join(names) + ")"
                          if names else "needs experiment.metrics to list it")
    if collect is None and not names and not plugins:
        return None
    from .runners import SimulationWithExtras

    return SimulationWithExtras(collect, [(n, get_metric(n)) for n in names], plugins)


def metric_rows(runs, keys: tuple[str, ...], metric: str) -> list[dict[str, Any]]:
    """Per grid point: the runs with a stored value of ``metric``, its mean and 95 % t-interval (:func:`.stats.mean_ci`)."""
    from .stats import mean_ci
    from .tables import group_runs

    rows = []
    for labels, rs in group_runs(runs, keys):
        values = [r.metrics[metric] for r in rs if r.metrics and r.metrics.get(metric) is not None]
        ci = mean_ci(values)
        rows.append({**labels, "runs": ci.n, "mean": ci.mean, "ci_low": ci.low, "ci_high": ci.high})
    return rows


def _warm():
    from .runners import warm_simulation

    return warm_simulation
