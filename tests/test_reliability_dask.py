"""Promise 5 (docs/reliability.md): Dask never hangs silently.

A real ``dask scheduler`` and ``dask worker`` are started by the tests on 127.0.0.1 and
killed by PID; fake servers (silent, HTTP, random bytes) listen on 127.0.0.1 only. Every
wait is bounded in time.
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import sqlite3
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from swarmforage.config import ConfigError
from swarmforage.executors import parse_scheduler_address, probe_scheduler

from .reliability_cli import COMMAND, LONG_EXPERIMENT, assert_failed_cleanly, run_cli

DASK = Path(sys.executable).with_name("dask")
pytestmark = pytest.mark.skipif(not DASK.exists() and not shutil.which("dask"), reason="the dask command is not installed")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class FakeServer:
    """A TCP server on 127.0.0.1 that is not a Dask scheduler: ``silent``, ``http`` or ``random``."""

    def __init__(self, mode: str):
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(8)
        self.port = self.sock.getsockname()[1]
        self.mode = mode
        self.conns: list[socket.socket] = []
        threading.Thread(target=self._serve, daemon=True).start()

    def _serve(self):
        while True:
            try:
                conn, _ = self.sock.accept()
            except OSError:
                return
            self.conns.append(conn)
            if self.mode == "http":
                conn.sendall(b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n")
            elif self.mode == "random":
                conn.sendall(os.urandom(4096))

    def close(self):
        for c in self.conns:
            c.close()
        self.sock.close()


@pytest.mark.parametrize("mode, says", [("silent", "no Dask handshake within 2 s"),
                                        ("http", "not a Dask handshake"),
                                        ("random", "not a Dask handshake")])
def test_probe_refuses_what_is_not_a_scheduler_within_the_timeout(mode, says):
    server = FakeServer(mode)
    try:
        t0 = time.monotonic()
        with pytest.raises(ConfigError, match=says):
            probe_scheduler(f"tcp://127.0.0.1:{server.port}", timeout=2.0)
        assert time.monotonic() - t0 < 4.0
    finally:
        server.close()


def test_probe_of_a_closed_port_is_a_config_error():
    with pytest.raises(ConfigError, match="no Dask scheduler answered"):
        probe_scheduler(f"tcp://127.0.0.1:{_free_port()}", timeout=2.0)


@pytest.mark.parametrize("text", ["tcp://", "localhost", "tcp://a:b", "http://x:80", "tcp://h:0", "tcp://h:70000"])
def test_malformed_addresses_are_refused(text):
    with pytest.raises(ConfigError, match="--scheduler"):
        parse_scheduler_address(text)


def test_the_cli_fails_in_one_line_on_random_bytes(tmp_path):
    server = FakeServer("random")
    try:
        proc = run_cli(["experiment", "foraging", "--quick", "--executor", "dask", "--scheduler",
                        f"tcp://127.0.0.1:{server.port}", "--store", "s.sqlite"], tmp_path, timeout=30)
        assert_failed_cleanly(proc, 2, must_say="is not a Dask scheduler")
    finally:
        server.close()


# --------------------------------------------------------------------------- a real cluster


def _spawn(args, log: Path) -> subprocess.Popen:
    # A worker killed mid-task is not always seen to go at once; with a short time-to-live the
    # scheduler drops a silent worker within seconds (the default, 5 min, would outlast the test).
    return subprocess.Popen([str(DASK), *args], stdout=log.open("w"), stderr=subprocess.STDOUT,
                            env={**os.environ, "NUMBA_NUM_THREADS": "1",
                                 "DASK_DISTRIBUTED__SCHEDULER__WORKER_TTL": "5s"})


def _wait_for(predicate, seconds: float, what: str) -> None:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if predicate():
            return
        time.sleep(0.2)
    pytest.fail(f"{what} within {seconds:g} s")


def _stored(path: Path) -> int:
    try:
        with sqlite3.connect(f"file:{path}?mode=ro", uri=True, timeout=1) as db:
            return db.execute("select count(*) from runs").fetchone()[0]
    except sqlite3.Error:
        return 0


def _cluster_and_sweep(tmp_path, procs: list):
    """A real scheduler, one worker (no nanny) and a sweep on them, all on 127.0.0.1; returns
    ``(scheduler, worker, sweep)`` once the sweep has stored runs."""
    port = _free_port()
    scheduler = _spawn(["scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
                       tmp_path / "scheduler.log")
    procs.append(scheduler)
    _wait_for(lambda: "Scheduler at" in (tmp_path / "scheduler.log").read_text(), 20, "the scheduler did not start")
    worker = _spawn(["worker", f"tcp://127.0.0.1:{port}", "--nthreads", "1", "--no-nanny", "--host", "127.0.0.1",
                     "--no-dashboard"], tmp_path / "worker.log")
    procs.append(worker)
    _wait_for(lambda: "Registered to" in (tmp_path / "worker.log").read_text(), 20, "the worker did not register")
    (tmp_path / "long.toml").write_text(LONG_EXPERIMENT)
    sweep = subprocess.Popen([*COMMAND, "experiment", "long.toml", "--store", "runs.sqlite", "--executor", "dask",
                              "--scheduler", f"tcp://127.0.0.1:{port}", "--worker-timeout", "3"], cwd=tmp_path,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                             env={**os.environ, "SWARMFORAGE_HOME": str(tmp_path / ".home")})
    procs.append(sweep)
    _wait_for(lambda: _stored(tmp_path / "runs.sqlite") > 0 or sweep.poll() is not None, 40, "no run was stored")
    return scheduler, worker, sweep


def _kill_all(procs) -> None:
    for p in reversed(procs):
        if p.poll() is None:
            p.kill()
            p.wait(timeout=10)


def _clean_stop(tmp_path, sweep, says: str) -> None:
    _, err = sweep.communicate(timeout=120)  # a hang guard; the rule under test is 3 s without a worker
    assert sweep.returncode == 1, err
    assert "Traceback" not in err, err
    last = err.strip().splitlines()[-1]
    stored = _stored(tmp_path / "runs.sqlite")
    assert says in last and f"stopped with {stored} of 20000 runs stored" in last, last
    assert 0 < stored < 20000
    return err


def test_losing_the_last_worker_waits_then_stops_with_the_stored_runs(tmp_path):
    procs: list = []
    try:
        _, worker, sweep = _cluster_and_sweep(tmp_path, procs)
        worker.send_signal(signal.SIGKILL)
        worker.wait(timeout=10)
        err = _clean_stop(tmp_path, sweep, "no Dask worker connected for 3 s")  # 3 s without a worker
        assert "waiting for Dask workers" in err, err
    finally:
        _kill_all(procs)


def test_losing_the_scheduler_stops_with_the_stored_runs(tmp_path):
    procs: list = []
    try:
        scheduler, _, sweep = _cluster_and_sweep(tmp_path, procs)
        scheduler.send_signal(signal.SIGKILL)
        scheduler.wait(timeout=10)
        _clean_stop(tmp_path, sweep, "lost the Dask scheduler")
    finally:
        _kill_all(procs)
