"""The tuning objective: a candidate's metric on instances × repetitions, normalised by a reference.

::

    obj = Objective(base, instances={"world": ["One50m", "Uniform50m"]}, metric="t_90",
                    reference={"controller.kind": "rw"}, store="tune.sqlite")
    df = obj.evaluate([{"controller.a_m": 4}, {"controller.a_m": 8}], instance_ids=[0, 1], reps=[0, 1])

A *candidate* is a dict ``{field: value}`` over a space's keys (:mod:`.space`); an *instance*
is a dict of other fields (``{"world": "One50m"}``), one of the product of ``instances``' axes
(``dict[str, list]``, in axis order like a sweep's grid) or of an explicit ``list[dict]``. The
configuration of (candidate, instance) is :func:`.space.configure` of ``base`` with the instance's
fields and then the candidate's; the reference configuration of an instance is the same with
``reference`` instead of the candidate (the study normalises by Random Walk, ``{"controller.kind": "rw"}``).

Every evaluation is a ledger run. :meth:`Objective.evaluate` builds the run specs of every
(candidate × instance × rep) and of the reference runs, and runs the ones the store does not
hold through the sweep driver (:func:`~swarmforage.experiments.sweep.run_sweep`) on the local
or Dask executor, so an interrupted tune resumed with the same store reruns nothing already
stored and gets the same values.

Seeds: common random numbers. Instance ``i``, repetition ``r`` has one seed for every
candidate and for the reference::

    seed(i, r) = run_seed(namespace, sha256(canonical_json(instance_i)), r)

(:func:`~swarmforage.experiments.base.run_seed`: the first 8 bytes of
``sha256("{namespace}/{instance_key}/{r}")``, top bit cleared). It depends on the instance's
fields and the repetition only, never on the candidate or the order of evaluation, and it is
stored with each run (the ledger's ``seed``; ``run_key = sha256({config, seed})``), so every run
is reproducible from its stored configuration and seed. Validation on fresh seeds uses another
``namespace`` (:meth:`Objective.fresh`), which gives other seeds.

Values. ``metric="t_90"``: a run's ``t_90`` (s); a censored run (fewer than 90 % delivered
within ``run.max_time``) enters at its time limit ``t_end`` — a lower bound on its t_90 — and
is marked ``censored=True``. Any other metric is a registered custom metric
(:func:`swarmforage.register_metric`), computed in the worker; ``censored`` still says whether
the run hit its time limit, and a metric that returned nothing is NaN. The score of a run is
``value / reference_value`` of the reference run on the same (instance, rep) — lower is better
for t_90 — or ``value`` when ``reference`` is ``None``.
"""

from __future__ import annotations

import contextlib
import hashlib
import itertools
import json
import math
import tempfile
from pathlib import Path
from dataclasses import dataclass
from typing import Any, Callable, Iterable, Mapping, Sequence

from ..config import ConfigError, SimConfig
from ..executors import Executor
from ..experiments.base import Experiment, RunSpec, canonical_json, run_key, run_seed
from .space import check_space, configure

__all__ = ["Objective", "instance_list", "EVALUATION_COLUMNS", "DEFAULT_NAMESPACE"]

#: Columns of :meth:`Objective.evaluate`'s frame, in order.
EVALUATION_COLUMNS = ("candidate", "instance", "rep", "seed", "value", "censored", "reference_value",
                      "reference_censored", "score", "run_key", "reference_run_key")
#: The store namespace (``experiment``) and seed namespace of tuning runs.
DEFAULT_NAMESPACE = "design"


def instance_list(instances: Mapping[str, Sequence[Any]] | Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """``instances`` as a list of dicts: the product of a ``{axis: values}`` table (axis order, last
    axis fastest), or an explicit list of dicts as given."""
    if isinstance(instances, Mapping):
        if not instances:
            raise ConfigError("instances", instances, "must name at least one axis, e.g. {\"world\": [\"One50m\"]}")
        for axis, values in instances.items():
            if isinstance(values, (str, bytes)) or not isinstance(values, Sequence) or not values:
                raise ConfigError(f"instances.{axis}", values, "must be a non-empty list of values")
        keys = list(instances)
        return [dict(zip(keys, combo)) for combo in itertools.product(*(list(v) for v in instances.values()))]
    if isinstance(instances, (str, bytes)) or not isinstance(instances, Sequence) or not instances:
        raise ConfigError("instances", instances, "must be a table of axes or a non-empty list of tables")
    out = []
    for k, inst in enumerate(instances):
        if not isinstance(inst, Mapping):
            raise ConfigError(f"instances[{k}]", inst, "must be a table of fields, e.g. {\"world\": \"One50m\"}")
        out.append(dict(inst))
    return out


def _plain(value: Any) -> Any:
    """A JSON-ready Python value (NumPy scalars to int/float/bool)."""
    if hasattr(value, "item") and not isinstance(value, (list, tuple, dict, str)):
        return value.item()
    return value


class _Kept(Executor):
    """An executor shared by every evaluation of an objective: ``run_sweep`` closes its executor
    after each sweep, so this one's ``close`` waits for :meth:`Objective.close` (the workers
    start once and keep their loaded kernel)."""

    def __init__(self, inner: Executor):
        self.inner = inner
        self.name = inner.name
        self.workers = inner.workers
        self._started = False

    def start(self, warm=None) -> None:
        if not self._started:
            self.inner.start(warm)
            self._started = True

    def map(self, run, chunks):
        return self.inner.map(run, chunks)

    def close(self) -> None:
        pass

    def shutdown(self) -> None:
        if self._started:
            self.inner.close()
            self._started = False


@dataclass(frozen=True)
class _Runs(Experiment):
    """An experiment whose run specs are given (the objective's seeds), not made from a grid."""

    fixed: tuple[RunSpec, ...] = ()

    def specs(self, options=None) -> list[RunSpec]:
        return list(self.fixed)


def _no_grid(resolved):  # pragma: no cover - the specs are given
    return []


def _no_table(runs):  # pragma: no cover - tuning reads values, not tables
    raise ConfigError("table", "tuning runs", "have no table; read Objective.evaluate's frame")


class _Resources:
    """The ledger and the workers of an objective (and of its :meth:`Objective.fresh` copies)."""

    def __init__(self, store: str | Path | None, executor: Any, workers: int | None, scheduler: str | None):
        self.stack = contextlib.ExitStack()
        if store is None:
            tmp = self.stack.enter_context(tempfile.TemporaryDirectory(prefix="swarmforage-tune-"))
            store = Path(tmp) / "runs.sqlite"
        self.store_path = Path(store)
        self.executor, self.workers, self.scheduler = executor, workers, scheduler
        self.ledger: Any = None
        self.runner: _Kept | None = None

    def open(self) -> None:
        from ..executors import make_executor
        from ..store import open_store

        if self.ledger is None:
            self.ledger = open_store(self.store_path)
        if self.runner is None:
            inner = self.executor if isinstance(self.executor, Executor) else make_executor(
                self.executor, self.workers, self.scheduler)
            self.runner = _Kept(inner)

    def close(self) -> None:
        if self.runner is not None:
            self.runner.shutdown()
            self.runner = None
        if self.ledger is not None:
            self.ledger.close()
            self.ledger = None
        self.stack.close()


class Objective:
    """Evaluate candidates on instances × repetitions through the ledger (module docstring).

    Parameters
    ----------
    base : the configuration every run starts from.
    instances : ``{axis: values}`` (their product) or a list of dicts of fields.
    metric : ``"t_90"`` (censored runs at their time limit) or a registered custom metric.
    reference : the fields that make an instance's reference configuration; ``None``: raw values.
    store : ledger path (kept between calls: resumable); ``None``: a temporary ledger for the
        objective's lifetime.
    workers, executor, scheduler : as :func:`swarmforage.sweep` (``executor`` may also be an
        :class:`~swarmforage.executors.Executor` instance, e.g. ``InlineExecutor()``).
    namespace : the store's experiment name and seed namespace of the runs (the default
        ``"design"`` becomes ``"design-{metric}"`` for a custom metric: a run stores the metrics
        its sweep computed, so runs made for another metric cannot be reused).
    progress : called with each :class:`~swarmforage.experiments.sweep.Progress` of a sweep.

    Attributes
    ----------
    instances : the instance dicts (``instance`` ids index this list).
    requested : run keys of every run an evaluation asked for (the tuner's spent budget is
        ``len(requested)``: runs found in the store count as spent, so a resumed tune
        spends what the uninterrupted one did).
    """

    def __init__(self, base: SimConfig, instances: Mapping[str, Sequence[Any]] | Sequence[Mapping[str, Any]],
                 metric: str = "t_90", reference: Mapping[str, Any] | None = {"controller.kind": "rw"},  # noqa: B006
                 store: str | Path | None = None, workers: int | None = None, executor: Any = "local", *,
                 scheduler: str | None = None, namespace: str = DEFAULT_NAMESPACE,
                 progress: Callable[[Any], None] | None = None):
        if not isinstance(base, SimConfig):
            raise ConfigError("base", type(base).__name__, "must be a SimConfig")
        self.base = base
        self.instances = instance_list(instances)
        axes: dict[str, list] = {}
        for inst in self.instances:
            for k, v in inst.items():
                axes.setdefault(k, [])
                if not any(v == w and type(v) is type(w) for w in axes[k]):
                    axes[k].append(v)
        try:
            check_space(base, axes)
        except ConfigError as exc:
            raise ConfigError(exc.field_name.replace("space.", "instances.", 1), exc.value, exc.allowed) from None
        if reference is not None:
            if not isinstance(reference, Mapping) or not reference:
                raise ConfigError("reference", reference, "must be a table of fields, e.g. {\"controller.kind\": "
                                  "\"rw\"}, or None for raw metric values")
            try:
                check_space(base, {k: [v] for k, v in reference.items()})
            except ConfigError as exc:
                raise ConfigError(exc.field_name.replace("space.", "reference.", 1), exc.value, exc.allowed) from None
        self.reference = None if reference is None else dict(reference)
        self.metric = self._check_metric(metric)
        # a custom metric is stored only by the runs that computed it: its runs get their own namespace
        self.namespace = f"{namespace}-{metric}" if namespace == DEFAULT_NAMESPACE and metric != "t_90" else namespace
        self.progress = progress
        self.requested: set[str] = set()
        self._values: dict[str, tuple[float, bool]] = {}
        self._prefilled = False
        self._configs: dict[tuple[str, int], str] = {}
        self._res = _Resources(store, executor, workers, scheduler)

    @property
    def store_path(self) -> Path:
        """The ledger's path (a temporary one when no store was given)."""
        return self._res.store_path

    @staticmethod
    def _check_metric(metric: str) -> str:
        if metric == "t_90":
            return metric
        from ..metrics import get_metric

        get_metric(metric)  # ConfigError naming the registered ones
        return metric

    # -- lifetime --------------------------------------------------------------------------
    def __enter__(self) -> "Objective":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Stop the workers and close the ledger (a temporary one is deleted); shared with :meth:`fresh` copies."""
        self._res.close()

    def fresh(self, namespace: str) -> "Objective":
        """The same objective under another seed namespace (fresh seeds, e.g. for validation),
        sharing this one's ledger and workers; its :attr:`requested` starts empty."""
        if namespace == self.namespace:
            raise ConfigError("namespace", namespace, "must differ from this objective's to give fresh seeds")
        other = Objective.__new__(Objective)
        other.__dict__.update(self.__dict__)
        other.namespace = namespace
        other.requested = set()
        other._values = {}
        other._prefilled = False
        return other

    # -- configurations and seeds ----------------------------------------------------------
    def instance_key(self, instance_id: int) -> str:
        """SHA-256 of the instance's canonical JSON: the part of the seed that names the instance."""
        inst = self._instance(instance_id)
        return hashlib.sha256(canonical_json({k: _plain(v) for k, v in inst.items()}).encode()).hexdigest()

    def seed(self, instance_id: int, rep: int) -> int:
        """The seed of (instance, rep), the same for every candidate and the reference (module docstring)."""
        if isinstance(rep, bool) or int(rep) != rep or rep < 0:
            raise ConfigError("reps", rep, "must be integers >= 0")
        return run_seed(self.namespace, self.instance_key(instance_id), int(rep))

    def _instance(self, instance_id: int) -> dict[str, Any]:
        if isinstance(instance_id, bool) or int(instance_id) != instance_id or not 0 <= instance_id < len(self.instances):
            raise ConfigError("instance_ids", instance_id, f"must be integers in [0, {len(self.instances) - 1}]")
        return self.instances[int(instance_id)]

    def config(self, candidate: Mapping[str, Any] | None, instance_id: int) -> SimConfig:
        """The configuration of ``candidate`` on instance ``instance_id`` (``None``: the reference's)."""
        fields = self.reference if candidate is None else candidate
        return configure(self.base, {**self._instance(instance_id), **(fields or {})})

    def _config_json(self, candidate: Mapping[str, Any] | None, instance_id: int) -> str:
        label = canonical_json({k: _plain(v) for k, v in (candidate or {}).items()}) if candidate is not None else None
        key = (str(label), int(instance_id))
        if key not in self._configs:
            self._configs[key] = canonical_json(self.config(candidate, instance_id).to_dict())
        return self._configs[key]

    def _spec(self, candidate: Mapping[str, Any] | None, instance_id: int, rep: int) -> RunSpec:
        cj = self._config_json(candidate, instance_id)
        seed = self.seed(instance_id, rep)
        inst = {k: _plain(v) for k, v in self._instance(instance_id).items()}
        labels = {"instance": inst}
        if candidate is None:
            labels["reference"] = {k: _plain(v) for k, v in (self.reference or {}).items()}
        else:
            labels["candidate"] = {k: _plain(v) for k, v in candidate.items()}
        return RunSpec(self.namespace, canonical_json(labels), int(rep), cj,
                       hashlib.sha256(cj.encode()).hexdigest(), seed, run_key(cj, seed))

    def run_keys(self, candidates: Sequence[Mapping[str, Any]], instance_ids: Iterable[int],
                 reps: Iterable[int]) -> set[str]:
        """The run keys an :meth:`evaluate` of these would need (reference runs included)."""
        return {s.run_key for s in self._specs(candidates, list(instance_ids), list(reps))}

    def cost(self, candidates: Sequence[Mapping[str, Any]], instance_ids: Iterable[int], reps: Iterable[int]) -> int:
        """Runs that evaluating these would add to :attr:`requested` (the budget they spend)."""
        return len(self.run_keys(candidates, instance_ids, reps) - self.requested)

    def _specs(self, candidates, instance_ids, reps) -> list[RunSpec]:
        out = []
        for i in instance_ids:
            for r in reps:
                if self.reference is not None:
                    out.append(self._spec(None, i, r))
                for c in candidates:
                    out.append(self._spec(c, i, r))
        return out

    # -- evaluation -------------------------------------------------------------------------
    def start(self) -> None:
        """Open the ledger and start the workers now, so that they start up (spawn, import, load the
        kernel: seconds each) while the caller goes on; :meth:`evaluate` does it itself when needed.

        The workers are warmed as the first sweep would warm them: with the plain simulation's
        ``warm`` when the base and reference configurations of the first instance need no custom
        metric and no plug-in, else not at all.
        """
        from ..batch import _caller_hidden_from_spawn
        from ..experiments.runners import warm_simulation

        self._res.open()
        assert self._res.runner is not None
        configs = [self._config_json({}, 0)] + ([self._config_json(None, 0)] if self.reference is not None else [])
        warm = warm_simulation if self._run_function(configs) is None else None
        with _caller_hidden_from_spawn():
            self._res.runner.start(warm)

    def _run_function(self, config_jsons: Iterable[str]):
        """The plain simulation (``None``), or one with the custom metric and the plug-ins the
        configurations name."""
        from ..experiments.runners import SimulationWithExtras
        from ..plugins import in_use

        plugins = in_use(json.loads(cj) for cj in set(config_jsons))
        if self.metric == "t_90" and not plugins:
            return None
        from ..metrics import get_metric

        functions = [] if self.metric == "t_90" else [(self.metric, get_metric(self.metric))]
        return SimulationWithExtras(None, functions, plugins)

    def evaluate(self, candidates: Sequence[Mapping[str, Any]], instance_ids: Iterable[int],
                 reps: Iterable[int]):
        """Run (or read back) every (candidate × instance × rep) and its reference run.

        Returns a DataFrame with :data:`EVALUATION_COLUMNS`, one row per (candidate, instance,
        rep) in that order; ``candidate`` is the position in ``candidates``. Runs already in the
        store are read, not rerun. Ctrl-C stores what finished and raises ``KeyboardInterrupt``.
        """
        import pandas as pd

        from ..batch import _caller_hidden_from_spawn
        from ..experiments.sweep import run_sweep

        instance_ids, reps = [int(i) for i in instance_ids], [int(r) for r in reps]
        candidates = [dict(c) for c in candidates]
        specs = self._specs(candidates, instance_ids, reps)
        self.requested |= {s.run_key for s in specs}
        missing = [s for s in {s.run_key: s for s in specs}.values() if s.run_key not in self._values]
        if missing and not self._prefilled:  # one read of what the ledger holds (a resumed tune reruns no sweep)
            self._res.open()
            self._read_values(None)
            self._prefilled = True
            missing = [s for s in missing if s.run_key not in self._values]
        if missing:
            self._res.open()
            experiment = _Runs(name=self.namespace, title="tuning runs", grid=_no_grid, table=_no_table,
                               run=self._run_function(s.config_json for s in missing), fixed=tuple(missing))
            assert self._res.runner is not None
            with _caller_hidden_from_spawn():
                outcome = run_sweep(experiment, self._res.ledger, self._res.runner, progress=self.progress)
            if outcome.interrupted:
                raise KeyboardInterrupt(f"tuning interrupted: {outcome.reused + outcome.added} of {outcome.total} "
                                        "runs of this step stored; run again with the same store to continue")
            if outcome.failed:
                raise RuntimeError(f"{outcome.failed} runs failed (not stored): " + "; ".join(outcome.errors))
            self._read_values(missing)
        rows = []
        for c_id, cand in enumerate(candidates):
            for i in instance_ids:
                for r in reps:
                    spec = self._spec(cand, i, r)
                    value, censored = self._values[spec.run_key]
                    ref_value, ref_censored, ref_key = math.nan, False, None
                    if self.reference is not None:
                        ref = self._spec(None, i, r)
                        ref_value, ref_censored = self._values[ref.run_key]
                        ref_key = ref.run_key
                        score = value / ref_value if ref_value and math.isfinite(ref_value) else math.nan
                    else:
                        score = value
                    rows.append((c_id, i, r, spec.seed, value, censored, ref_value, ref_censored, score,
                                 spec.run_key, ref_key))
        return pd.DataFrame(rows, columns=list(EVALUATION_COLUMNS))

    def _read_values(self, specs: Sequence[RunSpec] | None) -> None:
        """Cache ``(value, censored)`` of the stored runs of ``specs`` (every stored run of the
        namespace when ``None``) (module docstring, "Values"). Only the runs of the specs'
        configurations are read, so a generation's read costs its own runs, not the ledger's."""
        keys = None if specs is None else {s.run_key for s in specs}
        config_keys = None if specs is None else {s.config_key for s in specs}
        runs = {r.run_key: r for r in self._res.ledger.runs(self.namespace, config_keys=config_keys)
                if keys is None or r.run_key in keys}
        metrics = self._res.ledger.metrics(self.namespace) if self.metric != "t_90" else {}
        for key in (runs if keys is None else keys):
            run = runs.get(key)
            if run is None:
                raise RuntimeError(f"run {key[:12]} is not in the store {self.store_path} after its sweep")
            if self.metric == "t_90":
                t = run.time
                value = math.nan if t is None else float(t)
            else:
                v = metrics.get(key, {}).get(self.metric)
                value = math.nan if v is None else float(v)
            self._values[key] = (value, bool(run.censored))
