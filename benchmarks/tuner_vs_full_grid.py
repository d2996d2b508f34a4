"""Where a tuned gain combination stands in the full-size gain search (it runs nothing).

    nice .venv/bin/python benchmarks/tuner_vs_full_grid.py --store study.sqlite [--profile paper]
        [--gains A2m50d-R1m100d,A4m100d-R1m10d] [--comm n100q40] [--top 5]

The racing tuner (``swarmforage tune examples/tune/gains.toml``, ``benchmarks/bench_tune_gains.py``)
searches the study's 900 combinations with a small budget and scores a combination by

    S = (1/10) Σ_w  mean t_90(w) / mean t_90 of Random Walk (w)

over the ten worlds (N100-Q40). The full-size gain search (``swarmforage experiment gains``: every
combination, 30 repetitions per world) measures the same S for all 900 — its table's
``mean_normalised``, with RW = A1m1d-R1m1d (all gains 1) in the same world — and the study's own
criterion, the sum of per-world ranks. This prints, for each combination named, its S and its
place among the 900 by S and by the rank sum, beside the full grid's best by each, so a tuner's
pick (found with, e.g., 1,500 runs) can be checked against the 270,000 N100-Q40 runs of the grid.
Both criteria pick the extreme of 900 noisy means, so the full grid's best is itself a little
optimistic (the winner's curse); the S of a combination chosen elsewhere is not.
"""

from __future__ import annotations

import argparse

from swarmforage.experiments.tables import ledger_runs


def places(rows: list[dict]) -> tuple[dict[str, int], dict[str, int]]:
    """gains -> its place (1 = best) by the rank sum (the table's order) and by mean_normalised S."""
    by_sum = {r["gains"]: i + 1 for i, r in enumerate(rows)}
    by_s = {r["gains"]: i + 1 for i, r in enumerate(sorted(rows, key=lambda r: (r["mean_normalised"], r["gains"])))}
    return by_sum, by_s


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--store", required=True, help="a ledger holding the full-size gain search")
    ap.add_argument("--profile", default="paper", choices=("paper", "original"))
    ap.add_argument("--gains", default="A2m50d-R1m100d,A4m100d-R1m10d",
                    help="combinations to place (default: the racing tuner's pick at 1,500 runs and the study's)")
    ap.add_argument("--comm", default="n100q40", choices=("n100q40", "n0q1"))
    ap.add_argument("--top", type=int, default=5, help="how many of the full grid's best to print by each criterion")
    args = ap.parse_args()
    experiment, runs = ledger_runs("gains", args.store, args.profile)
    rows = [dict(r) for r in experiment.table(runs).part(f"ranking_{args.comm}").rows] if runs else []
    if len(rows) < 900 or any(r["worlds"] < 10 for r in rows):
        raise SystemExit(f"--store {args.store}: the gain search under {args.profile} is not complete "
                         f"({len(rows)} combinations; the full grid has 900 in ten worlds each)")
    by_sum, by_s = places(rows)
    named = {r["gains"]: r for r in rows}
    print(f"profile {args.profile}, the gain search's {len(runs)} runs; {args.comm}: S = mean over the ten worlds "
          "of t_90 / RW's")
    print(f"{'gains':<20}{'S':>8}{'place by S':>12}{'place by rank sum':>19}{'rank sum':>10}")
    for g in [x.strip() for x in args.gains.split(",") if x.strip()]:
        if g not in named:
            raise SystemExit(f"--gains: {g!r} is not one of the grid's 900 combinations (a_m, r_m in 1, 2, 4, 6, 8, "
                             f"10; a_d, r_d in 1, 10, 50, 100, 1000; written as in A4m100d-R1m10d)")
        r = named[g]
        print(f"{g:<20}{r['mean_normalised']:>8.4f}{by_s[g]:>12d}{by_sum[g]:>19d}{r['score']:>10g}")
    for label, order in (("S", by_s), ("rank sum", by_sum)):
        best = sorted(order, key=order.get)[:args.top]
        print(f"full grid's best by {label}: " + ", ".join(f"{g} ({named[g]['mean_normalised']:.4f})" for g in best))


if __name__ == "__main__":
    main()
