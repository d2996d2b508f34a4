"""Start-up of a file-loaded controller against a built-in one: first process (empty numba cache) and later ones.

    .venv/bin/python benchmarks/bench_plugin_startup.py [--repeats 3]

For examples/controllers/levy.py (loaded by path, ``--controller levy.py:LEVY``) and the
built-in ``rw``, each in its own empty numba cache (``NUMBA_CACHE_DIR``): the wall time of
a first command-line run (``swarmforage run ... --max-time 1``: import, compiling the engine,
a 1 s run) and of ``--repeats`` later ones (the engine served from the disk cache), and the
number of files in the cache after the first and after the last run. A later run of the
plug-in should start about as fast as the built-in (target < 2 s) and add no cache file
(issue 22: each process recompiled, 14–16 s, and added one). Needs an idle machine for its
figures; prints them, asserts nothing.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CONTROLLERS = {"levy (file)": str(ROOT / "examples" / "controllers" / "levy.py") + ":LEVY", "rw (built-in)": "rw"}


def start(spec: str, cache: str) -> float:
    """Seconds of one ``swarmforage run --controller spec --max-time 1`` in a new process using ``cache``."""
    env = {**os.environ, "NUMBA_CACHE_DIR": cache, "PYTHONPATH": str(ROOT / "src")}
    env.pop("SWARMFORAGE_CONTROLLERS", None)
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "swarmforage", "run", "--controller", spec, "--max-time", "1", "--json"],
                   env=env, capture_output=True, text=True, check=True)
    return time.perf_counter() - t0


def cache_files(cache: str) -> int:
    return sum(1 for p in Path(cache).rglob("*") if p.suffix in (".nbi", ".nbc"))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=3, help="later processes per controller")
    args = ap.parse_args()
    print(f"{'controller':<16}{'first s':>9}{'later s (each)':>28}{'cache files first -> last':>28}")
    for label, spec in CONTROLLERS.items():
        with tempfile.TemporaryDirectory() as cache:
            first = start(spec, cache)
            after_first = cache_files(cache)
            later = [start(spec, cache) for _ in range(args.repeats)]
            print(f"{label:<16}{first:>9.2f}{' '.join(f'{t:.2f}' for t in later):>28}"
                  f"{f'{after_first} -> {cache_files(cache)}':>28}")


if __name__ == "__main__":
    main()
