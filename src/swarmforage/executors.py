"""Where runs execute: local worker processes or a Dask cluster.

Both executors take chunks of runs (several runs per task, to keep per-task overhead low),
run each with the experiment's run function in a single-threaded worker and hand back the
outcomes as the chunks finish; the coordinator alone writes them to the store. The result
of a run depends only on its configuration and seed, so both executors fill identical
ledgers.

``local``
    :class:`concurrent.futures.ProcessPoolExecutor` over all cores with an explicit
    ``spawn`` context (chosen when the executor starts, never at import); every worker
    process is spawned by ``start()`` (not on demand), so it starts up while the caller
    prepares its runs, and the pool lives until ``close()``. Each worker starts
    with ``NUMBA_NUM_THREADS=1`` (and one BLAS thread) in its environment, ignores SIGINT
    (the coordinator handles Ctrl-C) and calls the experiment's ``warm`` function once,
    which loads the compiled kernel from numba's on-disk cache (``cache=True``).
``dask``
    :class:`distributed.Client` to a running scheduler (``tcp://HOST:PORT``), or a
    :class:`distributed.LocalCluster` of single-threaded worker processes when no address is
    given. Before connecting, the address is probed (:func:`probe_scheduler`): something
    that is not a Dask scheduler (a silent socket, an HTTP server, random bytes) is an error
    within :data:`CONNECT_TIMEOUT_S`, never a hang. When the cluster has no worker, the
    sweep says it is waiting and stops after ``worker_timeout`` seconds
    (:class:`ExecutorError`; the runs finished so far are stored).

Workers never outlive the coordinator: each one asks the kernel to kill it when its parent
process dies (``prctl(PR_SET_PDEATHSIG, SIGKILL)`` on Linux) and also watches its parent
from a thread (elsewhere), so even a ``kill -9`` of the coordinator leaves no worker behind.

:class:`InlineExecutor` runs chunks in the calling process (no parallelism), for debugging
and small tests; the command line offers ``local`` and ``dask``.
"""

from __future__ import annotations

import concurrent.futures as cf
import os
import signal
import traceback
from dataclasses import dataclass
from typing import Any, Callable, Iterable, Iterator, Sequence

from .config import ConfigError

__all__ = ["RunItem", "Outcome", "run_chunk", "Executor", "InlineExecutor", "LocalExecutor", "DaskExecutor", "EXECUTORS",
           "make_executor", "WORKER_ENV", "ExecutorError", "probe_scheduler", "parse_scheduler_address",
           "CONNECT_TIMEOUT_S", "WORKER_TIMEOUT_S"]

#: Seconds to wait for a Dask scheduler's handshake before giving up.
CONNECT_TIMEOUT_S = 10.0
#: Default seconds a Dask sweep waits with no worker connected before it stops.
WORKER_TIMEOUT_S = 300.0
#: Seconds between checks of the parent process (fallback to the death signal) and of the Dask workers.
_POLL_S = 1.0


class ExecutorError(RuntimeError):
    """The executor cannot go on (no worker left, a worker process died); the message is one line."""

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
    extras: dict | None = None  # what a run function returned beside its result (per-step data, metrics)


def run_chunk(run: Callable[[str, int], str], items: Sequence[RunItem]) -> list[Outcome]:
    """Run ``run(config_json, seed)`` for each item; an exception fails that run only."""
    out = []
    for item in items:
        try:
            value = run(item.config_json, item.seed)  # result JSON, or (result JSON, extras)
            out.append(Outcome(item.run_key, value[0], extras=value[1]) if isinstance(value, tuple)
                       else Outcome(item.run_key, value))
        except Exception as exc:  # reported by the coordinator; the run is retried on the next sweep
            last = traceback.extract_tb(exc.__traceback__)[-1:]
            where = f" ({last[0].filename}:{last[0].lineno})" if last else ""
            out.append(Outcome(item.run_key, None, f"{type(exc).__name__}: {exc}{where}"))
    return out


def _die_with_parent() -> None:
    """Make this process exit when its parent dies, even by ``kill -9``.

    Linux: ``prctl(PR_SET_PDEATHSIG, SIGKILL)`` — the kernel kills us when the parent exits.
    Everywhere: a daemon thread that polls ``os.getppid()`` every second and exits when the
    parent changed (we were re-parented to init or a subreaper).
    """
    import sys
    import threading

    parent = os.getppid()
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            PR_SET_PDEATHSIG = 1
            libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
        except (OSError, AttributeError):  # no prctl: the thread below still watches
            pass
    if os.getppid() != parent or parent == 1:  # the parent died before the signal was armed
        os._exit(1)

    def watch() -> None:
        import time

        while True:
            time.sleep(_POLL_S)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, name="swarmforage-parent-watch", daemon=True).start()


def _prepare_worker(warm: Callable[[], None] | None, watch_parent: bool = True) -> None:
    """Worker start-up: exit with the parent, single-threaded environment, Ctrl-C left to the
    coordinator, kernel warmed."""
    if watch_parent:
        _die_with_parent()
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
            # The pool spawns a process per task submitted while none is idle: one no-op task per
            # worker starts them all now, so their start-up (import, warm, ~1-3 s each) runs while
            # the caller prepares its first runs instead of after it.
            for _ in range(self.workers):
                self._pool.submit(os.getpid)

    def map(self, run, chunks):
        if self._pool is None:
            self.start()
        return _windowed(lambda items: self._pool.submit(run_chunk, run, list(items)), chunks, 2 * self.workers,
                         lambda fs: {f: f.result() for f in cf.wait(fs, return_when=cf.FIRST_COMPLETED)[0]})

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
            if p.is_alive():  # still starting on a loaded machine, or deaf to SIGTERM: SIGKILL ends it
                p.kill()
                p.join(timeout=5)
        for k, v in self._saved_env.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


class DaskExecutor(Executor):
    """A Dask cluster: ``scheduler`` address, or a local cluster of ``workers`` single-threaded processes."""

    name = "dask"

    def __init__(self, scheduler: str | None = None, workers: int | None = None,
                 worker_timeout: float = WORKER_TIMEOUT_S, connect_timeout: float = CONNECT_TIMEOUT_S,
                 notify: Callable[[str], None] | None = None):
        self.scheduler = parse_scheduler_address(scheduler) if scheduler else None
        self.workers = int(workers or os.cpu_count() or 1)
        if self.workers < 1:
            raise ConfigError("--workers", workers, "must be an integer >= 1")
        self.worker_timeout = _check_seconds("--worker-timeout", worker_timeout)
        self.connect_timeout = _check_seconds("connect timeout", connect_timeout)
        self._notify = notify or _to_stderr
        self._client: Any = None  # distributed.Client once started
        self._cluster: Any = None  # distributed.LocalCluster when none was given

    def start(self, warm: Callable[[], None] | None = None) -> None:
        import logging

        from distributed import Client, LocalCluster

        if self._client is not None:
            return
        # distributed logs lost connections with tracebacks; the sweep reports them in one line instead
        self._log_levels = _quiet_loggers("distributed")
        if self.scheduler:
            probe_scheduler(self.scheduler, self.connect_timeout)
            try:
                self._client = Client(self.scheduler, timeout=f"{self.connect_timeout}s")
            except (OSError, TimeoutError, ValueError, MemoryError) as exc:
                raise ConfigError("--scheduler", self.scheduler, f"no Dask scheduler answered there ({exc})") from None
        else:
            self._cluster = LocalCluster(n_workers=self.workers, threads_per_worker=1, processes=True,
                                         dashboard_address=None, env=dict(WORKER_ENV), silence_logs=logging.ERROR)
            self._client = Client(self._cluster)
        # a result fetch abandoned after its time-out (see _wait_some) leaves a task in the client's
        # event loop that ends in AllExit when the client closes; that is expected, not an error
        loop = getattr(self._client.loop, "asyncio_loop", None)
        if loop is not None:
            loop.set_exception_handler(_ignore_abandoned_fetches)
        # workers started here (a local cluster) die with this process; a remote cluster's with their nanny
        self._client.run(_prepare_worker, warm, self._cluster is not None)
        self.workers = max(1, sum(self._client.nthreads().values()))

    def map(self, run, chunks):
        if self._client is None:
            self.start()
        client = self._client
        return self._scheduler_guard(_windowed(lambda items: client.submit(run_chunk, run, list(items), pure=False),
                                               chunks, 2 * self.workers, self._wait_some))

    def _scheduler_guard(self, outcomes):
        """Outcome lists from ``outcomes``; a lost scheduler connection becomes one :class:`ExecutorError`."""
        import asyncio

        from distributed.comm.core import CommClosedError

        try:
            yield from outcomes
        except (CommClosedError, cf.CancelledError, asyncio.CancelledError) as exc:
            where = self.scheduler or "the local cluster"
            raise ExecutorError(f"lost the Dask scheduler at {where} ({type(exc).__name__})") from None

    def _wait_some(self, futures) -> dict:
        """The chunks finished so far, ``{future: outcomes}``, waiting in short slices; with no
        worker connected, say so once and raise :class:`ExecutorError` after ``worker_timeout``
        seconds without one.

        A result is gathered with the same short time-out: a chunk can finish and then lose its
        result with its worker before it is fetched, and the scheduler puts it back in the queue —
        a plain ``result()`` would then wait for good while no worker is left to recompute it.
        """
        import time

        from distributed import wait

        alone_since = None
        while True:
            finished: dict = {}
            try:
                for fut in wait(list(futures), timeout=_POLL_S, return_when="FIRST_COMPLETED").done:
                    finished[fut] = fut.result(timeout=_POLL_S)
            except TimeoutError:
                pass
            if finished:
                return finished
            if self._client.nthreads():  # asks the scheduler now (scheduler_info() is a cached copy)
                if alone_since is not None:
                    self._notify("swarmforage: a Dask worker connected; continuing")
                alone_since = None
                continue
            now = time.monotonic()
            if alone_since is None:
                alone_since = now
                self._notify(f"swarmforage: waiting for Dask workers at {self.scheduler or 'the local cluster'} "
                             f"(none connected); stopping after {self.worker_timeout:g} s (--worker-timeout)")
            elif now - alone_since >= self.worker_timeout:
                raise ExecutorError(f"no Dask worker connected for {self.worker_timeout:g} s (--worker-timeout)")

    def close(self) -> None:
        import logging

        client, cluster = self._client, self._cluster
        self._client = self._cluster = None
        try:
            if client is not None:
                client.close(timeout=self.connect_timeout)
            if cluster is not None:
                cluster.close()
        except (OSError, TimeoutError) as exc:  # the scheduler is gone already: nothing left to close
            del exc
        finally:
            for name, level in getattr(self, "_log_levels", {}).items():
                logging.getLogger(name).setLevel(level)
            self._log_levels = {}


def _quiet_loggers(prefix: str) -> dict[str, int]:
    """Raise every logger under ``prefix`` (Dask configures several with their own levels) to
    CRITICAL; returns the previous levels for :meth:`DaskExecutor.close` to restore."""
    import logging

    import distributed  # noqa: F401 - its import configures the loggers we quiet

    names = [prefix] + [n for n in logging.root.manager.loggerDict if n.startswith(prefix + ".")]
    previous = {n: logging.getLogger(n).level for n in names}
    for n in names:
        logging.getLogger(n).setLevel(logging.CRITICAL)
    return previous


def _ignore_abandoned_fetches(loop, context: dict) -> None:
    """asyncio exception handler: drop ``distributed``'s AllExit from abandoned fetches; report the rest as usual."""
    from distributed.client import AllExit

    if not isinstance(context.get("exception"), AllExit):
        loop.default_exception_handler(context)


def _to_stderr(message: str) -> None:
    import sys

    print(message, file=sys.stderr, flush=True)


def _check_seconds(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 < value < float("inf"):
        raise ConfigError(name, value, "must be a number of seconds > 0")
    return float(value)


def parse_scheduler_address(address: str) -> str:
    """``tcp://HOST:PORT`` (``HOST:PORT`` gets ``tcp://``); anything else is a :class:`ConfigError`."""
    import re

    text = str(address).strip()
    if "://" not in text:
        text = "tcp://" + text
    m = re.fullmatch(r"tcp://(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):(\d{1,5})", text)
    if not m or not 0 < int(m.group(2)) < 65536:
        raise ConfigError("--scheduler", address, "must be a Dask scheduler address tcp://HOST:PORT, e.g. tcp://10.0.0.5:8786")
    return text


def probe_scheduler(address: str, timeout: float = CONNECT_TIMEOUT_S) -> None:
    """Check within ``timeout`` s that ``address`` (``tcp://HOST:PORT``) speaks Dask's protocol.

    A Dask server sends its handshake first: one frame, ``uint64`` total length then that
    many bytes holding the msgpack map ``{compression, python, pickle-protocol}``. Anything
    else — no answer in time, a refused connection, an HTTP reply, random bytes — raises
    :class:`ConfigError` naming the address and what happened.
    """
    import socket
    import struct
    import time

    host, port = address[len("tcp://"):].rsplit(":", 1)
    host = host.strip("[]")
    deadline = time.monotonic() + timeout

    def fail(what: str):
        return ConfigError("--scheduler", address, f"is not a Dask scheduler ({what})")

    def read(sock, n: int) -> bytes:
        buf = b""
        while len(buf) < n:
            left = deadline - time.monotonic()
            if left <= 0:
                raise fail(f"no Dask handshake within {timeout:g} s")
            sock.settimeout(left)
            try:
                chunk = sock.recv(n - len(buf))
            except socket.timeout:
                raise fail(f"no Dask handshake within {timeout:g} s") from None
            if not chunk:
                raise fail("it closed the connection without a Dask handshake")
            buf += chunk
        return buf

    try:
        sock = socket.create_connection((host, int(port)), timeout=timeout)
    except OSError as exc:
        raise ConfigError("--scheduler", address, f"no Dask scheduler answered there ({exc.strerror or exc})") from None
    with sock:
        size = struct.unpack("<Q", read(sock, 8))[0]
        if not 16 <= size <= 4096:
            raise fail(f"its first message is not a Dask handshake ({size} bytes announced)")
        if b"pickle-protocol" not in read(sock, size):
            raise fail("its first message is not a Dask handshake")


def _windowed(submit, chunks: Iterable[Sequence[RunItem]], window: int, wait_some) -> Iterator[list[Outcome]]:
    """Keep at most ``window`` chunks in flight; yield each chunk's outcomes as it finishes.

    ``wait_some(pending)`` blocks until some chunks have finished and returns their
    ``{future: outcomes}``."""
    pending: set[Any] = set()  # the futures in flight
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
            for fut, outcomes in wait_some(pending).items():
                pending.discard(fut)
                yield outcomes
    finally:
        for fut in pending:
            fut.cancel()


#: Executor names for ``--executor``.
EXECUTORS = {"local": LocalExecutor, "dask": DaskExecutor}


def make_executor(name: str = "local", workers: int | None = None, scheduler: str | None = None,
                  worker_timeout: float | None = None) -> Executor:
    """The executor ``name`` (``local`` or ``dask``); ``scheduler`` and ``worker_timeout`` (s)
    only apply to ``dask``."""
    if name not in EXECUTORS:
        raise ConfigError("--executor", name, "must be one of " + ", ".join(EXECUTORS))
    if workers is not None and (isinstance(workers, bool) or int(workers) != workers or workers < 1):
        raise ConfigError("--workers", workers, "must be an integer >= 1")
    if name == "local":
        if scheduler:
            raise ConfigError("--scheduler", scheduler, "only applies to --executor dask")
        if worker_timeout is not None:
            raise ConfigError("--worker-timeout", worker_timeout, "only applies to --executor dask")
        return LocalExecutor(workers)
    import importlib.util

    if importlib.util.find_spec("distributed") is None:
        raise ConfigError("--executor", name, "needs Dask, which is not installed: pip install 'swarmforage[dask]'")
    return DaskExecutor(scheduler, workers, worker_timeout=WORKER_TIMEOUT_S if worker_timeout is None else worker_timeout)
