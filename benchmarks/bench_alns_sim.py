"""ALNS baseline in the simulator: simulated t_90 next to the plan's kinematic makespan, all ten worlds.

    .venv/bin/python benchmarks/bench_alns_sim.py [--iterations 25000] [--seeds 3]

Plans are made once per layout (the 100 m worlds share the 50 m targets and start poses, so
they share the plan) and cached in $SWARMFORAGE_CACHE. Prints a table; asserts nothing.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from swarmforage import SimConfig, simulate
from swarmforage.planning import makespan_s, plan_targets, problem_from_config, routes_for
from swarmforage.worlds import WORLDS


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--iterations", type=int, default=25_000)
    ap.add_argument("--seeds", type=int, default=3)
    args = ap.parse_args()
    print(f"{'world':<12} {'makespan (s)':>12} {'sim t_90 (s)':>14} {'ratio':>6} {'all 180':>8} {'plan s':>7}")
    for name in WORLDS:
        cfg = SimConfig.from_profile("paper", world={"name": name},
                                     controller={"kind": "alns", "plan_iterations": args.iterations})
        t0 = time.perf_counter()
        routes = routes_for(cfg)
        t_plan = time.perf_counter() - t0
        kin = makespan_s(problem_from_config(cfg), [[int(t) for t in row if t != -2] for row in routes],
                         plan_targets(cfg, 200))
        runs = [simulate(cfg, s, routes=routes) for s in range(args.seeds)]
        t90 = np.array([r.t_90 if r.t_90 is not None else np.nan for r in runs])
        ok = all(not r.censored for r in runs)
        print(f"{name:<12} {kin:12.1f} {np.nanmean(t90):10.1f} ± {np.nanstd(t90):3.1f} {np.nanmean(t90) / kin:6.2f} "
              f"{str(ok):>8} {t_plan:7.1f}")


if __name__ == "__main__":
    main()
