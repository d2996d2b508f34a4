"""The study's gain search by racing instead of brute force (prints figures, asserts nothing).

    .venv/bin/python benchmarks/bench_tune_gains.py [--budget 54000] [--store tune-gains.sqlite]
        [--method race|tpe|both] [--space grid|real] [--worlds W1,W2] [--validate 10]
        [--workers N] [--seed 0] [--max-time S] [--figures DIR]

Task (issue 23, "must show"): the study's standard scenario (``SimConfig()``: 36 robots,
RepAtt, N100-Q40), the ten worlds as instances, objective t_90 normalised per (world, seed) by
Random Walk on the same seed, and the space

- ``grid`` (default): the study's 900 combinations, a_m, r_m ∈ {1, 2, 4, 6, 8, 10} and
  a_d, r_d ∈ {1, 10, 50, 100, 1000} (categorical);
- ``real``: a_m, r_m ∈ [1, 10] and a_d, r_d ∈ [1, 1000] on a log scale.

The brute-force study spent 900 × 10 × 30 = 270,000 runs on N100-Q40 (540,000 with N0-Q1);
the default budget, 54,000 runs, is 10 % of that, reference runs included. After the search
the elites and the study's winner A4m100d-R1m10d are validated on the same fresh seeds
(``--validate`` reps per world, a namespace the search never used), and the script prints the
runs spent, the wall time, each validated score S = mean over worlds of
mean t_90 / mean RW t_90 with its 95 % bootstrap CI, and the ratio S_best / S_study (the
issue's goal: at most 1.02). ``--method both`` runs racing and Optuna TPE at equal budget on
one ledger (each counts its own runs; a run the other already made is read back, not
recomputed, which saves wall time but no budget).

Resumable: rerun with the same ``--store`` and it continues where it stopped. At full size it
takes hours on 2 cores (the ledger's run rate): run it on an idle machine, or with
``--budget`` small to check it works. ``--max-time`` shortens the simulated time limit (a
censored run enters at the limit), for quick checks only.
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings

MULTIPLIERS = (1, 2, 4, 6, 8, 10)
DIVISORS = (1, 10, 50, 100, 1000)
STUDY = {"controller.a_m": 4, "controller.a_d": 100, "controller.r_m": 1, "controller.r_d": 10}


def space(kind: str) -> dict:
    import swarmforage as sf

    if kind == "grid":
        return {"controller.a_m": list(MULTIPLIERS), "controller.a_d": list(DIVISORS),
                "controller.r_m": list(MULTIPLIERS), "controller.r_d": list(DIVISORS)}
    return {"controller.a_m": sf.Real(1, 10), "controller.a_d": sf.Real(1, 1000, log=True),
            "controller.r_m": sf.Real(1, 10), "controller.r_d": sf.Real(1, 1000, log=True)}


def main(argv: list[str] | None = None) -> int:
    import swarmforage as sf
    from swarmforage.worlds import WORLDS

    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--budget", type=int, default=54_000, help="runs per search, reference runs included")
    p.add_argument("--store", default="tune-gains.sqlite", help="the ledger (rerun to continue)")
    p.add_argument("--method", default="race", choices=("race", "tpe", "both"))
    p.add_argument("--space", default="grid", choices=("grid", "real"))
    p.add_argument("--worlds", default=",".join(WORLDS), help="comma-separated worlds (default: the ten)")
    p.add_argument("--validate", type=int, default=10, help="fresh reps per world for the validation")
    p.add_argument("--workers", type=int, default=None)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--max-time", type=float, default=None, help="simulated s before a run is censored (checks only)")
    p.add_argument("--figures", default=None, metavar="DIR", help="write the alive and elites figures (PNG) here")
    args = p.parse_args(argv)
    warnings.simplefilter("ignore", RuntimeWarning)
    base = sf.SimConfig()
    if args.max_time is not None:
        base = base.replace(run={"max_time": args.max_time})
    worlds = [w.strip() for w in args.worlds.split(",") if w.strip()]
    methods = ("race", "tpe") if args.method == "both" else (args.method,)
    traces = {}
    print(f"gain search: space {args.space}, {len(worlds)} worlds, budget {args.budget} runs per method, "
          f"validation {args.validate} fresh reps per world, store {args.store}")
    for method in methods:
        t0 = time.perf_counter()
        result = sf.tune(base, space(args.space), {"world": worlds}, budget=args.budget, seed=args.seed,
                         workers=args.workers, store=args.store, validate=args.validate, method=method,
                         compare={"A4m100d-R1m10d (study)": STUDY})
        wall = time.perf_counter() - t0
        traces[method] = result.trace
        overall = result.validation[result.validation.instance == "all"].set_index("name")
        study = overall.loc["A4m100d-R1m10d (study)"]
        print(f"\n[{method}] runs spent {result.runs} of {args.budget} (+ {result.validation_runs} validation), "
              f"wall {wall:.0f} s, candidates raced {len(result.outcome.candidates) if result.outcome else '?'}")
        print(f"[{method}] best {result.best}")
        for name, row in overall.iterrows():
            print(f"[{method}]   {name:55s} S = {row.score:.4f}  95% CI [{row.ci_low:.4f}, {row.ci_high:.4f}]")
        print(f"[{method}] S_best / S_study = {result.score / study.score:.4f} (goal <= 1.02)")
        if args.figures:
            from pathlib import Path

            from swarmforage.design.figures import plot_elites, save_figure

            Path(args.figures).mkdir(parents=True, exist_ok=True)
            save_figure(plot_elites(result.validation), Path(args.figures) / f"gains-{method}-elites.png")
    if args.figures:
        from pathlib import Path

        from swarmforage.design.figures import plot_alive, plot_progress, save_figure

        if "race" in traces:
            save_figure(plot_alive(traces["race"]), Path(args.figures) / "gains-alive.png")
        save_figure(plot_progress(traces), Path(args.figures) / "gains-progress.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
