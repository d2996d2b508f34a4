"""Same config + seed ⇒ byte-identical results, across processes and numba thread counts (SPEC §6).

The kernel has no parallel code, so the thread count cannot change a result by construction:
comparing runs under 1 and 2 threads would pass whatever the code did. What can differ between
processes is Python's per-process state — string hashing (set and dict-of-set orders), the
dispatchers' random identities — so two processes with different ``PYTHONHASHSEED`` values
must agree byte for byte; and the no-parallel-code premise is itself checked, so that adding
``prange`` / ``parallel=True`` must come with a thread-count test that exercises it.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

from swarmforage import SimConfig, simulate

SRC = Path(__file__).resolve().parents[1] / "src" / "swarmforage"

ARGS = ["run", "--world", "Half50m", "--robots", "16", "--comm", "N100-Q40", "--vision", "0.8,0.3",
        "--max-time", "120", "--seed", "42", "--json"]


def _run_cli(hash_seed: int) -> bytes:
    env = {**os.environ, "PYTHONHASHSEED": str(hash_seed)}
    out = subprocess.run([sys.executable, "-m", "swarmforage.cli", *ARGS], env=env, capture_output=True, check=True)
    return out.stdout


def test_identical_json_across_processes():
    one = _run_cli(1)
    assert one.count(b"\n") == 1 and one.startswith(b"{")
    assert _run_cli(2) == one


def test_the_kernel_has_no_parallel_code_so_the_thread_count_cannot_matter():
    parallel = re.compile(r"\bprange\b|parallel\s*=\s*True")
    hits = [f"{p.relative_to(SRC)}:{n}" for p in SRC.rglob("*.py")
            for n, line in enumerate(p.read_text().splitlines(), 1) if parallel.search(line)]
    assert not hits, f"parallel numba code at {hits}: add a test comparing results under 1 and several threads"


def test_identical_in_process_and_with_chunking():
    cfg = SimConfig.from_profile("original", swarm={"n_robots": 9}, run={"max_time": 200.0})
    a = simulate(cfg, 5)
    b = simulate(cfg, 5, progress=lambda p: None, progress_every=0.3)
    c = simulate(cfg, 5, record_every=1.0)
    assert a.to_json() == b.to_json() == c.to_json()
    assert simulate(cfg, 6).to_json() != a.to_json()
