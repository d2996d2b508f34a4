"""Same config + seed ⇒ byte-identical results, across processes and numba thread counts (SPEC §6)."""

from __future__ import annotations

import os
import subprocess
import sys

from swarmforage import SimConfig, simulate

ARGS = ["run", "--world", "Half50m", "--robots", "16", "--comm", "N100-Q40", "--vision", "0.8,0.3",
        "--max-time", "120", "--seed", "42", "--json"]


def _run_cli(threads: int) -> bytes:
    env = {**os.environ, "NUMBA_NUM_THREADS": str(threads)}
    out = subprocess.run([sys.executable, "-m", "swarmforage.cli", *ARGS], env=env, capture_output=True, check=True)
    return out.stdout


def test_identical_json_across_processes_and_thread_counts():
    one = _run_cli(1)
    assert one.count(b"\n") == 1 and one.startswith(b"{")
    assert _run_cli(1) == one
    assert _run_cli(2) == one


def test_identical_in_process_and_with_chunking():
    cfg = SimConfig.from_profile("original", swarm={"n_robots": 9}, run={"max_time": 200.0})
    a = simulate(cfg, 5)
    b = simulate(cfg, 5, progress=lambda p: None, progress_every=0.3)
    c = simulate(cfg, 5, record_every=1.0)
    assert a.to_json() == b.to_json() == c.to_json()
    assert simulate(cfg, 6).to_json() != a.to_json()
