"""Promise 4 (docs/reliability.md): clean shutdown. SIGTERM is handled like Ctrl-C (the stored
batch is kept, the message says how many runs remain, exit 143); when the coordinator dies —
even by ``kill -9`` — its local worker processes exit within seconds.

Every wait below is bounded in time.
"""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import time

import pytest

from .reliability_cli import COMMAND, LONG_EXPERIMENT



def _children(pid: int) -> list[int]:
    out = subprocess.run(["pgrep", "-P", str(pid)], capture_output=True, text=True).stdout
    return [int(p) for p in out.split()]


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:  # a zombie (exited, not yet reaped) counts as gone
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().split(")")[-1].split()[0] != "Z"
    except OSError:
        return False


def _start_sweep(tmp_path):
    (tmp_path / "long.toml").write_text(LONG_EXPERIMENT)
    env = {**os.environ, "SWARMFORAGE_HOME": str(tmp_path / ".home")}
    proc = subprocess.Popen([*COMMAND, "experiment", "long.toml", "--store", "runs.sqlite", "--workers", "2"],
                            cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:  # wait until runs are being stored (workers up, kernel warm)
        if proc.poll() is not None:
            pytest.fail(f"the sweep ended early: {proc.stderr.read()}")
        try:
            with sqlite3.connect(f"file:{tmp_path / 'runs.sqlite'}?mode=ro", uri=True, timeout=1) as db:
                if db.execute("select count(*) from runs").fetchone()[0] > 0:
                    return proc
        except sqlite3.Error:
            pass
        time.sleep(0.2)
    proc.kill()
    pytest.fail("no run was stored within 60 s")


def _stored(tmp_path) -> int:
    with sqlite3.connect(f"file:{tmp_path / 'runs.sqlite'}?mode=ro", uri=True) as db:
        return db.execute("select count(*) from runs").fetchone()[0]


def test_sigterm_stops_like_ctrl_c_and_exits_143(tmp_path):
    proc = _start_sweep(tmp_path)
    workers = _children(proc.pid)
    proc.send_signal(signal.SIGTERM)
    try:
        _, err = proc.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        proc.kill()
        raise
    assert proc.returncode == 143, err
    assert "Traceback" not in err
    last = err.strip().splitlines()[-1]
    stored = _stored(tmp_path)
    assert f"{stored} of 20000 runs are stored" in last and f"{20000 - stored} runs remain" in last, last
    deadline = time.monotonic() + 10
    while any(_alive(p) for p in workers) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not any(_alive(p) for p in workers)


def test_workers_exit_when_the_coordinator_is_killed(tmp_path):
    proc = _start_sweep(tmp_path)
    workers = _children(proc.pid)
    assert workers, "the local executor started no worker process"
    proc.kill()  # SIGKILL: no handler runs in the coordinator
    proc.wait(timeout=10)
    deadline = time.monotonic() + 10  # the death signal acts at once; the parent watch within ~1 s
    while any(_alive(p) for p in workers) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not any(_alive(p) for p in workers), [p for p in workers if _alive(p)]
    proc.stdout.close()
    proc.stderr.close()


STUCK_THREAD_CONTROLLER = '''
import threading
from swarmforage.controllers import get_controller

# a helper thread that never ends (what a process pool's manager thread does when it is stuck)
threading.Thread(target=threading.Event().wait, name="stuck", daemon=False).start()
NAME = get_controller("rw")
'''


def test_the_command_exits_even_when_a_helper_thread_is_stuck(tmp_path):
    from swarmforage.cli import EXIT_GRACE_S

    (tmp_path / "stuck.py").write_text(STUCK_THREAD_CONTROLLER)
    t0 = time.monotonic()
    proc = subprocess.run([*COMMAND, "run", "--controller", "stuck.py:NAME", "--set", "run.max_time=1", "--json"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=60 + EXIT_GRACE_S)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("{") and proc.stdout.rstrip().endswith("}")  # the whole result was written
    assert time.monotonic() - t0 < 45 + EXIT_GRACE_S
