"""Throughput of the sweep machinery against the bare kernel (prints figures, asserts nothing).

    .venv/bin/python benchmarks/bench_sweep.py [--runs 24] [--single 4] [--rounds 3] [--workers 2]

Standard scenario: One50m, 36 robots, RepAtt A4m100d-R1m10d, N100-Q40, perfect vision at
40 Hz (``SimConfig()``). The same runs (same configs, same seeds) are timed three ways:

1. bare kernel, one core: ``simulate(config, seed)`` in a loop;
2. the sweep on one core: :func:`run_sweep` with the inline executor (run function, result
   JSON, batched SQLite writes, no processes);
3. bare kernel, ``--workers`` cores: each worker process runs its share of the runs in one
   task, timing only its own loop (no sweep machinery at all);
4. the sweep on ``--workers`` cores: the local executor (workers started and warm), chunks,
   results back to the coordinator, batched writes.

Measurements alternate in rounds so that load from other processes on a shared machine
hits each bare/sweep pair alike; the overhead is the median over paired rounds.

Throughput is robot-steps per second (``result.steps × n_robots``); the sweep's is its runs
per second × mean robot-steps per run. The overhead is ``1 − sweep / bare`` at equal core
count. Finally the wall time of the full ``gains`` experiment (540,000 runs) is projected
from the sweep throughput at the standard scenario's robot-steps per run (RW-like and
100 m runs take longer, so treat it as optimistic).
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import json
import multiprocessing
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

GAINS_RUNS = 900 * 10 * 30 * 2


def _bare_share(items: list[tuple[str, int]]) -> tuple[int, float]:
    """Worker task: run ``(config_json, seed)`` items back to back; (robot-steps, seconds of its own loop)."""
    from swarmforage import SimConfig, simulate

    from swarmforage.experiments.runners import warm_simulation

    warm_simulation()
    configs = [(SimConfig.from_dict(json.loads(c)), s) for c, s in items]
    t0 = time.perf_counter()
    steps = sum(simulate(c, s).steps * c.swarm.n_robots for c, s in configs)
    return steps, time.perf_counter() - t0


def _idle(config_json: str, seed: int) -> str:
    """A run function that only waits: used to start and warm every worker before timing."""
    time.sleep(0.5)
    return json.dumps({"seed": seed})


def _bare(pool, specs, workers: int) -> float:
    """Robot-steps/s of the bare kernel on ``workers`` cores: each worker's share timed inside the worker."""
    shares = [[(s.config_json, s.seed) for s in specs[w::workers]] for w in range(workers)]
    done = list(pool.map(_bare_share, shares))
    return sum(d[0] for d in done) / max(d[1] for d in done)


def _sweep(exp, executor, n_robots: int) -> tuple[float, float, float]:
    """(robot-steps/s, runs/s, robot-steps per run) of a sweep into a fresh store (the executor already warm)."""
    from swarmforage.experiments.sweep import run_sweep
    from swarmforage.store import open_store

    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        with open_store(Path(tmp) / "bench.sqlite") as st:
            report = run_sweep(exp, st, executor)
            wall = time.perf_counter() - t0
            steps = [json.loads(r["result_json"])["steps"] * n_robots for r in st.rows()]
    assert report.complete, report
    per_run = sum(steps) / len(steps)
    return len(steps) / wall * per_run, len(steps) / wall, per_run


def _warm_local(exp, workers: int):
    from swarmforage.executors import LocalExecutor, RunItem

    ex = LocalExecutor(workers)
    ex.start(exp.warm)
    list(ex.map(_idle, [[RunItem(f"idle{i}", "{}", i)] for i in range(workers)]))  # spawn and warm every worker
    return ex


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=24, help="runs per multi-core measurement")
    parser.add_argument("--single", type=int, default=4, help="runs per one-core measurement")
    parser.add_argument("--rounds", type=int, default=3,
                        help="alternating bare / sweep measurements (pairs share the machine's load)")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    args = parser.parse_args(argv)

    from swarmforage import SimConfig
    from swarmforage.executors import InlineExecutor
    from swarmforage.experiments.runners import warm_simulation
    from swarmforage.experiments.user import user_experiment

    standard = SimConfig()
    n = standard.swarm.n_robots

    def experiment(reps: int):
        return user_experiment({"experiment": {"name": "bench-sweep", "reps": reps},
                                "base": standard.to_dict(), "axes": {"world": [standard.world.name]}})

    multi, single = experiment(args.runs), experiment(args.single)
    print(f"standard scenario: {standard.world.name}, {n} robots, {standard.label}, vision P_s2s = P_u2s = "
          f"{standard.vision.p_s2s:g} at {standard.vision.rate_hz:g} Hz; {args.rounds} rounds; {args.workers} workers "
          f"on {os.cpu_count()} cores; load average before {os.getloadavg()[0]:.2f}")
    warm_simulation()
    rows = {"bare1": [], "inline": [], "bare": [], "sweep": []}
    with cf.ProcessPoolExecutor(args.workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        list(pool.map(_bare_share, [[] for _ in range(args.workers)]))  # start and warm the workers
        for _ in range(args.rounds):  # pairs measured back to back, so other load hits both alike
            rows["bare1"].append(_bare_share([(s.config_json, s.seed) for s in single.specs()]))
            rows["inline"].append(_sweep(single, InlineExecutor(), n))
            rows["bare"].append(_bare(pool, multi.specs(), args.workers))
            rows["sweep"].append(_sweep(multi, _warm_local(multi, args.workers), n))
    bare1 = [steps / sec for steps, sec in rows["bare1"]]
    inline = [r[0] for r in rows["inline"]]
    bare = rows["bare"]
    sweep = [r[0] for r in rows["sweep"]]
    per_run = rows["sweep"][0][2]

    def fmt(xs):
        return ", ".join(f"{x / 1e6:.3f}" for x in xs)

    def overhead(a, b):
        return 100 * (1 - statistics.median(x / y for x, y in zip(a, b)))

    print(f"bare kernel, 1 core:            best {max(bare1) / 1e6:.3f} M robot-steps/s  (rounds: {fmt(bare1)})")
    print(f"sweep, inline executor, 1 core: best {max(inline) / 1e6:.3f} M robot-steps/s  (rounds: {fmt(inline)})")
    print(f"bare kernel, {args.workers} cores:           best {max(bare) / 1e6:.3f} M robot-steps/s  (rounds: {fmt(bare)})")
    print(f"sweep, local executor, {args.workers} cores: best {max(sweep) / 1e6:.3f} M robot-steps/s  (rounds: {fmt(sweep)})"
          f" = runs/s x {per_run:,.0f} robot-steps per run")
    print(f"sweep overhead vs bare kernel, median of paired rounds: 1 core {overhead(inline, bare1):+.1f} %, "
          f"{args.workers} cores {overhead(sweep, bare):+.1f} % (target < 5 %); best vs best at {args.workers} cores "
          f"{100 * (1 - max(sweep) / max(bare)):+.1f} %")
    print(f"load average after: {os.getloadavg()[0]:.2f} (other processes share these cores: compare paired rounds)")
    hours = GAINS_RUNS * per_run / max(sweep) / 3600
    print(f"projected gains experiment ({GAINS_RUNS:,} runs) on this machine: {hours:,.0f} h ({hours / 24:,.1f} days) "
          "at the standard scenario's cost per run and the best sweep throughput")
    return 0


if __name__ == "__main__":
    sys.exit(main())
