"""The TOML file of ``swarmforage tune SPEC.toml`` (docs/design.md "The spec file").

::

    [tune]
    budget = 2000                      # runs the search may spend, reference runs included
    method = "race"                    # "race" (iterated racing) or "tpe" (Optuna TPE + pruning)
    metric = "t_90"                    # or a registered custom metric
    reference = { "controller.kind" = "rw" }   # the normalising configuration; false: raw values
    seed = 0                           # seeds the search's sampling
    validate = 10                      # fresh repetitions per instance for the validation (0: none)
    store = "tune.sqlite"              # the ledger (relative to this file); --store overrides
    plugins = ["levy.py:LEVY"]         # FILE.py:NAME registers that Controller; FILE.py or a module
                                       # is imported for its registrations (paths relative to this file)
    initial = [{ "controller.mu" = 2.0 }]          # candidates raced from the start
    compare = { study = { "controller.a_m" = 4 } } # named candidates validated beside the elites
    race = { first_test = 5, each_test = 1, alpha = 0.05, test = "friedman" }

    [base]                             # a SimConfig table, as `show-config` prints it
    swarm = { n_robots = 36 }

    [space]                            # field = a list (categorical) or a range table
    "controller.a_m" = [1, 2, 4, 6, 8, 10]
    "controller.a_d" = { real = [1, 1000], log = true }
    "comm.queue" = { integer = [1, 40] }

    [instances]                        # axes whose product are the instances
    world = ["One50m", "Uniform50m"]

Only ``budget`` (or ``--budget``), ``[space]`` and ``[instances]`` are required.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..config import ConfigError, SimConfig, read_toml
from .racing import RaceSettings
from .space import Integer, Real

__all__ = ["load_tune_spec", "tune_spec", "TUNE_KEYS"]

#: Keys of the ``[tune]`` table.
TUNE_KEYS = ("budget", "method", "metric", "reference", "seed", "validate", "store", "plugins", "initial", "compare",
             "race")
_RANGE_KEYS = ("real", "integer", "log")


def load_tune_spec(path: str | Path) -> dict[str, Any]:
    """Read a spec file into the keyword arguments of :func:`swarmforage.tune` (module docstring)."""
    p = Path(path)
    data = read_toml(p, "spec file")
    return tune_spec(data, folder=p.parent)


def _dimension(name: str, value: Any) -> Any:
    if isinstance(value, list):
        return value
    if isinstance(value, dict):
        unknown = set(value) - set(_RANGE_KEYS)
        kinds = [k for k in ("real", "integer") if k in value]
        if unknown or len(kinds) != 1:
            raise ConfigError(f"space.{name}", value, "must be a list of values or { real = [lo, hi] } / "
                              "{ integer = [lo, hi] }, optionally with log = true")
        ends = value[kinds[0]]
        if not isinstance(ends, list) or len(ends) != 2:
            raise ConfigError(f"space.{name}.{kinds[0]}", ends, "must be [lo, hi]")
        log = value.get("log", False)
        try:
            return (Real if kinds[0] == "real" else Integer)(ends[0], ends[1], log=log)
        except ConfigError as exc:
            raise ConfigError(f"space.{name}", value, str(exc)) from None
    raise ConfigError(f"space.{name}", value, "must be a list of values or a range table { real = [lo, hi] }")


def _plugins(specs: Any, folder: Path) -> None:
    from ..controllers import load_controller
    from ..core.imports import load_module

    if not isinstance(specs, list) or not all(isinstance(s, str) for s in specs):
        raise ConfigError("tune.plugins", specs, "must be a list of \"file.py:NAME\", \"file.py\" or \"package.module\"")
    for spec in specs:
        where, _, name = spec.partition(":")
        if where.endswith(".py") and not Path(where).is_absolute():
            where = str(folder / where)
        if name:
            load_controller(f"{where}:{name}")
        else:
            load_module(where, "tune.plugins", "swarmforage_plugins", spec)


def _table(data: dict[str, Any], key: str) -> dict[str, Any]:
    value = data.get(key) or {}
    if not isinstance(value, dict):
        raise ConfigError(key, value, f"must be a table ([{key}] in TOML)")
    return value


def tune_spec(data: dict[str, Any], folder: str | Path = ".") -> dict[str, Any]:
    """A parsed spec table as :func:`swarmforage.tune` keyword arguments (``budget`` may be missing)."""
    folder = Path(folder)
    unknown = set(data) - {"tune", "base", "space", "instances"}
    if unknown:
        raise ConfigError("spec", sorted(unknown)[0], "unknown table; allowed: tune, base, space, instances")
    meta = _table(data, "tune")
    for key in meta:
        if key not in TUNE_KEYS:
            raise ConfigError(f"tune.{key}", meta[key], "unknown key; allowed: " + ", ".join(TUNE_KEYS))
    _plugins(meta.get("plugins", []), folder)
    out: dict[str, Any] = {"base": SimConfig.from_dict(_table(data, "base"))}
    space = _table(data, "space")
    if not space:
        raise ConfigError("space", space, "must name at least one field, e.g. \"controller.a_m\" = [1, 2, 4]")
    out["space"] = {k: _dimension(k, v) for k, v in space.items()}
    instances = _table(data, "instances")
    if not instances:
        raise ConfigError("instances", instances, "must name at least one axis, e.g. world = [\"One50m\"]")
    out["instances"] = instances
    for key in ("budget", "seed", "validate"):
        if key in meta:
            v = meta[key]
            if isinstance(v, bool) or not isinstance(v, int) or v < (1 if key == "budget" else 0):
                raise ConfigError(f"tune.{key}", v, f"must be an integer >= {1 if key == 'budget' else 0}")
            out[key] = v
    for key in ("method", "metric"):
        if key in meta:
            if not isinstance(meta[key], str):
                raise ConfigError(f"tune.{key}", meta[key], "must be a text")
            out[key] = meta[key]
    if "reference" in meta:
        ref = meta["reference"]
        if ref is False:
            out["reference"] = None
        elif isinstance(ref, dict) and ref:
            out["reference"] = ref
        else:
            raise ConfigError("tune.reference", ref, "must be a table of fields, e.g. { \"controller.kind\" = \"rw\" }, "
                              "or false for raw values")
    if "store" in meta:
        if not isinstance(meta["store"], str):
            raise ConfigError("tune.store", meta["store"], "must be a path")
        out["store"] = str(folder / meta["store"])
    if "initial" in meta:
        if not isinstance(meta["initial"], list) or not all(isinstance(c, dict) for c in meta["initial"]):
            raise ConfigError("tune.initial", meta["initial"], "must be a list of tables of fields")
        out["initial"] = meta["initial"]
    if "compare" in meta:
        if not isinstance(meta["compare"], dict) or not all(isinstance(c, dict) for c in meta["compare"].values()):
            raise ConfigError("tune.compare", meta["compare"], "must be a table of named tables of fields")
        out["compare"] = meta["compare"]
    if "race" in meta:
        race = meta["race"]
        if not isinstance(race, dict):
            raise ConfigError("tune.race", race, "must be a table, e.g. { first_test = 5, alpha = 0.05 }")
        allowed = ("first_test", "each_test", "alpha", "test", "n_iterations", "n_min")
        for k in race:
            if k not in allowed:
                raise ConfigError(f"tune.race.{k}", race[k], "unknown key; allowed: " + ", ".join(allowed))
        out["settings"] = RaceSettings(**race)
    return out
