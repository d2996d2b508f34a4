"""The largest E_r per world with the scaled time limits and read at one fixed limit (issue 25, item 5b).

    nice .venv/bin/python benchmarks/scalability_fixed_limit.py --store study.sqlite [--profile paper] [--limit 36000]

Reads the full-size scalability runs of a ledger (it runs nothing). The experiment gives n robots
``36,000 s · max(1, 36/n)`` so that the single robot, whose mean time E_1 divides every
``E_r = t̄_tp(1) / (n · t̄_tp(n))``, finishes (:mod:`swarmforage.experiments.scalability`). The
study gives every size 36,000 s: its single-robot runs that need longer stop there, so its
``t̄_tp(1)`` and every E_r are smaller. This prints, per algorithm and world, the largest E_r over
n = 9…100 both ways (``scalability.table(runs, limit=...)``: a later tp-th pick censored at the
limit), with its 95 % CI, its n, and how many of the 30 single-robot runs the limit cuts.
"""

from __future__ import annotations

import argparse

from swarmforage.experiments.tables import ledger_runs


def largest(rows: list[dict], algorithm: str) -> dict[str, dict]:
    """world -> the row of the largest E_r (n > 1) of ``algorithm``."""
    best: dict[str, dict] = {}
    for r in rows:
        if r["algorithm"] == algorithm and r["n_robots"] > 1 and r["E_r"] > best.get(r["world"], {"E_r": -1.0})["E_r"]:
            best[r["world"]] = r
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--store", required=True, help="a ledger holding the full-size scalability runs")
    ap.add_argument("--profile", default="paper", choices=("paper", "original"))
    ap.add_argument("--limit", type=float, default=36_000.0, help="the fixed time limit (s) to read the runs at")
    args = ap.parse_args()
    e, runs = ledger_runs("scalability", args.store, args.profile)
    scaled, fixed = (e.table(runs).part("efficiency").rows, e.table(runs, limit=args.limit).part("efficiency").rows)
    single = {r["world"] + r["algorithm"]: r["censored"] for r in fixed if r["n_robots"] == 1}
    print(f"profile {args.profile}: largest E_r (n > 1) per world, scaled limits | read at {args.limit:g} s "
          "(single-robot runs cut)")
    for algorithm in ("n0q1", "n100q40", "rw"):
        a, b = largest(list(scaled), algorithm), largest(list(fixed), algorithm)
        print(f"\n{algorithm}")
        for world in sorted(a, key=lambda w: -a[w]["E_r"]):
            x, y = a[world], b[world]
            print(f"  {world:12s} {x['E_r']:5.2f} [{x['E_r_low']:.2f}, {x['E_r_high']:.2f}] n={x['n_robots']:<3d} | "
                  f"{y['E_r']:5.2f} [{y['E_r_low']:.2f}, {y['E_r_high']:.2f}] n={y['n_robots']:<3d} "
                  f"{y['E_r_bound'] or '':2s} {single[world + algorithm]}/30 cut")


if __name__ == "__main__":
    main()
