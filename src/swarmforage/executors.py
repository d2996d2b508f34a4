"""Where runs execute: local worker processes or a Dask cluster.

Both executors take chunks of runs (several runs per task, to keep per-task overhead low),
run each with the experiment's run function in a single-threaded worker and hand back the
outcomes as the chunks finish; the coordinator alone writes them to the store. The result
of a run depends only on its configuration and seed, so both executors fill identical
ledgers.

``local``
    :class:`concurrent.futures.ProcessPoolExecutor` over all cores with an explicit
    ``spawn`` context (chosen when the executor starts, never at import). Each worker starts
    with ``NUMBA_NUM_THREADS=1`` (and one BLAS thread) in its environment, ignores SIGINT
    (the coordinator handles Ctrl-C) and calls the experiment's ``warm`` function once,
    which loads the compiled kernel from numba's on-disk cache (``cache=True``).
``dask``
    :class:`distributed.Client` to a running scheduler (``tcp://HOST:PORT``), or a
    :class:`distributed.LocalCluster` of single-threaded worker processes when no address is
    given.

:class:`InlineExecutor` runs chunks in the calling process (no parallelism), for debugging
and small tests; the command line offers ``local`` and ``dask``.
"""

from __future__ import annotations

import concurrent.futures as cf
import os
import signal
import traceback
from dataclasses import dataclass
from typing import Callable, Iterable, Iterator, Sequence

from .config import ConfigError

__all__ = ["RunItem", "Outcome", "run_chunk", "Executor", "InlineExecutor", "LocalExecutor", "DaskExecutor", "EXECUTORS",
           "make_executor", "WORKER_ENV"]

#: Environment every worker runs with: one thread per process, the cores are the parallelism.
WORKER_ENV = {"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


@dataclass(frozen=True)
class RunItem:
    """What a worker needs for one run."""

    run_key: str
    config_json: str
    seed: int


@dataclass(frozen=True)
class Outcome:
    """A finished run: its result JSON, or the error that stopped it."""

    run_key: str
    result_json: str | None
    error: str | None = None


def run_chunk(run: Callable[[str, int], str], items: Sequence[RunItem]) -> list[Outcome]:
    """Run ``run(config_json, seed)`` for each item; an exception fails that run only."""
    out = []
    for item in items:
        try:
            out.append(Outcome(item.run_key, run(item.config_json, item.seed)))
        except Exception as exc:  # reported by the coordinator; the run is retried on the next sweep
            last = traceback.extract_tb(exc.__traceback__)[-1:]
            where = f" ({last[0].filename}:{last[0].lineno})" if last else ""
            out.append(Outcome(item.run_key, None, f"{type(exc).__name__}: {exc}{where}"))
    return out


def _prepare_worker(warm: Callable[[], None] | None) -> None:
    """Worker start-up: single-threaded environment, Ctrl-C left to the coordinator, kernel warmed."""
    os.environ.update(WORKER_ENV)
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    except ValueError:  # not the main thread (a Dask worker thread): nothing to ignore there
        pass
    if warm is not None:
        try:
            warm()
        except Exception:  # a broken kernel fails each run with its own message instead
            pass


class Executor:
    """Interface: ``start(warm)``, ``map(run, chunks)`` yielding outcome lists as they finish, ``close()``."""

    name = "executor"
    workers: int = 1

    def start(self, warm: Callable[[], None] | None = None) -> None:
        raise NotImplementedError

    def map(self, run: Callable[[str, int], str], chunks: Iterable[Sequence[RunItem]]) -> Iterator[list[Outcome]]:
        raise NotImplementedError

    def close(self) -> None:
        raise NotImplementedError

    def __enter__(self) -> "Executor":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class InlineExecutor(Executor):
    """Runs every chunk in the calling process, one after another (for debugging and small tests)."""

    name = "inline"
    workers = 1

    def start(self, warm: Callable[[], None] | None = None) -> None:
        if warm is not None:
            warm()

    def map(self, run, chunks):
        for items in chunks:
            yield run_chunk(run, items)

    def close(self) -> None:
        pass


class LocalExecutor(Executor):
    """Worker processes on this machine (default: one per core)."""

    name = "local"

    def __init__(self, workers: int | None = None):
        self.workers = int(workers or os.cpu_count() or 1)
        if self.workers < 1:
            raise ConfigError("--workers", workers, "must be an integer >= 1")
        self._pool: cf.ProcessPoolExecutor | None = None
        self._saved_env: dict[str, str | None] = {}

    def start(self, warm: Callable[[], None] | None = None) -> None:
        import multiprocessing

        if self._pool is None:
            # Spawned workers copy the coordinator's environment when they start (possibly late,
            # on demand), and numba reads NUMBA_NUM_THREADS when first imported: so the
            # coordinator holds WORKER_ENV while the pool lives (restored by close()).
            self._saved_env = {k: os.environ.get(k) for k in WORKER_ENV}
            os.environ.update(WORKER_ENV)
            self._pool = cf.ProcessPoolExecutor(max_workers=self.workers, mp_context=multiprocessing.get_context("spawn"),
                                                initializer=_prepare_worker, initargs=(warm,))

    def map(self, run, chunks):
        if self._pool is None:
            self.start()
        return _windowed(lambda items: self._pool.submit(run_chunk, run, list(items)), chunks, 2 * self.workers,
                         lambda fs: cf.wait(fs, return_when=cf.FIRST_COMPLETED)[0])

    def close(self) -> None:
        pool, self._pool = self._pool, None
        if pool is None:
            return
        # stop now: chunks in flight are dropped (their runs are simply not stored)
        processes = list(getattr(pool, "_processes", {}).values())  # no public handle before Python 3.14
        pool.shutdown(wait=False, cancel_futures=True)
        for p in processes:
            if p.is_alive():
                p.terminate()
        for p in processes:
            p.join(timeout=5)
        for k, v in self._saved_env.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


class DaskExecutor(Executor):
    """A Dask cluster: ``scheduler`` address, or a local cluster of ``workers`` single-threaded processes."""

    name = "dask"

    def __init__(self, scheduler: str | None = None, workers: int | None = None):
        self.scheduler = scheduler
        self.workers = int(workers or os.cpu_count() or 1)
        if self.workers < 1:
            raise ConfigError("--workers", workers, "must be an integer >= 1")
        self._client = None
        self._cluster = None

    def start(self, warm: Callable[[], None] | None = None) -> None:
        import logging

        from distributed import Client, LocalCluster

        if self._client is not None:
            return
        if self.scheduler:
            try:
                self._client = Client(self.scheduler, timeout="20s")
            except (OSError, TimeoutError) as exc:
                raise ConfigError("--scheduler", self.scheduler, f"no Dask scheduler answered there ({exc})") from None
        else:
            self._cluster = LocalCluster(n_workers=self.workers, threads_per_worker=1, processes=True,
                                         dashboard_address=None, env=dict(WORKER_ENV), silence_logs=logging.ERROR)
            self._client = Client(self._cluster)
        self._client.run(_prepare_worker, warm)
        self.workers = max(1, sum(self._client.nthreads().values()))

    def map(self, run, chunks):
        from distributed import wait

        if self._client is None:
            self.start()
        client = self._client
        return _windowed(lambda items: client.submit(run_chunk, run, list(items), pure=False), chunks,
                         2 * self.workers, lambda fs: wait(list(fs), return_when="FIRST_COMPLETED").done)

    def close(self) -> None:
        client, cluster = self._client, self._cluster
        self._client = self._cluster = None
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()


def _windowed(submit, chunks: Iterable[Sequence[RunItem]], window: int, wait_some) -> Iterator[list[Outcome]]:
    """Keep at most ``window`` chunks in flight; yield each chunk's outcomes as it finishes."""
    pending = set()
    source = iter(chunks)
    exhausted = False
    try:
        while True:
            while not exhausted and len(pending) < window:
                items = next(source, None)
                if items is None:
                    exhausted = True
                    break
                pending.add(submit(items))
            if not pending:
                return
            for fut in wait_some(pending):
                pending.discard(fut)
                yield fut.result()
    finally:
        for fut in pending:
            fut.cancel()


#: Executor names for ``--executor``.
EXECUTORS = {"local": LocalExecutor, "dask": DaskExecutor}


def make_executor(name: str = "local", workers: int | None = None, scheduler: str | None = None) -> Executor:
    """The executor ``name`` (``local`` or ``dask``); ``scheduler`` only applies to ``dask``."""
    if name not in EXECUTORS:
        raise ConfigError("--executor", name, "must be one of " + ", ".join(EXECUTORS))
    if workers is not None and (isinstance(workers, bool) or int(workers) != workers or workers < 1):
        raise ConfigError("--workers", workers, "must be an integer >= 1")
    if name == "local":
        if scheduler:
            raise ConfigError("--scheduler", scheduler, "only applies to --executor dask")
        return LocalExecutor(workers)
    return DaskExecutor(scheduler, workers)
