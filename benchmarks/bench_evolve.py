"""Neuroevolution: the mlp controller's speed, the evolution's throughput, and an evolved network beside the study's.

    .venv/bin/python benchmarks/bench_evolve.py [--seconds 5] [--pairs 5] [--generations 12] [--popsize 8]
                                                [--reps 2] [--validate 10] [--workers N] [--max-time 3000] [--decide-every 1]
                                                [--compare] [--store evolve-bench.sqlite]
                                                [--skip-speed | --speed-only | --throughput-only] [--profile]

1. Speed (one process, warm numba cache): robot-steps/s of complete simulations of the standard
   scenario (One50m, 36 robots, N100-Q40) under RepAtt and under the mlp controller (the
   hand-set network, a random 8-hidden-unit one, and the evolved network of
   examples/evolve/best.toml, also with ``controller.decide_every = 4``), in ``--pairs`` rounds of alternating pairs: each mlp
   measurement right after its own RepAtt one, so both share the machine's load of that
   minute. Printed: per network the median rate and the median of the pairs' ratios to
   RepAtt (target >= 0.5), with the load average before and after.
2. ``--compare``: CMA-ES and OpenAI-ES on the same budget (same generations × popsize, same
   instances and seeds), each validated; the validated scores and wall times printed (how
   the default method was picked, docs/design.md).
3. An evolution (CMA-ES) on One50m + Uniform50m with N100-Q40's noise and filter, normalised by
   Random Walk; then the evolved network, RW, RepAtt N0-Q1 and RepAtt N100-Q40 (the study's
   best gains A4m100d-R1m10d) on the same ``--validate`` fresh seeds per world: mean t_90 with its
   95 % t-interval per world. Its throughput — robot-steps of all its runs per wall second,
   and per worker — is printed beside RepAtt's single-process kernel rate.

``--throughput-only``: step 3's throughput alone, on a short evolution (3 generations unless
``--generations`` says otherwise, no validation unless ``--validate`` says otherwise, a new
ledger), between two measurements of RepAtt's kernel rate (``--seconds`` each, one process):
robot-steps/s of the evolution per worker as a fraction of their mean, the load average printed
before and after. ``--profile`` (with step 3 or ``--throughput-only``): the evolution's workers
time their runs (``evolve_loop_timing.py``; the same results) and the wall time is split into
shares: inside runs, start-up, generations' idle heads and tails, the coordinator alone; plus the
rate of the mlp and RW runs inside ``simulate``, as a fraction of RepAtt's.

Prints figures; asserts nothing. The figures are only meaningful on an otherwise idle machine.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from sim_rate import sim_rate  # noqa: E402  (benchmarks/, the script's folder, is on sys.path)

WORLDS = ["One50m", "Uniform50m"]
BASELINES: dict[str, dict[str, Any]] = {"RW": {"controller.kind": "rw"},
             "RepAtt N0-Q1": {"controller.kind": "repatt", "comm.noise": 0.0, "comm.queue": 1},
             "RepAtt N100-Q40": {"controller.kind": "repatt", "comm.noise": 1.0, "comm.queue": 40}}


def rate(config, seconds: float) -> float:
    """Robot-steps per second of complete simulations of ``config`` (seeds 0, 1, …) for ``seconds``."""
    return sim_rate(config, seconds).steps_per_s


def rates(config, seconds: float) -> tuple[float, float]:
    """Robot-steps per wall second and per CPU second of this process, of complete simulations for ``seconds``."""
    r = sim_rate(config, seconds)
    return r.steps_per_s, r.steps_per_cpu_s


def cpu_seconds() -> float:
    """CPU seconds (user + system) of this process and of its finished (reaped) child processes."""
    import resource

    me, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + children.ru_utime + children.ru_stime


def speed(seconds: float, max_time: float, pairs: int = 5) -> float:
    """Print the mlp networks' robot-steps/s beside RepAtt's (alternating pairs); return RepAtt's median rate."""
    from swarmforage import SimConfig
    from swarmforage.controllers.mlp_config import n_weights, unflatten

    g = np.random.default_rng(0)
    run = {"max_time": max_time}
    repatt = SimConfig.from_dict({"run": run})
    best = SimConfig.loads((ROOT / "examples" / "evolve" / "best.toml").read_text()).replace(run=run)
    configs = {
        "mlp hand-set (h4)": SimConfig.from_dict({"controller": {"kind": "mlp"}, "run": run}),
        "mlp random (h8)": SimConfig.from_dict({"controller": {"kind": "mlp", "hidden": 8, "weights": [
            list(r) for r in unflatten(g.normal(0, 1, n_weights(8)), 8)]}, "run": run}),
        "mlp evolved (h4)": best,
        "mlp evolved k=4": best.replace(controller={"decide_every": 4}),  # a control period of 4 decisions
    }
    print(f"  load average before: {' '.join(f'{v:.2f}' for v in os.getloadavg())}", flush=True)
    base: list[float] = []
    rates: dict[str, list[float]] = {k: [] for k in configs}
    ratios: dict[str, list[float]] = {k: [] for k in configs}
    for p in range(pairs):
        for k, c in configs.items():
            r0 = rate(repatt, seconds)
            r1 = rate(c, seconds)
            base.append(r0)
            rates[k].append(r1)
            ratios[k].append(r1 / r0)
        print(f"  pair round {p + 1}/{pairs}: " + "  ".join(f"{k[4:]} {ratios[k][-1]:.2f}" for k in configs),
              flush=True)
    med = float(np.median(base))
    print(f"  {'repatt N100-Q40':18s} {med / 1e6:6.2f} M robot-steps/s (median of {len(base)})", flush=True)
    for k in configs:
        print(f"  {k:18s} {float(np.median(rates[k])) / 1e6:6.2f} M robot-steps/s (median of {pairs})  "
              f"{float(np.median(ratios[k])):5.2f} x RepAtt (median of {pairs} pairs; "
              f"range {min(ratios[k]):.2f}-{max(ratios[k]):.2f})", flush=True)
    print(f"  load average after: {' '.join(f'{v:.2f}' for v in os.getloadavg())}", flush=True)
    return med


def robot_steps(store: Path, experiments: list[str], n_robots: int, dt: float) -> int:
    from swarmforage.store import open_store

    with open_store(store) as led:
        return sum(int(round((r.t_end or 0.0) / dt)) * n_robots for e in experiments for r in led.runs(e))


def t_interval(x: np.ndarray) -> str:
    from scipy import stats

    m = float(np.mean(x))
    if x.size < 2:
        return f"{m:8.1f}"
    half = float(stats.t.ppf(0.975, x.size - 1) * np.std(x, ddof=1) / math.sqrt(x.size))
    return f"{m:8.1f} ± {half:6.1f}"


def evolve_measured(base, instances, store: Path, args, common: dict[str, Any]):
    """Step 3's evolution (CMA-ES, validated on ``--validate`` seeds); with ``--profile`` its runs are
    timed in the workers and the shares of its wall time printed (module docstring)."""
    from swarmforage import evolve

    if not args.profile:
        return evolve(base, instances, method="cma", store=store, validate=args.validate, **common)
    from evolve_loop_timing import TimingExecutor, shares, timed_objective

    executor = TimingExecutor(args.workers)
    t0 = time.time()
    with timed_objective() as spans:
        result = evolve(base, instances, method="cma", store=store, validate=args.validate,
                        **{**common, "workers": None}, executor=executor)
    t1 = time.time()
    parts = shares(executor.timings, spans, t0, t1, executor.workers)
    print(f"  profile of the evolution's {executor.workers} workers' wall time ({len(executor.timings)} runs, "
          f"{len(spans)} evaluations, {t1 - t0:.1f} s): " + ", ".join(f"{k} {v:.1%}" for k, v in parts.items()),
          flush=True)
    firsts = sorted(min(t["start"] for t in executor.timings if t["pid"] == p) - t0
                    for p in {t["pid"] for t in executor.timings})
    print(f"    start-up: the first generation was asked for {spans[0][0] - t0:.1f} s after evolve() was called "
          f"(the strategy built, cma imported); the workers' first runs began at " +
          ", ".join(f"{x:.1f}" for x in firsts) + " s", flush=True)
    for kind in ("mlp", "rw"):
        mine = [t for t in executor.timings if t["kind"] == kind]
        if mine:
            n = sum(t["robot_steps"] for t in mine)
            print(f"    {kind} runs: {len(mine)}, {n / 1e6:.1f} M robot-steps; inside simulate() "
                  f"{n / sum(t['simulate'] for t in mine) / 1e6:.2f} M robot-steps per wall s, "
                  f"{n / sum(t['simulate_cpu'] for t in mine) / 1e6:.2f} M per CPU s", flush=True)
    return result


def report_throughput(store: Path, base, wall: float, workers: int | None, repatt_rate: float) -> None:
    """Print the evolution's robot-steps per wall second, in all and per worker, and per worker / RepAtt's rate."""
    steps = robot_steps(store, ["evolve", "evolve-validate"], base.swarm.n_robots, base.run.dt)
    workers = workers or os.cpu_count() or 1
    print(f"  evolution throughput {steps / wall / 1e6:.2f} M robot-steps/s over {workers} workers "
          f"({steps / wall / workers / 1e6:.2f} M per worker)"
          + (f" = {steps / wall / workers / repatt_rate:.2f} x RepAtt's kernel rate per core"
             if math.isfinite(repatt_rate) else ""), flush=True)


def throughput_only(args) -> None:
    """``--throughput-only``: RepAtt's kernel rate, a short evolution's throughput, RepAtt's rate again."""
    from swarmforage import SimConfig

    def load() -> str:
        return " ".join(f"{v:.2f}" for v in os.getloadavg())

    repatt = SimConfig.from_dict({"run": {"max_time": args.max_time}})
    base = SimConfig.from_dict({"controller": {"kind": "mlp", "decide_every": args.decide_every},
                                "comm": {"noise": 1.0, "queue": 40},
                                "run": {"max_time": args.max_time}})
    store = Path(args.store or f"evolve-throughput-{os.getpid()}.sqlite")
    if store.exists():
        raise SystemExit(f"--store {store} exists: the throughput needs a new ledger (stored runs are not rerun)")
    print(f"evolution throughput: {args.generations} generations x {args.popsize} vectors, {args.reps} reps x "
          f"{len(WORLDS)} worlds, validate {args.validate}, max_time {args.max_time:g} s; load average {load()}",
          flush=True)
    before, before_cpu = rates(repatt, args.seconds)
    print(f"  RepAtt N100-Q40 kernel rate before: {before / 1e6:.2f} M robot-steps/s ({before_cpu / 1e6:.2f} M per "
          "CPU s; one process)", flush=True)
    common = dict(generations=args.generations, popsize=args.popsize, reps=args.reps, workers=args.workers,
                  sigma0=0.5, seed=0, progress=False)
    c0 = cpu_seconds()
    result = evolve_measured(base, {"world": WORLDS}, store, args, common)
    cpu = cpu_seconds() - c0  # the coordinator's and the workers' (reaped when the evolution closed its pool)
    after, after_cpu = rates(repatt, args.seconds)
    print(f"  RepAtt N100-Q40 kernel rate after: {after / 1e6:.2f} M robot-steps/s ({after_cpu / 1e6:.2f} M per "
          f"CPU s); load average {load()}", flush=True)
    print(f"  {result.runs} runs, {result.wall_s:.1f} s wall, {cpu:.1f} CPU s (coordinator and workers)", flush=True)
    report_throughput(store, base, result.wall_s, args.workers, (before + after) / 2)
    steps = robot_steps(store, ["evolve", "evolve-validate"], base.swarm.n_robots, base.run.dt)
    print(f"  per CPU second (what a machine with a free core per process would give, less the idle waits of the "
          f"profile's start-up, heads and tails): {steps / cpu / 1e6:.2f} M robot-steps = "
          f"{steps / cpu / ((before_cpu + after_cpu) / 2):.2f} x RepAtt's per CPU second", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=5.0, help="seconds per speed measurement")
    ap.add_argument("--pairs", type=int, default=5, help="rounds of alternating RepAtt / mlp speed pairs")
    ap.add_argument("--generations", type=int, default=None, help="default 12 (3 with --throughput-only)")
    ap.add_argument("--popsize", type=int, default=8)
    ap.add_argument("--decide-every", type=int, default=1,
                    help="the networks' control period in decisions (controller.decide_every; 4 = 10 Hz, EvoStick's)")
    ap.add_argument("--reps", type=int, default=2, help="repetitions per world per generation")
    ap.add_argument("--validate", type=int, default=None,
                    help="fresh seeds per world for the comparison (default 10; 0 with --throughput-only)")
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--max-time", type=float, default=3000.0, help="run.max_time of the evolution's runs (s)")
    ap.add_argument("--store", default=None, help="ledger (default: a new one in the current folder)")
    ap.add_argument("--compare", action="store_true", help="also compare CMA-ES and OpenAI-ES on the same budget")
    ap.add_argument("--skip-speed", action="store_true")
    ap.add_argument("--speed-only", action="store_true", help="only step 1 (the kernel speed)")
    ap.add_argument("--throughput-only", action="store_true",
                    help="only the evolution's throughput, on a short evolution, beside RepAtt's kernel rate")
    ap.add_argument("--profile", action="store_true",
                    help="time the evolution's runs in the workers and print where its wall time goes")
    ap.add_argument("--out", default="evolve-bench", help="folder for best.toml and fitness.png")
    args = ap.parse_args()
    if args.generations is None:
        args.generations = 3 if args.throughput_only else 12
    if args.validate is None:
        args.validate = 0 if args.throughput_only else 10
    if args.throughput_only:
        throughput_only(args)
        return

    from swarmforage import SimConfig, evolve
    from swarmforage.design.evolve import VALIDATION_NAMESPACE
    from swarmforage.design.objective import Objective

    repatt_rate = math.nan
    if not args.skip_speed:
        print("1. kernel speed (One50m, 36 robots, one process)", flush=True)
        repatt_rate = speed(args.seconds, args.max_time, args.pairs)
        if args.speed_only:
            return
    store = Path(args.store or f"evolve-bench-{os.getpid()}.sqlite")
    base = SimConfig.from_dict({"controller": {"kind": "mlp", "decide_every": args.decide_every},
                                "comm": {"noise": 1.0, "queue": 40},
                                "run": {"max_time": args.max_time}})
    instances = {"world": WORLDS}
    common = dict(generations=args.generations, popsize=args.popsize, reps=args.reps, workers=args.workers,
                  sigma0=0.5, seed=0)
    result = None
    if args.compare:
        print(f"2. CMA-ES vs OpenAI-ES, same budget ({args.generations} generations × {args.popsize}, "
              f"{args.reps} reps × {len(WORLDS)} worlds), validated on {args.validate} seeds per world", flush=True)
        for method in ("cma", "openai-es"):
            r = evolve(base, instances, method=method, store=store if method == "cma" else
                       store.with_suffix(f".{method}.sqlite"),
                       validate=args.validate, progress=False, **common)
            last = r.generations.iloc[-1]
            print(f"  {method:10s} validated score {r.score:.3f} [{r.validation['ci_low'].iloc[-1]:.3f}, "
                  f"{r.validation['ci_high'].iloc[-1]:.3f}]  last population median {last['median']:.3f}  "
                  f"{r.runs} runs  {r.wall_s:.0f} s", flush=True)
            if method == "cma":
                result = r  # step 3's evolution (same settings, same store)
    print(f"3. evolution (cma) on {' + '.join(WORLDS)}, N100-Q40 noise, normalised by RW", flush=True)
    if result is None:
        result = evolve_measured(base, instances, store, args, common)
    wall = result.wall_s
    paths = result.save(args.out)
    print(f"  {result.runs} runs, {wall:.0f} s wall; best network {paths['best.toml']}, figure {paths['fitness.png']}")
    report_throughput(store, base, wall, args.workers, repatt_rate)
    # the baselines on the validation's seeds (same namespace, so the same seeds per world)
    with Objective(result.best_config, instances, reference=None, store=store, workers=args.workers,
                   namespace=VALIDATION_NAMESPACE) as obj:
        cands: list[dict[str, Any]] = [{"controller.weights": result.best["controller.weights"]}, *BASELINES.values()]
        df = obj.evaluate(cands, range(len(WORLDS)), range(args.validate))
    names = ["mlp evolved", *BASELINES]
    print(f"  validated t_90 (s), mean ± 95 % t-interval over {args.validate} seeds per world "
          f"(censored runs at {args.max_time:g} s):")
    print("  " + " " * 17 + "".join(f"{w:>22s}" for w in WORLDS))
    for c, name in enumerate(names):
        cells = []
        for i in range(len(WORLDS)):
            part = df[(df.candidate == c) & (df.instance == i)]
            cens = int(part["censored"].sum())
            cells.append(f"{t_interval(part['value'].to_numpy())}{'*' * (cens > 0):1s}")
        print(f"  {name:17s}" + "".join(f"{x:>22s}" for x in cells), flush=True)
    print("  (* some runs censored)")


if __name__ == "__main__":
    main()
