"""The experiment interface: a grid of run specs, their seeds and keys, a table and a figure.

An :class:`Experiment` is data. Its ``grid`` turns resolved options into grid points
(labels + full resolved configuration); :meth:`Experiment.specs` repeats each point
``reps`` times and gives every repetition its seed and key; the ``run`` function turns one
``(config_json, seed)`` into a result JSON (for the foraging experiments
``simulate(config, seed).to_json()``); the ``table`` function reads stored runs and the
``plot`` function draws a table. Data flows one way::

    options -> grid points -> run specs -> executor(run) -> result JSON -> store -> table -> figure

Seeds and keys depend on nothing but the run itself, never on the worker, the order or the
executor:

- ``seed = int(sha256("{experiment}/{config_key}/{rep}")[:8 bytes]) mod 2**63``
  (big-endian, top bit cleared), where ``config_key = sha256(config_json)``;
- ``run_key = sha256('{"config":<config>,"seed":<seed>}')`` of the canonical JSON
  (sorted keys, no spaces), so it covers the full resolved configuration and the seed.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

from ..config import ConfigError

__all__ = ["GridOptions", "Resolved", "QuickSettings", "GridPoint", "RunSpec", "Experiment",
           "canonical_json", "config_key", "run_seed", "run_key", "DEFAULT_REPS"]

#: Repetitions per grid point in the study.
DEFAULT_REPS = 30


def canonical_json(data: Any) -> str:
    """Sorted keys, no spaces: equal data give equal text (the basis of every key)."""
    return json.dumps(data, sort_keys=True, separators=(",", ":"))


def config_key(config_json: str) -> str:
    """SHA-256 (hex) of a canonical config JSON; equals :meth:`SimConfig.key` for simulations."""
    return hashlib.sha256(config_json.encode()).hexdigest()


def run_seed(experiment: str, key: str, rep: int) -> int:
    """The seed of repetition ``rep`` of config ``key`` in ``experiment``: first 8 bytes of a SHA-256, < 2**63."""
    digest = hashlib.sha256(f"{experiment}/{key}/{int(rep)}".encode()).digest()
    return int.from_bytes(digest[:8], "big") & (2**63 - 1)


def run_key(config_json: str, seed: int) -> str:
    """SHA-256 of ``{"config": <config>, "seed": <seed>}`` in canonical JSON: the ledger's primary key."""
    text = '{"config":' + config_json + ',"seed":' + str(int(seed)) + "}"
    return hashlib.sha256(text.encode()).hexdigest()


@dataclass(frozen=True)
class GridOptions:
    """What the user asked for; ``None`` = the experiment's default (or its quick default)."""

    reps: int | None = None
    worlds: tuple[str, ...] | None = None
    algorithms: tuple[str, ...] | None = None
    quick: bool = False
    max_time: float | None = None  # s of simulated time per run
    profile: str = "paper"  # the §9 switches every run starts from: "paper" (the study's text) or "original" (its code)

    def __post_init__(self):
        from ..config import PROFILES

        if self.profile not in PROFILES:
            raise ConfigError("--profile", self.profile, "must be one of " + ", ".join(PROFILES))
        if self.reps is not None and (isinstance(self.reps, bool) or not isinstance(self.reps, int) or self.reps < 1):
            raise ConfigError("--reps", self.reps, "must be an integer >= 1")
        if self.max_time is not None and not (self.max_time > 0):
            raise ConfigError("--max-time", self.max_time, "must be > 0 (simulated seconds)")


@dataclass(frozen=True)
class QuickSettings:
    """The ``--quick`` variant: fewer repetitions, a shorter time limit, fewer worlds, a coarser grid."""

    reps: int
    max_time: float | None = None  # s; None keeps the full limit
    worlds: tuple[str, ...] | None = None  # None keeps the full list
    algorithms: tuple[str, ...] | None = None
    note: str = ""  # how the grid itself is coarser, in words (for reports)


@dataclass(frozen=True)
class Resolved:
    """Options after defaults: what the grid function receives."""

    reps: int
    worlds: tuple[str, ...]
    algorithms: tuple[str, ...]
    quick: bool
    max_time: float | None  # s; None = the configuration's own limit
    profile: str = "paper"


@dataclass(frozen=True)
class GridPoint:
    """One configuration of the grid: its labels (coordinates) and its full resolved config (a JSON-ready dict)."""

    labels: Mapping[str, Any]
    config: Mapping[str, Any]


@dataclass(frozen=True)
class RunSpec:
    """One run to do: what the executor sends to the run function and what the store records."""

    experiment: str  # seed namespace = the store's ``experiment`` column
    labels_json: str
    rep: int
    config_json: str
    config_key: str
    seed: int
    run_key: str

    @property
    def labels(self) -> dict[str, Any]:
        return json.loads(self.labels_json)


def _no_plot(table, ax=None):  # pragma: no cover - placeholder for experiments without a figure
    raise ConfigError("plot", "none", "this experiment has no figure")


@dataclass(frozen=True)
class Experiment:
    """An experiment of the study (SPEC §8) or a user sweep, as data.

    Attributes
    ----------
    name : registry name, e.g. ``"foraging"``.
    title : one line for tables and reports.
    figure : the study's figure number(s) the plot reproduces, e.g. ``"6"``.
    grid : ``grid(resolved) -> list[GridPoint]``.
    table : ``table(runs) -> Table`` from the stored runs (:class:`~swarmforage.store.StoredRun`)
        of :attr:`namespace` that belong to the grid.
    plot : ``plot(table, ax=None) -> Figure``.
    run : picklable ``run(config_json, seed) -> result_json`` executed by the workers.
    warm : picklable ``warm()`` each worker calls once before its first run (e.g. load the
        compiled kernel), or ``None``.
    worlds, algorithms : allowed values of ``--worlds`` / ``--algorithms`` (empty = the option
        does not apply); ``default_worlds`` / ``default_algorithms`` when not given (``None``,
        the default: all allowed values).
    default_reps : repetitions per grid point (the study's 30).
    quick : the ``--quick`` variant.
    runs_of : share the runs (seeds and store rows) of another experiment, e.g. robustness
        is computed from the foraging runs; ``None`` = its own.
    needs_results : the table reads full result JSON, not only t_90 / censored.
    """

    name: str
    title: str
    grid: Callable[[Resolved], list[GridPoint]]
    table: Callable[..., Any]
    plot: Callable[..., Any] = _no_plot
    run: Callable[[str, int], str] | None = None
    warm: Callable[[], None] | None = None
    figure: str = ""
    worlds: tuple[str, ...] = ()
    default_worlds: tuple[str, ...] | None = None
    algorithms: tuple[str, ...] = ()
    default_algorithms: tuple[str, ...] | None = None
    default_reps: int = DEFAULT_REPS
    quick: QuickSettings = field(default_factory=lambda: QuickSettings(reps=3))
    runs_of: str | None = None
    needs_results: bool = False
    description: str = ""

    def __post_init__(self):
        if self.default_worlds is None:
            object.__setattr__(self, "default_worlds", tuple(self.worlds))
        if self.default_algorithms is None:
            object.__setattr__(self, "default_algorithms", tuple(self.algorithms))
        if self.run is None:  # the foraging simulation, resolved here to keep this module kernel-free
            from .runners import run_simulation, warm_simulation

            object.__setattr__(self, "run", run_simulation)
            if self.warm is None:
                object.__setattr__(self, "warm", warm_simulation)

    @property
    def namespace(self) -> str:
        """The store's ``experiment`` value (and seed namespace) of this experiment's runs."""
        return self.runs_of or self.name

    # -- options ------------------------------------------------------------------
    def resolve(self, options: GridOptions | None = None) -> Resolved:
        """Apply defaults (quick ones under ``--quick``) and check ``--worlds`` / ``--algorithms``."""
        o = options or GridOptions()
        q = self.quick if o.quick else None
        worlds = self._choose("--worlds", o.worlds, self.worlds, (q.worlds if q else None) or self.default_worlds or ())
        algorithms = self._choose("--algorithms", o.algorithms, self.algorithms,
                                  (q.algorithms if q else None) or self.default_algorithms or ())
        reps = o.reps or (q.reps if q else self.default_reps)
        max_time = o.max_time if o.max_time is not None else (q.max_time if q else None)
        return Resolved(reps=reps, worlds=worlds, algorithms=algorithms, quick=o.quick, max_time=max_time,
                        profile=o.profile)

    def _choose(self, flag: str, given, allowed: tuple[str, ...] | None, default: tuple[str, ...]) -> tuple[str, ...]:
        if given is None:
            return tuple(default)
        if not allowed:
            raise ConfigError(flag, ",".join(given), f"does not apply to experiment {self.name}")
        if not given:
            raise ConfigError(flag, "", "must name at least one of " + ", ".join(allowed))
        for value in given:
            if value not in allowed:
                raise ConfigError(flag, value, f"must be one of {', '.join(allowed)} for experiment {self.name}")
        return tuple(dict.fromkeys(given))

    # -- grid -> run specs ----------------------------------------------------------
    def points(self, options: GridOptions | Resolved | None = None) -> list[GridPoint]:
        """The grid for these options; two points with the same configuration are an error."""
        resolved = options if isinstance(options, Resolved) else self.resolve(options)
        pts = self.grid(resolved)
        seen: dict[str, Mapping[str, Any]] = {}
        for p in pts:
            key = config_key(canonical_json(p.config))
            if key in seen:
                raise ConfigError(f"experiment {self.name}", dict(p.labels),
                                  f"has the same configuration as {dict(seen[key])}; grid points must differ")
            seen[key] = p.labels
        return pts

    def specs(self, options: GridOptions | Resolved | None = None) -> list[RunSpec]:
        """Every run of the grid: each point × repetitions ``0 … reps−1``, in grid order."""
        resolved = options if isinstance(options, Resolved) else self.resolve(options)
        out = []
        for p in self.points(resolved):
            cj = canonical_json(p.config)
            ck = config_key(cj)
            lj = canonical_json(dict(p.labels))
            for rep in range(resolved.reps):
                seed = run_seed(self.namespace, ck, rep)
                out.append(RunSpec(self.namespace, lj, rep, cj, ck, seed, run_key(cj, seed)))
        return out

    def config_keys(self, options: GridOptions | Resolved | None = None) -> set[str]:
        """Config keys of the grid (which stored runs belong to these options)."""
        return {config_key(canonical_json(p.config)) for p in self.points(options)}
