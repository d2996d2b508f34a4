"""Size and read speed of the ledger at the gain search's scale (prints figures, asserts nothing).

    .venv/bin/python benchmarks/bench_ledger.py [--runs 540000] [--ledger PATH] [--keep]

Builds a synthetic ledger of the ``gains`` experiment's full grid (900 combinations × 10
worlds × {N0-Q1, N100-Q40} × 30 repetitions = 540,000 runs, or the first ``--runs`` of them)
through :meth:`Store.add`, exactly as a sweep writes it: each run's configuration is the real
one of its grid point (``gains.grid``), its seed and key are the real ones, and its result is
a real ``RunResult`` JSON of the standard scenario (simulated once, 36 robots, 200 targets)
with its numbers redrawn per run — pick times as step counts on the 0.025 s clock with the
180th pick at the run's t_90, robots and per-robot times random, state times adding up to
t_end — so the packer sees results of the real shape and entropy. Then it prints

- bytes per run (file size / runs) and the file size;
- the wall time of ``swarmforage table gains --store LEDGER`` (a fresh process, as a user
  runs it: open, read, rank, print), and the time to read one run by its key.

Packing is about 2 ms a run, but redrawing 540,000 results in Python would take hours, so
the first ``--packed`` runs (default 20,000) go through :meth:`Store.add` and the rest reuse
their packed rows in turn (same sizes, real configurations, points, repetitions and seeds).
``--ledger PATH --keep`` keeps (or reuses) the ledger.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def _templates(count: int = 12) -> list[dict]:
    """Real results: ``count`` grid points of the gain search spread over its worlds and gains, seed 1."""
    from swarmforage import SimConfig, simulate
    from swarmforage.experiments.base import GridOptions
    from swarmforage.experiments.registry import get

    points = get("gains").points(GridOptions())
    chosen = points[:: max(1, len(points) // count)][:count]
    return [simulate(SimConfig.from_dict(dict(p.config)), 1).to_dict() for p in chosen]


def _redraw(template: dict, rng: np.random.Generator, scale: float) -> dict:
    """A real result with robots and targets permuted and every time scaled by ``scale`` on the 0.025 s clock.

    Permuting keeps the result's entropy (what the packer sees) real; scaling spreads t_90
    over the runs of a grid point. State times still add up to t_end (searching is the rest).
    """
    dt = 0.025
    n = len(template["robot_distance"])
    robots = rng.permutation(n)
    relabel = np.argsort(robots)
    targets = rng.permutation(len(template["pick_times"]))

    def steps(values):
        return [None if v is None else int(round(round(v / dt) * scale)) for v in values]

    k_end = int(round(round(template["t_end"] / dt) * scale))
    picks = [steps(template["pick_times"])[i] for i in targets]
    picks = [None if k is None else min(k, k_end) for k in picks]
    done = sorted(k for k in picks if k is not None)
    stop = 180
    t_90 = float(done[stop - 1]) * dt if len(done) >= stop else None
    states = {s: [steps(v)[i] for i in robots] for s, v in template["time_in_state"].items()}
    rest = "searching"
    for i in range(n):
        states[rest][i] = k_end - sum(states[s][i] for s in states if s != rest)
    d = dict(template)
    d.update({
        "t_90": t_90, "t_end": float(k_end) * dt, "censored": t_90 is None, "steps": k_end,
        "pick_times": [None if k is None else float(k) * dt for k in picks],
        "picked_by": [int(relabel[template["picked_by"][i]]) if template["picked_by"][i] >= 0 else -1 for i in targets],
        "robot_distance": [float(template["robot_distance"][i]) * scale for i in robots],
        "robot_picks": [template["robot_picks"][i] for i in robots],
        "time_in_state": {s: [float(k) * dt for k in v] for s, v in states.items()},
        "broadcast_time": {s: [float(min(k, k_end)) * dt for k in (steps(v)[i] for i in robots)]
                           for s, v in template["broadcast_time"].items()},
    })
    return d


def build(path: Path, runs: int, packed: int) -> float:
    """Write the first ``runs`` runs of the gains grid; returns seconds taken.

    The first ``packed`` go through :meth:`Store.add` (packed one by one, as a sweep does);
    the rest reuse those packed rows in turn under their own grid point, repetition and seed
    (every configuration and point row is real), which keeps the build to minutes.
    """
    from swarmforage.experiments.base import GridOptions, canonical_json, config_key, run_key, run_seed
    from swarmforage.experiments.registry import get
    from swarmforage.store import NewRun, open_store
    from swarmforage.version import code_version

    experiment = get("gains")
    resolved = experiment.resolve(GridOptions())
    packed = -(-packed // resolved.reps) * resolved.reps  # whole grid points, so no repetition is skipped
    templates = _templates()
    rng = np.random.default_rng(20261216)
    start = time.monotonic()
    done = 0
    version = code_version()
    with open_store(path) as st:
        batch = []
        copies = None
        for point in experiment.points(resolved):
            if done >= runs:
                break
            cj = canonical_json(point.config)
            ck = config_key(cj)
            labels = canonical_json(dict(point.labels))
            if done >= packed:
                if copies is None:
                    st.add(batch)
                    batch.clear()
                    copies = st._con.execute("SELECT t_90, t_end, censored, code_version, finished_at, layout, result "
                                             "FROM runs").fetchall()
                    st._con.execute("BEGIN IMMEDIATE")
                pid = (st._config(ck, cj), st._point(experiment.namespace, ck, labels))[1]
                rows = []
                for rep in range(min(resolved.reps, runs - done)):
                    t90, tend, cens, ver, fin, layout, blob = copies[done % len(copies)]
                    rows.append((None, pid, rep, run_seed(experiment.namespace, ck, rep), t90, tend, cens, ver, fin,
                                 layout, blob))
                    done += 1
                st._con.executemany("INSERT INTO runs (run_key, point, rep, seed, t_90, t_end, censored, code_version, "
                                    "finished_at, layout, result) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)", rows)
                if done % 30000 == 0:
                    print(f"  built {done}/{runs} runs", file=sys.stderr)
                continue
            for rep in range(resolved.reps):
                if done >= min(runs, packed):
                    break
                seed = run_seed(experiment.namespace, ck, rep)
                result = _redraw(templates[done % len(templates)], rng, float(rng.uniform(0.7, 1.4)))
                result.update({"seed": seed, "version": version, "config": point.config})
                rj = json.dumps(result, sort_keys=True, separators=(",", ":"))
                batch.append(NewRun(run_key(cj, seed), experiment.namespace, labels, rep, ck, cj, seed,
                                    result["t_90"], result["t_end"], result["censored"], rj, version))
                done += 1
                if len(batch) >= 2000:
                    st.add(batch)
                    batch.clear()
                    rate = done / (time.monotonic() - start)
                    print(f"  packed {done}/{packed} runs ({rate:.0f} runs/s)", file=sys.stderr)
        if copies is None:
            st.add(batch)
        else:
            st._con.execute("COMMIT")
    return time.monotonic() - start


def synthetic_ledger(description: str, prefix: str, argv=None):
    """The options shared by the ledger benchmarks, and their ledger: ``--ledger`` if given, else a
    temporary one; built (:func:`build`) if it does not exist. Returns ``(args, path, tmp)``
    (``tmp``: the temporary folder to keep alive, or ``None``)."""
    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("--runs", type=int, default=540_000)
    ap.add_argument("--ledger", type=Path, default=None)
    ap.add_argument("--packed", type=int, default=20_000, help="runs packed one by one through Store.add")
    ap.add_argument("--keep", action="store_true")
    args = ap.parse_args(argv)
    tmp = None
    path = args.ledger
    if path is None:
        tmp = tempfile.TemporaryDirectory(prefix=prefix)
        path = Path(tmp.name) / "gains.sqlite"
    if not path.exists():
        took = build(path, args.runs, min(args.packed, args.runs))
        print(f"built {args.runs} runs in {took:.0f} s ({min(args.packed, args.runs)} packed through Store.add, "
              "the rest copies of their packed rows)")
    return args, path, tmp


def main(argv=None) -> None:
    args, path, tmp = synthetic_ledger(__doc__.split("\n\n")[0], "bench-ledger-", argv)
    from swarmforage.store import open_store

    with open_store(path, readonly=True) as st:
        n = st.count()
    size = path.stat().st_size
    print(f"ledger: {n} runs, {size / 1e6:.1f} MB, {size / n:.0f} bytes per run")
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    t0 = time.monotonic()
    proc = subprocess.run([sys.executable, "-m", "swarmforage.cli", "table", "gains", "--store", str(path)],
                          capture_output=True, text=True, env=env)
    took = time.monotonic() - t0
    if proc.returncode != 0:
        print(proc.stderr, file=sys.stderr)
    print(f"swarmforage table gains on {n} runs: {took:.1f} s (exit {proc.returncode}, "
          f"{len(proc.stdout.splitlines())} lines)")
    with open_store(path, readonly=True) as st:
        key = max(st.keys())  # any stored run; what the ledger browser reads to replay one
        t0 = time.monotonic()
        found = st.run(key)
        took = time.monotonic() - t0
    print(f"one run by key (Store.run, a replay in swarmforage serve) among {n} runs: {took:.2f} s"
          f"{'' if found is not None else ' (not found!)'}")
    if tmp is not None and not args.keep:
        tmp.cleanup()


if __name__ == "__main__":
    main()
