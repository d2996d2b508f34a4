"""ALNS planner vs the study's own plans, on the study's five layouts (SPEC §7).

Run::

    .venv/bin/python benchmarks/bench_alns.py [--iterations 25000] [--seed 0] [--layouts One Two ...]

For each layout it evaluates the study's ``-180.xy`` plan with our kinematic rule (0.605 m/s,
pick on arrival then 5 s stop; makespan = time of the 180th pickup), plans afresh (no cache)
with 36 robots from the study's start poses, and prints both side by side with the lower
bound and the planner's runtime (wall and CPU seconds of one process, JIT compilation
excluded). It asserts nothing about speed; the last line says whether ours is lower on
every layout. Reads the study's files from ``../shared/data/original`` (relative to the
repository root) and stops with a message when they are absent.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from swarmforage.planning import Problem, lower_bound_s, makespan_s, plan, read_xy
from swarmforage.worlds import load_layout_csv, load_starts_csv

DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "original"
STEMS = {
    "One": "20180208_w_swarm1_circular_one_region_cluster",
    "Two": "20180208_w_swarm1_circular_two_region_cluster",
    "Four": "20180209_w_swarm1_circular_four_clusters",
    "Half": "20180209_w_swarm1_circular_half_cluster_half_uniform",
    "Uniform": "20180209_w_swarm1_circular_uniform_litter",
}
SPEED = 0.605  # m/s, the study's robots (rVel 10 rad/s wheels)


def study_problem(layout: str) -> Problem:
    targets = load_layout_csv(DATA / "worlds" / f"litter_positions_{layout}.csv")
    starts = load_starts_csv(DATA / "robots" / "robot_start_positions_r36.csv")
    return Problem(targets, starts, k=180, capacity=5, speed=SPEED, service=5.0)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--iterations", type=int, default=25_000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--layouts", nargs="+", default=list(STEMS), choices=list(STEMS))
    args = ap.parse_args(argv)
    if not DATA.is_dir():
        print(f"bench_alns: the study's data is not at {DATA}; nothing to compare", file=sys.stderr)
        return 1
    plan(study_problem("One"), iterations=5, seed=0)  # compile / load the kernels outside the timing

    header = (f"{'layout':8s} {'study -180':>10s} {'study -200':>10s} {'ours':>8s} {'bound':>8s} "
              f"{'ours-study':>10s} {'dist m':>8s} {'trips':>5s} {'wall s':>7s} {'cpu s':>7s}")
    print(f"ALNS, 36 robots, k = 180 of 200, v = {SPEED} m/s, 5 s per pick, {args.iterations} iterations, "
          f"seed {args.seed}; makespan = time of the 180th pickup, s")
    print(header)
    print("-" * len(header))
    all_lower = True
    for layout in args.layouts:
        problem = study_problem(layout)
        study = {n: makespan_s(problem, read_xy(DATA / "alns_routes" / f"{STEMS[layout]}-{n}.xy", problem.targets).routes)
                 for n in (180, 200)}
        wall0, cpu0 = time.perf_counter(), time.process_time()
        ours = plan(problem, iterations=args.iterations, seed=args.seed)
        wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
        all_lower &= ours.makespan_s < study[180]
        trips = sum(r.count(-1) for r in ours.routes)
        print(f"{layout:8s} {study[180]:10.2f} {study[200]:10.2f} {ours.makespan_s:8.2f} {lower_bound_s(problem):8.2f} "
              f"{ours.makespan_s - study[180]:10.2f} {ours.total_distance_m:8.1f} {trips:5d} {wall:7.1f} {cpu:7.1f}",
              flush=True)
    print("-" * len(header))
    print("study -200: the study's all-200 plan, read to its 180th pickup. "
          f"Ours lower than the study's -180 plan on every layout: {'yes' if all_lower else 'NO'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
