"""Sweeps from Python into pandas DataFrames (the batch API), on the experiment machinery.

::

    import swarmforage as sf
    df = sf.sweep(sf.SimConfig(), axes={"world": ["One50m", "Uniform50m"],
                                        "comm.queue": [1, 40]}, reps=3)
    df.groupby(["world", "comm.queue"]).t_90.mean()

``sweep`` builds a user experiment (:mod:`swarmforage.experiments.user`) from the base
configuration and the axes, runs it with the same resumable driver as ``swarmforage
experiment`` (:func:`~swarmforage.experiments.sweep.run_sweep`) into a real SQLite ledger —
the ``store`` you give (rerunning continues where it stopped and recomputes nothing), or a
temporary one — and returns one row per run (:func:`runs_frame`). Each run's seed derives from
(experiment name, configuration, repetition) exactly as on the command line, so the same call
gives the same frame with any executor or worker count.

Rows (:func:`result_row`): the axis labels, ``rep``, ``seed``, ``run_key``, the main
configuration fields as ``section.field`` (explicit target and start lists left out), and every
metric: ``t_90``, ``t_end``, ``censored``, ``picked``, ``delivered``, ``steps``, the swarm's mean
``distance_m`` per robot, and per state and signal the mean seconds per robot
(``time_searching_s`` …, ``broadcast_repulsion_s`` …).

Calling ``sweep`` from a plain script needs no ``if __name__ == "__main__"`` guard: worker
processes are started with ``spawn`` while the calling script is hidden from them (they run
swarmforage's own run function and never re-execute the caller).
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import sys
import tempfile
from pathlib import Path
from typing import Any, Iterator, Mapping

from .config import ConfigError, SimConfig
from .result import config_columns, result_row
from .store import runs_frame

__all__ = ["sweep", "result_row", "runs_frame", "config_columns"]  # rows: result.py, frames: store.py


@contextlib.contextmanager
def _caller_hidden_from_spawn() -> Iterator[None]:
    """Spawned workers re-run ``__main__`` from its file; hide the file so a guard-less script is not re-run.

    (multiprocessing's spawn preparation imports the parent's main module by ``__spec__`` name or
    ``__file__``; workers here only need swarmforage's modules, which they import by name.)
    """
    main = sys.modules.get("__main__")
    saved = {k: getattr(main, k) for k in ("__file__", "__spec__") if main is not None and hasattr(main, k)}
    try:
        for k in saved:
            if k == "__file__":
                delattr(main, k)
            else:
                setattr(main, k, None)
        yield
    finally:
        for k, v in saved.items():
            setattr(main, k, v)


#: Most runs one :func:`sweep` may plan (points × reps): its runs are enumerated in memory before the
#: first starts (the whole study is 211,680 runs).
MAX_SWEEP_RUNS = 10_000_000


def _check_grid_size(axes: Mapping[str, Any], reps: Any) -> None:
    """Refuse, before anything is enumerated, a grid whose runs (product of the axis lengths × ``reps``)
    exceed :data:`MAX_SWEEP_RUNS`; an axis must be a list of values."""
    points = 1
    for name, values in axes.items():
        if isinstance(values, (str, bytes, Mapping)) or not hasattr(values, "__len__"):
            raise ConfigError(f"axes.{name}", values, "must be a list of values")
        points *= len(values)
    if isinstance(reps, int) and not isinstance(reps, bool) and points * reps > MAX_SWEEP_RUNS:
        raise ConfigError("reps", reps, f"× {points:,} grid points = {points * reps:,} runs, over the limit of "
                                        f"{MAX_SWEEP_RUNS:,} runs in one sweep")


def sweep(base: SimConfig, axes: Mapping[str, list], reps: int = 3, *, workers: int | None = None,
          store: str | Path | None = None, executor: str = "local", scheduler: str | None = None,
          name: str = "sweep", max_time: float | None = None, progress: bool = True, collect=None,
          metrics=None, backend=None):
    """Run ``reps`` repetitions of every point of the grid ``axes`` over ``base``; one DataFrame row per run.

    Parameters
    ----------
    base : the configuration every point starts from.
    axes : ``{"world": [...], "algorithm": [...], "section.field": [...]}`` — the grid is their
        product, in this order (the axes of a user experiment TOML file).
    reps : repetitions per point.
    workers : worker processes (default: one per core).
    store : a ledger path to keep (and resume) the runs in; ``None`` uses a temporary one.
    executor : ``"local"`` processes or ``"dask"`` (``scheduler`` address, or a local cluster).
    name : the experiment name, which is the seed namespace and the ledger's ``experiment``.
    max_time : override ``run.max_time`` (s) of every point.
    progress : show a progress bar (``tqdm.auto``: a widget in Jupyter).
    collect : per-step data of every run (an int k = every k steps with the built-in reporters, or a
        :class:`swarmforage.collect.Collect`), stored beside the runs. With ``collect``, ``sweep``
        returns ``(runs, collected)``: ``collected`` is the long DataFrame of every run's samples
        with its ``run_key``, labels, ``rep`` and ``seed`` (as ``Store.collected()`` reads it).
    metrics : names of registered metrics (:func:`swarmforage.register_metric`) to compute for each
        run, as columns; default every registered metric.
    backend : the :class:`swarmforage.backend.Backend` the runs use (default the numba engine); it is
        sent to the workers (an instance of a class in an importable module pickles by reference).
    """
    from .executors import make_executor
    from .experiments.base import GridOptions
    from .experiments.sweep import run_sweep
    from .experiments.user import user_experiment
    from .store import open_store

    if not isinstance(base, SimConfig):
        raise ConfigError("base", type(base).__name__, "must be a SimConfig")
    if not isinstance(axes, Mapping) or not axes:
        raise ConfigError("axes", axes, "must map at least one axis (world, algorithm or section.field) to values")
    from .collect import as_collect
    from .experiments.runners import SimulationWithExtras
    from .metrics import METRICS, get_metric
    from .plugins import named_by

    collect = as_collect(collect)
    _check_grid_size(axes, reps)
    metric_names = list(METRICS) if metrics is None else [metrics] if isinstance(metrics, str) else list(metrics)
    functions = [(m, get_metric(m)) for m in metric_names]
    experiment = user_experiment({"experiment": {"name": name, "reps": reps}, "base": base.to_dict(),
                                  "axes": {k: list(v) for k, v in axes.items()}}, source="sweep()")
    if collect is not None or functions or backend is not None:
        experiment = dataclasses.replace(experiment, run=SimulationWithExtras(collect, functions, named_by(base, axes),
                                                                              backend))
    options = GridOptions(max_time=max_time)
    specs = experiment.specs(options)
    runner = make_executor(executor, workers, scheduler)
    with contextlib.ExitStack() as stack:
        if store is None:
            store = Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="swarmforage-sweep-"))) / "runs.sqlite"
        ledger = stack.enter_context(open_store(store))
        report = None
        if progress:
            from .progress import SweepBar

            report = SweepBar()
            stack.callback(report.close)

        stack.enter_context(_caller_hidden_from_spawn())
        outcome = run_sweep(experiment, ledger, runner, options, progress=report)
        if outcome.interrupted:
            raise KeyboardInterrupt(f"sweep interrupted: {outcome.reused + outcome.added} of {outcome.total} runs "
                                    "stored; call again with the same store to continue")
        if outcome.failed:
            raise RuntimeError(f"{outcome.failed} runs failed (not stored): " + "; ".join(outcome.errors))
        keys = {s.run_key for s in specs}
        frame = runs_frame(ledger, experiment.namespace)
        collected = ledger.collected(experiment.namespace, keys) if collect is not None else None
    frame = frame[frame["run_key"].isin(keys)]
    sort = [k for k in axes] + ["rep"]
    frame = frame.sort_values(sort, kind="stable").reset_index(drop=True)
    if collected is not None:
        return frame, collected
    return frame
