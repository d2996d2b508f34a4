"""Per-step data: named reporters sampled every k steps into a long-format pandas DataFrame.

::

    import swarmforage as sf
    result = sf.simulate(sf.SimConfig(), seed=7, collect=40)   # every 40 steps = 1 s at dt = 0.025 s
    df = result.collected                                      # time, step, reporter, robot, value
    df[df.reporter == "picked"].plot(x="time", y="value")

A **reporter** is a plain function of the running :class:`~swarmforage.simulation.Simulation`
(its read-only views: ``positions``, ``modes``, ``broadcasts``, ``intensities``,
``picked_count``, ``delivered_count``, ``time`` …) returning

* a number — one row, ``robot`` = ``<NA>``;
* a mapping ``{part: number}`` — one row per part, reporter ``"name.part"``;
* an ``(n,)`` array — one row per robot (``robot`` = 0 … n−1).

Register one by name (:func:`register_reporter`) or pass it in ``Collect(extra={name: fn})``.
Reporters only read the swarm, so collecting never changes a result
(tests/test_collect.py). The built-in reporters (:data:`BUILTIN`):

``picked``, ``delivered``
    targets picked / delivered to the nest so far.
``robots.<state>``
    robots in each state of :data:`~swarmforage.modes.STATE_NAMES`.
``broadcasting.<signal>``
    robots broadcasting each signal of :data:`~swarmforage.modes.SIGNAL_NAMES` in the last step.
``intensity.<signal>``
    mean over robots of the filtered intensity of each signal at the last closed filter block
    (the ``I`` of SPEC §4: ``(1/n) Σ_i I_i``, arbitrary intensity units).
``area``
    fraction of the arena's 1 m × 1 m cells (``ceil(side)²`` of them) that have held a robot
    centre at a collection instant so far. It is sampled at the collection rate: at 1 Hz a
    robot drives at most 0.6 m between samples, less than a cell, so a passed cell is missed
    only when the path cuts its corner.

**When samples are taken.** ``every = k`` steps: at step 0 (before the first step), at every
step that is a multiple of k, and at the last step of the run (if it is not one already).
``time`` is ``step × run.dt`` s, the simulation's clock.
"""

from __future__ import annotations

import math
import re
import weakref
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

import numpy as np

from .config import ConfigError
from .modes import SIGNAL_NAMES, STATE_NAMES

__all__ = ["Collect", "Collector", "REPORTERS", "BUILTIN", "register_reporter", "as_collect", "frame_from_columns",
           "COLUMNS", "check_collect_out", "write_collected", "summary_lines", "columns_from_frame", "encode_collected", "decode_collected"]

#: Columns of a collected DataFrame, in order.
COLUMNS = ("time", "step", "reporter", "robot", "value")
#: Cell side (m) of the ``area`` reporter's grid.
AREA_CELL_M = 1.0

_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_.-]*$")


@dataclass(frozen=True)
class ReporterFactory:
    """How one run gets its reporter: ``make(sim)`` returns ``fn(sim) -> value`` (fresh state per run)."""

    name: str
    make: Callable[[Any], Callable[[Any], Any]]


class _Plain:
    """The factory of a stateless reporter: every run uses ``fn`` itself (picklable, for workers)."""

    def __init__(self, fn: Callable[[Any], Any]) -> None:
        self.fn = fn

    def __call__(self, sim) -> Callable[[Any], Any]:
        return self.fn


def _plain(fn: Callable[[Any], Any]) -> _Plain:
    return _Plain(fn)


def _picked(sim) -> int:
    return sim.picked_count


def _delivered(sim) -> int:
    return sim.delivered_count


_SNAPSHOT_KERNEL = None
_NS, _NB = len(STATE_NAMES), len(SIGNAL_NAMES)
#: Layout of the built-ins' snapshot vector: robots per state, broadcasting per signal, mean intensity per signal, area.
_ROBOTS, _BCAST, _INTENSITY, _AREA = 0, _NS, _NS + _NB, _NS + 2 * _NB


def _snapshot_kernel():
    """The compiled pass over the robots behind every built-in reporter (numba, cached; loaded on first use)."""
    global _SNAPSHOT_KERNEL
    if _SNAPSHOT_KERNEL is None:
        from .core.jit import kernel_jit

        @kernel_jit
        def snapshot(mode, bcast, intensity, pos, half, cell, cells, visited, out):
            """mode, bcast: (n,); intensity, pos: (n, 2); visited: (cells², ) bool; out: (_AREA + 1,) float64.

            out[_ROBOTS + s] = #{i: mode_i = s}; out[_BCAST + g] = #{i: bcast_i = g + 1};
            out[_INTENSITY + g] = (1/n) Σ_i I_{i,g} (summed in robot order); out[_AREA] += cells newly visited.
            """
            for j in range(_AREA):
                out[j] = 0.0
            n = mode.shape[0]
            for i in range(n):
                out[_ROBOTS + mode[i]] += 1.0
                if bcast[i] > 0:
                    out[_BCAST + bcast[i] - 1] += 1.0
                for g in range(_NB):
                    out[_INTENSITY + g] += intensity[i, g]
                # arena coordinates are centred, [-half, half]; a centre on the far edge belongs to the last cell
                a = min(max(int((pos[i, 0] + half) / cell), 0), cells - 1)
                b = min(max(int((pos[i, 1] + half) / cell), 0), cells - 1)
                if not visited[a * cells + b]:
                    visited[a * cells + b] = True
                    out[_AREA] += 1.0
            for g in range(_NB):
                out[_INTENSITY + g] /= max(n, 1)

        _SNAPSHOT_KERNEL = snapshot
    return _SNAPSHOT_KERNEL


class _BuiltinSnapshot:
    """One compiled pass per sample shared by the built-in reporters of a run (and the area's visited cells)."""

    def __init__(self, sim) -> None:
        self.side = float(sim.config.world.arena_side)
        self.cells = max(1, math.ceil(self.side / AREA_CELL_M))
        self.visited = np.zeros(self.cells * self.cells, dtype=np.bool_)
        self.out = np.zeros(_AREA + 1)
        self.step = -1
        self.kernel = _snapshot_kernel()

    def at(self, sim) -> np.ndarray:
        k = sim.step_count
        if k != self.step:
            self.step = k
            self.kernel(sim.modes, sim.broadcasts, sim.intensities, sim.positions, self.side / 2.0, AREA_CELL_M,
                        self.cells, self.visited, self.out)
        return self.out


_SNAPSHOTS: "weakref.WeakKeyDictionary[Any, _BuiltinSnapshot]" = weakref.WeakKeyDictionary()


class _Builtin:
    """The factory of a built-in reporter: it reads ``read(values, snapshot)`` from the run's shared snapshot."""

    def __init__(self, read: Callable[[np.ndarray, Any], Any]) -> None:
        self.read = read

    def __call__(self, sim) -> Callable[[Any], Any]:
        snap = _SNAPSHOTS.get(sim)
        if snap is None:
            snap = _SNAPSHOTS[sim] = _BuiltinSnapshot(sim)
        read = self.read
        return lambda s: read(snap.at(s), snap)


def _builtin(read: Callable[[np.ndarray, Any], Any]) -> _Builtin:
    return _Builtin(read)


def _robots(out, snap) -> dict[str, float]:
    return dict(zip(STATE_NAMES, out[_ROBOTS:_ROBOTS + _NS].tolist()))


def _broadcasting(out, snap) -> dict[str, float]:
    return dict(zip(SIGNAL_NAMES, out[_BCAST:_BCAST + _NB].tolist()))


def _intensity(out, snap) -> dict[str, float]:
    return dict(zip(SIGNAL_NAMES, out[_INTENSITY:_INTENSITY + _NB].tolist()))


def _area(out, snap) -> float:
    return float(out[_AREA]) / snap.visited.size


#: The built-in reporters, in the order they are reported.
BUILTIN: tuple[str, ...] = ("picked", "delivered", "robots", "broadcasting", "intensity", "area")

#: Every registered reporter by name (the built-ins use the same door as a user's).
REPORTERS: dict[str, ReporterFactory] = {
    "picked": ReporterFactory("picked", _plain(_picked)),
    "delivered": ReporterFactory("delivered", _plain(_delivered)),
    "robots": ReporterFactory("robots", _builtin(_robots)),
    "broadcasting": ReporterFactory("broadcasting", _builtin(_broadcasting)),
    "intensity": ReporterFactory("intensity", _builtin(_intensity)),
    "area": ReporterFactory("area", _builtin(_area)),
}


def _check_name(name: Any, field_name: str = "reporter") -> str:
    if not isinstance(name, str) or not _NAME.match(name):
        raise ConfigError(field_name, name, "must be a name of letters, digits, '_', '.' or '-' (not starting with a digit)")
    return name


def register_reporter(name: str, fn: Callable[[Any], Any], *, per_run: bool = False) -> None:
    """Make ``fn`` available to every collection by ``name`` (``Collect(reporters=["name"])``).

    ``fn(sim)`` returns a number, a ``{part: number}`` mapping or an ``(n,)`` array. With
    ``per_run=True``, ``fn(sim)`` is called once when a run starts and returns the reporter
    for that run (for reporters that keep state, like ``area``).
    """
    _check_name(name)
    if name in BUILTIN:
        raise ConfigError("reporter", name, "is a built-in reporter; choose another name")
    if not callable(fn):
        raise ConfigError(f"reporter {name}", type(fn).__name__, "must be a function of the simulation")
    REPORTERS[name] = ReporterFactory(name, fn if per_run else _plain(fn))


@dataclass(frozen=True)
class Collect:
    """What to collect: ``every`` k steps (int >= 1), the ``reporters`` by name or as ``{name: fn}``.

    ``reporters=None`` means the built-ins (:data:`BUILTIN`); ``extra`` adds to them. A
    function given here is carried to sweep workers by value (cloudpickle), so it may be
    defined in a notebook.
    """

    every: int = 40
    reporters: tuple[str, ...] | None = None
    extra: Mapping[str, Callable[[Any], Any]] = field(default_factory=dict)
    _factories: tuple[ReporterFactory, ...] = field(default=(), init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if isinstance(self.every, bool) or not isinstance(self.every, (int, np.integer)) or self.every < 1:
            raise ConfigError("collect.every", self.every, "must be an integer number of steps >= 1")
        object.__setattr__(self, "every", int(self.every))
        if self.reporters is not None:
            names = (self.reporters,) if isinstance(self.reporters, str) else tuple(self.reporters)
            for name in names:
                if _check_name(name) not in REPORTERS:
                    raise ConfigError("collect.reporters", name, "must be one of " + ", ".join(REPORTERS)
                                      + " (or registered with register_reporter)")
            object.__setattr__(self, "reporters", names)
        for name, fn in dict(self.extra).items():
            _check_name(name)
            if not callable(fn):
                raise ConfigError(f"collect.extra.{name}", type(fn).__name__, "must be a function of the simulation")
        object.__setattr__(self, "extra", dict(self.extra))
        # resolved now, so that a spec sent to a worker carries its reporters (registered there or not)
        names = BUILTIN if self.reporters is None else self.reporters
        object.__setattr__(self, "_factories", tuple([REPORTERS[n] for n in names] +
                                                     [ReporterFactory(n, _plain(fn)) for n, fn in self.extra.items()]))

    def factories(self) -> list[ReporterFactory]:
        """The reporters of this spec, as resolved when it was made."""
        return list(self._factories)


def as_collect(value: Any) -> Collect | None:
    """``None``, an int k (every k steps, built-in reporters) or a :class:`Collect`."""
    if value is None or isinstance(value, Collect):
        return value
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ConfigError("collect", value, "must be a number of steps >= 1 or a swarmforage.collect.Collect")
    return Collect(every=int(value))


class Collector:
    """Samples the reporters of one run; :meth:`frame` gives the long-format DataFrame."""

    def __init__(self, spec: Collect, sim) -> None:
        self.spec = spec
        self.every = spec.every
        self.dt = float(sim.config.run.dt)
        self._reporters = [(f.name, f.make(sim)) for f in spec.factories()]
        self.steps: list[int] = []
        self.names: list[str] = []
        self._index: dict[str, int] = {}
        self._parts: dict[str, tuple[tuple, list[int]]] = {}  # reporter -> (its last part names, their codes)
        self.reporter: list[int] = []
        self.robot: list[int] = []
        self.value: list[float] = []
        self.last_step = -1

    def _code(self, name: str) -> int:
        code = self._index.get(name)
        if code is None:
            code = self._index[name] = len(self.names)
            self.names.append(name)
        return code

    def sample(self, sim) -> None:
        """Record every reporter's value now (once per step)."""
        k = sim.step_count
        if k == self.last_step:
            return
        self.last_step = k
        steps, rep, rob, val = self.steps, self.reporter, self.robot, self.value
        for name, fn in self._reporters:
            out = fn(sim)
            kind = type(out)
            if kind is int or kind is float:  # the common case first: abc checks cost µs
                steps.append(k); rep.append(self._code(name)); rob.append(-1); val.append(float(out))
            elif kind is dict or isinstance(out, Mapping):
                parts = tuple(out)
                known = self._parts.get(name)
                if known is None or known[0] != parts:
                    known = self._parts[name] = (parts, [self._code(f"{name}.{p}") for p in parts])
                m = len(parts)
                steps.extend([k] * m); rep.extend(known[1]); rob.extend([-1] * m); val.extend(map(float, out.values()))
            elif isinstance(out, np.ndarray) and out.ndim == 1:
                code = self._code(name)
                m = out.shape[0]
                steps.extend([k] * m); rep.extend([code] * m); rob.extend(range(m)); val.extend(out.astype(float).tolist())
            else:
                try:
                    v = float(out)
                except (TypeError, ValueError):
                    raise ConfigError(f"reporter {name}", type(out).__name__,
                                      "must return a number, a {part: number} mapping or an (n,) array") from None
                steps.append(k); rep.append(self._code(name)); rob.append(-1); val.append(v)

    def columns(self) -> dict[str, Any]:
        """The samples as plain lists (what travels from workers and into the ledger)."""
        return {"dt": self.dt, "names": list(self.names), "step": self.steps, "reporter": self.reporter,
                "robot": self.robot, "value": self.value}

    def frame(self):
        return frame_from_columns(self.columns())


def frame_from_columns(cols: Mapping[str, Any]):
    """The long-format DataFrame of :data:`COLUMNS` from :meth:`Collector.columns`.

    ``reporter`` is categorical, ``robot`` a nullable integer (``<NA>`` for swarm-level values).
    """
    import pandas as pd

    step = np.asarray(cols["step"], dtype=np.int64)
    names = list(cols["names"])
    r = np.asarray(cols["robot"], dtype=np.int64)
    robot = pd.arrays.IntegerArray(r, r < 0)  # masked where swarm-level (-1)
    codes = np.asarray(cols["reporter"], dtype=np.int64)
    return pd.DataFrame({
        "time": step * float(cols["dt"]),
        "step": step,
        "reporter": pd.Categorical.from_codes(codes, categories=names) if names else pd.Categorical([]),
        "robot": robot,
        "value": np.asarray(cols["value"], dtype=np.float64),
    })


def columns_from_frame(frame, dt: float) -> dict[str, Any]:
    """Inverse of :func:`frame_from_columns` (the compact columns of a collected DataFrame)."""
    cat = frame["reporter"].astype("category")
    return {"dt": float(dt), "names": [str(c) for c in cat.cat.categories],
            "step": frame["step"].astype("int64").tolist(), "reporter": cat.cat.codes.astype("int64").tolist(),
            "robot": frame["robot"].fillna(-1).astype("int64").tolist(), "value": frame["value"].astype(float).tolist()}


def encode_collected(cols: Mapping[str, Any]) -> bytes:
    """zlib-compressed canonical JSON of :meth:`Collector.columns` (floats round-trip exactly)."""
    import json
    import zlib

    return zlib.compress(json.dumps(cols, separators=(",", ":"), allow_nan=True).encode(), 6)


def decode_collected(blob: bytes) -> dict[str, Any]:
    import json
    import zlib

    return json.loads(zlib.decompress(blob).decode())


#: File suffixes :func:`write_collected` writes.
OUT_SUFFIXES = (".csv", ".parquet")


def check_collect_out(every: Any, path: str | None, json_mode: bool = False) -> None:
    """The command line's ``--collect STEPS [--collect-out PATH]``, checked before the run starts."""
    import os
    from pathlib import Path

    if every is None:
        raise ConfigError("--collect", None, "is needed with --collect-out (a number of steps, e.g. 40 = 1 s)")
    if isinstance(every, bool) or not isinstance(every, int) or every < 1:
        raise ConfigError("--collect", every, "must be an integer number of steps >= 1 (40 = 1 s at dt = 0.025 s)")
    if path is None:
        if json_mode:
            raise ConfigError("--collect-out", None, "is needed with --collect --json (a .csv or .parquet path)")
        return
    if not path.endswith(OUT_SUFFIXES):
        raise ConfigError("--collect-out", path, "must end in " + " or ".join(OUT_SUFFIXES))
    parent = Path(path).resolve().parent
    if not parent.is_dir() or not os.access(parent, os.W_OK):
        raise ConfigError("--collect-out", path, f"must be a writable path (folder {parent} does not exist or is read-only)")


def write_collected(frame, path: str) -> None:
    """Write a collected DataFrame as CSV or Parquet (by the suffix; ``reporter`` as text)."""
    out = frame.assign(reporter=frame["reporter"].astype(str))
    if str(path).endswith(".parquet"):
        out.to_parquet(path, index=False)
    else:
        out.to_csv(path, index=False)


def summary_lines(frame, path: str | None) -> list[str]:
    """What ``run --collect`` prints: where the table went, or each swarm-level reporter's last value."""
    samples = frame["step"].nunique()
    lines = [f"  collected {samples} samples of {frame['reporter'].nunique()} reporters" +
             (f" -> {path}" if path else "")]
    if not path:
        last = frame[frame["robot"].isna()].groupby("reporter", observed=True).last()
        lines += [f"    {name:<24} {row.value:g}" for name, row in last.iterrows()]
    return lines
