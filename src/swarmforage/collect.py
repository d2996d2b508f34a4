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
import numbers
import re
import weakref
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

import numpy as np

from .config import ConfigError
from .modes import SIGNAL_NAMES, STATE_NAMES

__all__ = ["Collect", "Collector", "REPORTERS", "BUILTIN", "register_reporter", "as_collect", "frame_from_columns",
           "COLUMNS", "check_collect_out", "write_collected", "summary_lines", "columns_from_frame", "encode_collected", "decode_collected"]

#: Largest sampling interval, steps (the engine's step counter is an int64).
MAX_EVERY = 2**62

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


_SNAPSHOT_KERNEL = None
_NS, _NB = len(STATE_NAMES), len(SIGNAL_NAMES)
#: Layout of one sample row of the built-ins: step, picked, delivered, robots per state,
#: broadcasting per signal, mean intensity per signal, cells visited so far.
_STEP, _PICKED, _DELIVERED = 0, 1, 2
_ROBOTS = 3
_BCAST, _INTENSITY = _ROBOTS + _NS, _ROBOTS + _NS + _NB
_AREA = _INTENSITY + _NB
_WIDTH = _AREA + 1
#: Rows of the sample buffer the kernel fills before it returns to Python.
_BUFFER_ROWS = 1024


def _snapshot_kernel():
    """The compiled pass over the robots behind every built-in reporter (numba, cached; loaded on first use)."""
    global _SNAPSHOT_KERNEL
    if _SNAPSHOT_KERNEL is None:
        from .core.jit import kernel_jit

        @kernel_jit
        def snapshot(mode, bcast, curr, xy, half, cell, cells, visited, acc, out, r):
            """Row ``r`` of ``out`` (rows × _WIDTH, float64) from the swarm's arrays, as the engine holds them.

            mode, bcast: (n,); curr, xy: (2, n) (filtered intensity per signal, position in m);
            visited: (cells², ) bool; acc: (1,) cells visited so far (updated).

            out[r, _ROBOTS + s] = #{i: mode_i = s}; out[r, _BCAST + g] = #{i: bcast_i = g + 1};
            out[r, _INTENSITY + g] = (1/n) Σ_i I_{g,i} (summed in robot order);
            out[r, _AREA] = acc[0] += cells newly visited.
            """
            for j in range(_ROBOTS, _AREA):
                out[r, j] = 0.0
            n = mode.shape[0]
            for i in range(n):
                out[r, _ROBOTS + mode[i]] += 1.0
                if bcast[i] > 0:
                    out[r, _BCAST + bcast[i] - 1] += 1.0
                for g in range(_NB):
                    out[r, _INTENSITY + g] += curr[g, i]
                # arena coordinates are centred, [-half, half]; a centre on the far edge belongs to the last cell
                a = min(max(int((xy[0, i] + half) / cell), 0), cells - 1)
                b = min(max(int((xy[1, i] + half) / cell), 0), cells - 1)
                if not visited[a * cells + b]:
                    visited[a * cells + b] = True
                    acc[0] += 1.0
            for g in range(_NB):
                out[r, _INTENSITY + g] /= max(n, 1)
            out[r, _AREA] = acc[0]

        _SNAPSHOT_KERNEL = snapshot
    return _SNAPSHOT_KERNEL


_SAMPLING_LOOPS: dict[str, Callable[..., int]] = {}


def sampling_loop(run_until) -> Callable[..., int]:
    """The engine's run loop ``run_until`` with the built-in reporters sampled inside the kernel.

    ``loop(st, pr, cs, cp, step_limit, every, half, cell, cells, visited, acc, rows)`` steps
    like ``run_until`` and, at every step that is a multiple of ``every`` and at the step the run
    stops, writes one row of ``rows`` (:data:`_WIDTH` columns) — the same row
    :class:`_BuiltinSnapshot` computes from Python. It returns the rows filled; it returns
    early when ``rows`` is full. One loop is compiled per engine (numba, cached on disk).
    """
    key = run_until.py_func.__qualname__
    loop = _SAMPLING_LOOPS.get(key)
    if loop is None:
        from .core.jit import kernel_jit
        from .engine.kernel import stopped
        from .engine.state import DELIVERED, PICKED, STEP

        snapshot = _snapshot_kernel()

        def run_sampling(st, pr, cs, cp, step_limit, every, half, cell, cells, visited, acc, rows):
            counters = st.tallies.counters
            max_steps = pr.world.max_steps
            stop_count = pr.world.stop_count
            sw = st.swarm
            se = st.senses
            r = 0
            k = counters[STEP]
            while k < step_limit and not stopped(k, counters[PICKED], max_steps, stop_count) and r < rows.shape[0]:
                k = run_until(st, pr, cs, cp, min(step_limit, (k // every + 1) * every))
                if k % every == 0 or stopped(k, counters[PICKED], max_steps, stop_count):
                    rows[r, _STEP] = k
                    rows[r, _PICKED] = counters[PICKED]
                    rows[r, _DELIVERED] = counters[DELIVERED]
                    snapshot(sw.mode, se.bcast, se.curr, sw.xy, half, cell, cells, visited, acc, rows, r)
                    r += 1
            return r

        # one cache index per engine, like the engine's own functions (engine.kernel)
        run_sampling.__qualname__ = key.rsplit(".", 1)[0] + ".run_sampling"
        loop = _SAMPLING_LOOPS[key] = kernel_jit(run_sampling, label=f"run_sampling[{key}]")
    return loop


class _BuiltinSnapshot:
    """One compiled pass per sample shared by the built-in reporters of a run (and the area's visited cells)."""

    def __init__(self, sim) -> None:
        self.side = float(sim.config.world.arena_side)
        self.cells = max(1, math.ceil(self.side / AREA_CELL_M))
        self.visited = np.zeros(self.cells * self.cells, dtype=np.bool_)
        self.acc = np.zeros(1)
        self.out = np.zeros((1, _WIDTH))
        self.step = -1
        self.kernel = _snapshot_kernel()

    def kernel_args(self) -> tuple:
        """The arguments after ``every`` of :func:`sampling_loop`'s loop, but ``rows``."""
        return (self.side / 2.0, AREA_CELL_M, self.cells, self.visited, self.acc)

    def at(self, sim) -> np.ndarray:
        """The sample row (:data:`_WIDTH`) of the current step, computed once per step."""
        k = sim.step_count
        if k != self.step:
            self.step = k
            out = self.out
            out[0, _STEP], out[0, _PICKED], out[0, _DELIVERED] = k, sim.picked_count, sim.delivered_count
            self.kernel(sim.modes, sim.broadcasts, sim.intensities.T, sim.positions.T, *self.kernel_args(), out, 0)
        return self.out[0]


_SNAPSHOTS: "weakref.WeakKeyDictionary[Any, _BuiltinSnapshot]" = weakref.WeakKeyDictionary()


def _snapshot_of(sim) -> _BuiltinSnapshot:
    snap = _SNAPSHOTS.get(sim)
    if snap is None:
        snap = _SNAPSHOTS[sim] = _BuiltinSnapshot(sim)
    return snap


class _Builtin:
    """The factory of a built-in reporter: it reads columns ``start:stop`` of the run's sample row.

    ``parts`` names the columns (a ``{part: value}`` reporter) or is ``None`` (one number);
    ``per_cell`` divides by the number of arena cells (``area``).
    """

    def __init__(self, start: int, stop: int, parts: tuple[str, ...] | None = None, per_cell: bool = False) -> None:
        self.start, self.stop, self.parts, self.per_cell = start, stop, parts, per_cell

    def __call__(self, sim) -> Callable[[Any], Any]:
        snap = _snapshot_of(sim)
        if self.parts is not None:
            start, stop, parts = self.start, self.stop, self.parts
            return lambda s: dict(zip(parts, snap.at(s)[start:stop].tolist()))
        column, size = self.start, (snap.visited.size if self.per_cell else 1)
        return lambda s: float(snap.at(s)[column]) / size


#: The built-in reporters, in the order they are reported.
BUILTIN: tuple[str, ...] = ("picked", "delivered", "robots", "broadcasting", "intensity", "area")

#: Every registered reporter by name (the built-ins use the same door as a user's).
REPORTERS: dict[str, ReporterFactory] = {
    "picked": ReporterFactory("picked", _Builtin(_PICKED, _PICKED + 1)),
    "delivered": ReporterFactory("delivered", _Builtin(_DELIVERED, _DELIVERED + 1)),
    "robots": ReporterFactory("robots", _Builtin(_ROBOTS, _ROBOTS + _NS, STATE_NAMES)),
    "broadcasting": ReporterFactory("broadcasting", _Builtin(_BCAST, _BCAST + _NB, SIGNAL_NAMES)),
    "intensity": ReporterFactory("intensity", _Builtin(_INTENSITY, _INTENSITY + _NB, SIGNAL_NAMES)),
    "area": ReporterFactory("area", _Builtin(_AREA, _AREA + 1, per_cell=True)),
}


_REPORTER_RETURNS = "must return a number, a {part: number} mapping or an (n,) array of numbers"


def _sample_value(name: str, value: Any, part: Any = None) -> float:
    """One sample as a float: a real number (not a text, a nested mapping or a value beyond a float's range),
    else a one-line :class:`ConfigError` naming the reporter (and the part of its mapping)."""
    where = f"reporter {name}" if part is None else f"reporter {name}, part {part!r}"
    if isinstance(value, float):
        return value
    if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, (numbers.Real, np.generic)):
        raise ConfigError(where, type(value).__name__, _REPORTER_RETURNS)
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ConfigError(where, type(value).__name__, _REPORTER_RETURNS) from None
    except OverflowError:
        raise ConfigError(where, f"an int of {len(str(value))} digits", "is beyond a float's range (about ±1.8e308)") \
            from None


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
        if self.every > MAX_EVERY:  # the engine counts steps in int64: refused here, before any run
            raise ConfigError("collect.every", self.every, f"must be at most {MAX_EVERY} steps (2^62)")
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
    """Samples the reporters of one run; :meth:`frame` gives the long-format DataFrame.

    When every reporter is a built-in, the samples are rows of the one snapshot kernel, and the
    engine can take them itself between steps (:func:`sampling_loop`, :meth:`kernel_rows` /
    :meth:`take_rows`) instead of returning to Python at each sample; the rows — and the
    DataFrame — are the same either way (tests/test_collect.py).
    """

    def __init__(self, spec: Collect, sim, *, in_kernel: bool = True) -> None:
        self.spec = spec
        self.every = spec.every
        self.dt = float(sim.config.run.dt)
        factories = spec.factories()
        self._reporters = [(f.name, f.make(sim)) for f in factories]
        self.steps: list[int] = []
        self.names: list[str] = []
        self._index: dict[str, int] = {}
        self._parts: dict[str, tuple[tuple, list[int]]] = {}  # reporter -> (its last part names, their codes)
        self.reporter: list[int] = []
        self.robot: list[int] = []
        self.value: list[float] = []
        self.last_step = -1
        self.snapshot: _BuiltinSnapshot | None = None
        builtins = [f.make for f in factories if isinstance(f.make, _Builtin)]
        if in_kernel and len(builtins) == len(factories):
            self.snapshot = _snapshot_of(sim)
            self._row_layout(builtins, [f.name for f in factories])

    @property
    def in_kernel(self) -> bool:
        """Whether every reporter is a built-in, so the engine may fill the samples itself."""
        return self.snapshot is not None

    def _row_layout(self, builtins: list[_Builtin], names: list[str]) -> None:
        """Columns of a sample row each reported value comes from, its reporter code and divisor."""
        cols, codes, div = [], [], []
        cells = float(self.snapshot.visited.size) if self.snapshot is not None else 1.0
        for b, name in zip(builtins, names):
            for j in range(b.start, b.stop):
                cols.append(j)
                codes.append(self._code(name if b.parts is None else f"{name}.{b.parts[j - b.start]}"))
                div.append(cells if b.per_cell else 1.0)
        self._cols = np.array(cols, dtype=np.int64)
        self._codes, self._div = np.array(codes, dtype=np.int64), np.array(div, dtype=np.float64)
        self._rows = np.zeros((0, _WIDTH))

    def kernel_rows(self, max_steps: int) -> np.ndarray:
        """The buffer :func:`sampling_loop` fills (enough rows for a run of ``max_steps``, at most :data:`_BUFFER_ROWS`)."""
        if self._rows.shape[0] == 0:
            self._rows = np.zeros((min(_BUFFER_ROWS, max_steps // self.every + 2), _WIDTH))
        return self._rows

    def take_rows(self, rows: np.ndarray) -> None:
        """Record sample rows (:data:`_WIDTH` columns, from the kernel or :meth:`sample`), in step order."""
        r = rows.shape[0]
        if r == 0:
            return
        m = self._cols.shape[0]
        self.steps.extend(np.repeat(rows[:, _STEP].astype(np.int64), m).tolist())
        self.reporter.extend(np.tile(self._codes, r).tolist())
        self.robot.extend([-1] * (r * m))
        self.value.extend((rows[:, self._cols] / self._div).ravel().tolist())
        self.last_step = int(rows[r - 1, _STEP])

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
        if self.snapshot is not None:
            self.take_rows(self.snapshot.at(sim)[None, :])
            return
        self.last_step = k
        steps, rep, rob, val = self.steps, self.reporter, self.robot, self.value
        for name, fn in self._reporters:
            out = fn(sim)
            kind = type(out)
            if kind is float:  # the common case first: abc checks cost µs
                steps.append(k); rep.append(self._code(name)); rob.append(-1); val.append(out)
            elif kind is dict or isinstance(out, Mapping):
                parts = tuple(out)
                values = [_sample_value(name, out[p], p) for p in parts]
                known = self._parts.get(name)
                if known is None or known[0] != parts:
                    known = self._parts[name] = (parts, [self._code(f"{name}.{p}") for p in parts])
                m = len(parts)
                steps.extend([k] * m); rep.extend(known[1]); rob.extend([-1] * m); val.extend(values)
            elif isinstance(out, np.ndarray) and out.ndim == 1:
                if out.dtype.kind not in "biuf":
                    raise ConfigError(f"reporter {name}", f"an array of {out.dtype}", _REPORTER_RETURNS)
                code = self._code(name)
                m = out.shape[0]
                steps.extend([k] * m); rep.extend([code] * m); rob.extend(range(m)); val.extend(out.astype(float).tolist())
            else:
                v = _sample_value(name, out)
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
    if Path(path).is_dir():
        raise ConfigError("--collect-out", path, "is a folder; must be a file path")
    parent = Path(path).resolve().parent
    if not parent.is_dir() or not os.access(parent, os.W_OK):
        raise ConfigError("--collect-out", path, f"must be a writable path (folder {parent} does not exist or is read-only)")


def write_collected(frame, path: str) -> None:
    """Write a collected DataFrame as CSV or Parquet (by the suffix; ``reporter`` as text).

    Atomic (:func:`swarmforage.atomic.atomic_path`): written to a temporary file beside ``path`` and
    renamed when complete, so a failed write leaves the old file as it was; the error names ``path``."""
    from .atomic import atomic_path

    out = frame.assign(reporter=frame["reporter"].astype(str))
    with atomic_path(path) as tmp:
        if str(path).endswith(".parquet"):
            out.to_parquet(tmp, index=False)
        else:
            out.to_csv(tmp, index=False)


def summary_lines(frame, path: str | None) -> list[str]:
    """What ``run --collect`` prints: where the table went, or each swarm-level reporter's last value."""
    samples = frame["step"].nunique()
    lines = [f"  collected {samples} samples of {frame['reporter'].nunique()} reporters" +
             (f" -> {path}" if path else "")]
    if not path:
        last = frame[frame["robot"].isna()].groupby("reporter", observed=True).last()
        lines += [f"    {name:<24} {row.value:g}" for name, row in last.iterrows()]
    return lines
