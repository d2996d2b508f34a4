"""Cost of per-step collection: the built-in reporters at 1 Hz (every 40 steps) on the standard scenario.

    .venv/bin/python benchmarks/bench_collect.py [--pairs 8] [--max-time S]

Standard scenario: ``SimConfig()`` (One50m, 36 robots, RepAtt N100-Q40, dt = 0.025 s), each run
to its stopping rule (or ``--max-time``). Paired runs on the same seed — plain ``simulate`` and
``simulate(..., collect=40)`` — alternate which goes first, after one warm-up pair (numba cache
loaded). Times are CPU seconds of the process (``time.process_time``), so other processes on a
shared machine disturb them less than wall time. Per pair the overhead is ``(t_collect − t_plain) / t_plain``; the script prints each
pair, the median and the mean with its 95 % t-interval over pairs, the per-sample cost in µs
and checks the pairs gave identical results. The built-in reporters are sampled inside the
kernel (``collect.sampling_loop``). A third arm adds one Python reporter (``extra={"clock":
lambda sim: sim.time}``), which makes the run return to Python at every sample: the cost of a
user's reporter. Target: overhead <= 10 % (built-ins). Prints figures; asserts nothing about speed.
"""

from __future__ import annotations

import argparse
import statistics
import time

from swarmforage import SimConfig, simulate
from swarmforage.collect import Collect


def timed(config: SimConfig, seed: int, collect):
    """CPU seconds of this process for one run (wall time on a shared machine mostly measures the neighbours)."""
    t = time.process_time()
    result = simulate(config, seed, collect=collect)
    return time.process_time() - t, result


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=16)
    ap.add_argument("--max-time", type=float, default=None, help="simulated s per run (default: the standard 36000)")
    ap.add_argument("--every", type=int, default=40, help="collection interval in steps (40 = 1 Hz)")
    args = ap.parse_args()
    config = SimConfig() if args.max_time is None else SimConfig().replace(run={"max_time": args.max_time})
    timed(config.replace(run={"max_time": 5.0}), 0, args.every)  # warm-up: load the compiled kernel
    ratios, per_sample, python_ratios = [], [], []
    python = Collect(every=args.every, extra={"clock": lambda sim: sim.time})
    for i in range(args.pairs):
        seed = 1000 + i
        arms = {"plain": None, "collect": args.every, "python": python}
        order = ("plain", "collect", "python") if i % 2 == 0 else ("python", "collect", "plain")
        times, results = {}, {}
        for arm in order:
            times[arm], results[arm] = timed(config, seed, arms[arm])
        plain, coll = times["plain"], times["collect"]
        python_ratios.append((times["python"] - plain) / plain)
        same = results["plain"].to_json() == results["collect"].to_json() == results["python"].to_json()
        samples = results["collect"].collected["step"].nunique()
        ratios.append((coll - plain) / plain)
        per_sample.append((coll - plain) / samples * 1e6)
        print(f"pair {i}: seed {seed}, {results['plain'].steps} steps, plain {plain:.3f} s CPU, collect {coll:.3f} s CPU, "
              f"{samples} samples, overhead {100 * ratios[-1]:+.1f} %, identical result: {same}")
    mean = statistics.fmean(ratios)
    if len(ratios) > 1:
        from scipy.stats import t as student_t

        half = student_t.ppf(0.975, len(ratios) - 1) * statistics.stdev(ratios) / len(ratios) ** 0.5
        ci = f" (95 % CI {100 * (mean - half):+.1f} … {100 * (mean + half):+.1f} %)"
    else:
        ci = ""
    print(f"collection every {args.every} steps, built-in reporters, {config.world.name}, {config.swarm.n_robots} robots:")
    print(f"  overhead median {100 * statistics.median(ratios):+.1f} %, mean {100 * mean:+.1f} %{ci} over "
          f"{len(ratios)} pairs; {statistics.median(per_sample):.0f} µs per sample (target <= 10 %)")
    print(f"  with one Python reporter added (a return to Python at every sample): median "
          f"{100 * statistics.median(python_ratios):+.1f} %")


if __name__ == "__main__":
    main()
