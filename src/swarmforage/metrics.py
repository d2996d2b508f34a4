"""End-of-run custom metrics: named functions of a :class:`~swarmforage.result.RunResult`.

::

    import swarmforage as sf

    def delivered_share(result):          # any float from the finished run
        return result.delivered / len(result.pick_times)

    sf.register_metric("delivered_share", delivered_share)
    df = sf.sweep(base, axes={...}, metrics=["delivered_share"])   # a column of the DataFrame

A metric is computed in the worker right after its run (from the ``RunResult`` in memory),
travels back with the result and is stored beside the run in the ledger's ``metrics`` table
(:meth:`swarmforage.store.Store.metrics`); it becomes a column of :func:`swarmforage.sweep`
and ``Store.to_pandas`` frames and, in user experiments (``[experiment] metrics = [...]``,
``metric = "name"``), the value their tables and figures show instead of t_90.

Functions reach worker processes by value (cloudpickle, as Dask ships tasks), so a metric
defined in a notebook or a script works with the ``local`` and ``dask`` executors alike; a
metric from a file (``path/to/file.py:NAME``, :func:`load_metric`) is re-imported by path.
"""

from __future__ import annotations

import math
import numbers
import re
from collections.abc import Mapping
from typing import Any, Callable, Iterable

import numpy as np

from .config import ConfigError
from .core.imports import load_spec

__all__ = ["METRICS", "register_metric", "get_metric", "load_metric", "compute_metrics", "metric_value", "RESERVED"]

#: Registered metrics by name.
METRICS: dict[str, Callable[[Any], float]] = {}

#: Column names a metric may not take (those of a sweep row and of a stored run).
RESERVED = frozenset({"t_90", "t_end", "censored", "picked", "delivered", "steps", "seed", "rep", "run_key",
                      "experiment", "version", "distance_m", "profile", "world", "algorithm"})
_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def register_metric(name: str, fn: Callable[[Any], float]) -> Callable[[Any], float]:
    """Register ``fn(result: RunResult) -> float`` as the metric ``name`` (a Python identifier)."""
    if not isinstance(name, str) or not _NAME.match(name):
        raise ConfigError("metric", name, "must be a name of letters, digits and '_' (not starting with a digit)")
    if name in RESERVED or "." in name:
        raise ConfigError("metric", name, "is a built-in column name; choose another")
    if not callable(fn):
        raise ConfigError(f"metric {name}", type(fn).__name__, "must be a function of the RunResult")
    METRICS[name] = fn
    return fn


def get_metric(name: str) -> Callable[[Any], float]:
    if name not in METRICS:
        raise ConfigError("metric", name, "must be a registered metric (swarmforage.register_metric); registered: "
                          + (", ".join(METRICS) or "none"))
    return METRICS[name]


def load_metric(spec: str) -> str:
    """Register the metric ``NAME`` of ``"path/to/file.py:NAME"`` or ``"package.module:NAME"``; returns ``NAME``.

    A plain registered name is returned as it is.
    """
    if not isinstance(spec, str):
        raise ConfigError("metric", spec, "must be a registered name or path/to/file.py:NAME")
    if ":" not in spec:
        get_metric(spec)
        return spec
    module, name, path, _ = load_spec(spec, "metric", "swarmforage_metrics")
    where = str(path) if path is not None else spec.rpartition(":")[0]
    fn = getattr(module, name, None)
    if not callable(fn):
        raise ConfigError("metric", spec, f"{where} has no function named {name}")
    register_metric(name, fn)
    return name


def compute_metrics(result, functions: Iterable[tuple[str, Callable[[Any], float]]]) -> dict[str, float | None]:
    """``{name: float(fn(result))}``; a non-finite value or ``None`` is stored as ``None`` (NULL)."""
    out: dict[str, float | None] = {}
    for name, fn in functions:
        value = fn(result)
        out[name] = metric_value(f"metric {name}", value)
    return out


def metric_value(field_name: str, value: Any) -> float | None:
    """``value`` as a float for the ledger: a real number (int, float, numpy scalar), ``None`` for
    ``None`` or a non-finite float. A text (even ``"1.5"``), a mapping, a sequence, or an integer
    beyond a float's range (``10**400``) is a one-line :class:`ConfigError` naming ``field_name``."""
    if value is None:
        return None
    if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, (numbers.Real, np.generic)):
        raise ConfigError(field_name, _shown(value), "must return a number (or None)")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ConfigError(field_name, _shown(value), "must return a number (or None)") from None
    except OverflowError:
        raise ConfigError(field_name, _shown(value), "is beyond a float's range (about ±1.8e308)") from None
    return v if math.isfinite(v) else None


def _shown(value: Any) -> str:
    """A returned value as the error shows it: its type and at most 40 characters."""
    try:
        text = repr(value)
    except Exception:  # noqa: BLE001 - a value whose repr fails is still named by its type
        text = "?"
    if isinstance(value, int) and len(text) > 40:
        text = f"{text[:12]}… ({len(text)} digits)"
    return f"{type(value).__name__} {text[:40]}"
