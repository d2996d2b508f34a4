"""The resumable sweep driver: run every run of an experiment that the store does not hold yet.

1. Expand the experiment into run specs (:meth:`Experiment.specs`); every run has its own
   seed and key.
2. Skip the runs whose key is already in the store, so rerunning a command continues where
   it stopped and reruns nothing finished (and growing ``--reps`` only adds repetitions).
3. Send the rest in chunks to the executor; as chunks come back, buffer the outcomes and
   write them in one transaction every ``flush_rows`` runs or ``flush_seconds`` seconds.
4. On Ctrl-C or SIGTERM (or any error) write what has finished, stop the workers and
   report. A ``kill -9`` loses at most the runs not yet written. When the executor cannot
   go on (no Dask worker for ``--worker-timeout`` s, a worker process died, the scheduler
   went away) the stored runs are kept and :class:`~swarmforage.executors.ExecutorError`
   says how many of the total are stored.

Runs whose run function raised are not stored; they are counted, the first messages are
kept, and the next sweep tries them again.

A run's key names the plug-ins its configuration uses but not their code. So the identity of
each plug-in's code (:meth:`swarmforage.plugins.Plugins.identities`) is stored with the runs,
and a sweep refuses, before it computes anything, to add runs made by an edited plug-in to
an experiment whose stored runs were made by the old one (:meth:`Store.check_plugins`).
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from typing import Callable, Iterator, Sequence

import asyncio
import concurrent.futures as cf

from ..executors import Executor, ExecutorError, RunItem
from ..store import NewRun, Store
from ..version import code_version
from .base import Experiment, GridOptions, RunSpec

__all__ = ["Progress", "SweepReport", "run_sweep", "chunk_size_for", "stored_run"]


@dataclass(frozen=True)
class Progress:
    """Where a sweep stands: ``done`` counts runs found in the store plus runs finished now."""

    experiment: str
    total: int
    reused: int
    added: int
    failed: int
    elapsed: float  # s since the first chunk was sent

    @property
    def done(self) -> int:
        return self.reused + self.added

    @property
    def rate(self) -> float:
        """Runs finished per second in this sweep."""
        return (self.added + self.failed) / self.elapsed if self.elapsed > 0 else 0.0

    @property
    def eta(self) -> float:
        """Seconds left at the current rate (inf before the first run finishes)."""
        left = self.total - self.done - self.failed
        return left / self.rate if self.rate > 0 else (0.0 if left <= 0 else math.inf)


@dataclass(frozen=True)
class SweepReport:
    """How a sweep ended."""

    experiment: str
    total: int
    reused: int
    added: int
    failed: int
    elapsed: float  # s
    interrupted: bool = False
    errors: tuple[str, ...] = field(default=())  # the first few failure messages

    @property
    def complete(self) -> bool:
        return self.reused + self.added == self.total


def chunk_size_for(pending: int, workers: int, max_chunk: int = 16) -> int:
    """Runs per task: at least 16 tasks per worker (so the last ones leave little idle time), at most ``max_chunk`` runs."""
    return max(1, min(max_chunk, math.ceil(pending / (16 * max(1, workers)))))


def stored_run(spec: RunSpec, result_json: str, extras: dict | None = None) -> NewRun:
    """The ledger row of a finished run; t_90, t_end, censored and the version come from the result.

    ``extras`` (from a run function such as :class:`~.runners.SimulationWithExtras`) carries
    the run's per-step data (``"collected"``) and custom metrics (``"metrics"``) beside it.
    """
    result = json.loads(result_json)
    extras = extras or {}
    return NewRun(run_key=spec.run_key, experiment=spec.experiment, labels_json=spec.labels_json, rep=spec.rep,
                  config_key=spec.config_key, config_json=spec.config_json, seed=spec.seed,
                  t_90=result.get("t_90"), t_end=result.get("t_end"), censored=bool(result.get("censored", False)),
                  result_json=result_json, code_version=str(result.get("version") or code_version()),
                  collected=extras.get("collected"), metrics=extras.get("metrics"))


def _plugin_identities(specs: Sequence[RunSpec]) -> dict[str, str]:
    """``{plug-in: identity}`` of the registered plug-ins the configurations of ``specs`` name
    (:func:`swarmforage.plugins.in_use`; each distinct configuration read once)."""
    from ..plugins import in_use

    configs = {s.config_key: s.config_json for s in specs}
    return in_use(json.loads(c) for c in configs.values()).identities()


def _chunks(specs: Sequence[RunSpec], size: int) -> Iterator[list[RunItem]]:
    for i in range(0, len(specs), size):
        yield [RunItem(s.run_key, s.config_json, s.seed) for s in specs[i:i + size]]


def run_sweep(experiment: Experiment, store: Store, executor: Executor, options: GridOptions | None = None,
              progress: Callable[[Progress], None] | None = None, flush_rows: int = 64,
              flush_seconds: float = 1.0, max_errors: int = 5) -> SweepReport:
    """Run what is missing of ``experiment`` for ``options`` and write it to ``store``.

    Returns a :class:`SweepReport`; ``interrupted`` is set when Ctrl-C stopped it (the runs
    finished by then are stored).
    """
    specs = experiment.specs(options)
    by_key = {s.run_key: s for s in specs}
    finished = store.keys(experiment.namespace)
    pending = [s for s in by_key.values() if s.run_key not in finished]
    plugins = _plugin_identities(pending)
    if plugins:
        store.check_plugins(experiment.namespace, plugins)
    total = len(by_key)
    reused = total - len(pending)
    added = failed = 0
    errors: list[str] = []
    buffer: list[NewRun] = []
    start = time.monotonic()
    last_flush = start

    def flush() -> None:
        nonlocal added, last_flush
        added += (store.add(buffer, plugins) if plugins else store.add(buffer)) if buffer else 0
        buffer.clear()
        last_flush = time.monotonic()

    def report(interrupted: bool = False) -> SweepReport:
        return SweepReport(experiment.name, total, reused, added, failed, time.monotonic() - start,
                           interrupted, tuple(errors))

    if progress:
        progress(Progress(experiment.name, total, reused, 0, 0, 0.0))
    if not pending:
        return report()
    try:
        executor.start(experiment.warm)
        start = time.monotonic()
        size = chunk_size_for(len(pending), executor.workers)
        assert experiment.run is not None  # Experiment.__post_init__ defaults it to the foraging simulation
        for outcomes in executor.map(experiment.run, _chunks(pending, size)):
            for o in outcomes:
                if o.result_json is None:
                    failed += 1
                    if len(errors) < max_errors:
                        errors.append(f"{by_key[o.run_key].labels_json} rep {by_key[o.run_key].rep}: {o.error}")
                else:
                    buffer.append(stored_run(by_key[o.run_key], o.result_json, o.extras))
            now = time.monotonic()
            if len(buffer) >= flush_rows or now - last_flush >= flush_seconds:
                flush()
            if progress:
                progress(Progress(experiment.name, total, reused, added + len(buffer), failed, now - start))
        flush()
    except KeyboardInterrupt:
        flush()
        executor.close()
        return report(interrupted=True)
    except (ExecutorError, cf.BrokenExecutor, cf.CancelledError, asyncio.CancelledError) as exc:
        flush()
        what = str(exc) if isinstance(exc, ExecutorError) else (
            "a worker process died" if isinstance(exc, cf.BrokenExecutor) else "the Dask scheduler went away")
        raise ExecutorError(f"{what}; stopped with {reused + added} of {total} runs stored, "
                            f"{total - reused - added - failed} remain (rerun the same command to continue)") from None
    finally:
        if buffer:  # an error other than Ctrl-C: keep what finished before it propagates
            flush()
        executor.close()
    return report()
