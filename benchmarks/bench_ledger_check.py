"""What the integrity check on opening costs, at the gain search's scale (prints figures, asserts nothing).

    .venv/bin/python benchmarks/bench_ledger_check.py [--runs 540000] [--ledger PATH] [--keep]

Builds (or reuses, ``--ledger PATH``) the synthetic ``gains`` ledger of ``bench_ledger.py`` and
prints, each in one fresh process so SQLite's page cache is the operating system's only:

- ``open_store(readonly=True)`` the first time in a process: ``PRAGMA quick_check`` plus the
  schema's invariants (:func:`swarmforage.store.check_integrity`), and the same open again
  (the check is skipped while the file is unchanged);
- ``swarmforage ledger check`` (``PRAGMA integrity_check`` and every run's result decoded).

Measure on an idle machine: the check reads every page once, so its time is the file size over
the disk (or page cache) read speed plus SQLite's per-page work.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

_OPEN_TWICE = """
import sys, time
from swarmforage.store import open_store
t0 = time.perf_counter(); open_store(sys.argv[1], readonly=True).close(); t1 = time.perf_counter()
open_store(sys.argv[1], readonly=True).close(); t2 = time.perf_counter()
print(f"{t1 - t0:.3f} {t2 - t1:.3f}")
"""


def main(argv=None) -> None:
    from bench_ledger import synthetic_ledger

    args, path, tmp = synthetic_ledger(__doc__.split("\n\n")[0], "bench-ledger-check-", argv)
    size = path.stat().st_size
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    proc = subprocess.run([sys.executable, "-c", _OPEN_TWICE, str(path)], capture_output=True, text=True, env=env)
    if proc.returncode != 0:
        print(proc.stderr, file=sys.stderr)
        sys.exit(1)
    first, again = (float(x) for x in proc.stdout.split())
    print(f"ledger: {size / 1e6:.1f} MB")
    print(f"open_store(readonly) with the integrity check: {first:.2f} s ({size / 1e6 / max(first, 1e-9):.0f} MB/s); "
          f"again, file unchanged: {again * 1000:.1f} ms")
    t0 = time.monotonic()
    proc = subprocess.run([sys.executable, "-m", "swarmforage.cli", "ledger", "check", str(path)], capture_output=True,
                          text=True, env=env)
    took = time.monotonic() - t0
    print(f"swarmforage ledger check: {took:.1f} s (exit {proc.returncode}): {proc.stdout.strip()[:120]}")
    if tmp is not None and not args.keep:
        tmp.cleanup()


if __name__ == "__main__":
    main()
