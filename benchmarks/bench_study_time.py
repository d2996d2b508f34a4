"""How long the whole study takes: full-size wall time of every experiment (prints figures, asserts nothing).

    .venv/bin/python benchmarks/bench_study_time.py [--experiments foraging,queue,...] [--workers 2]
                                                    [--gains-share 0.10] [--share NAME=SHARE,...]
                                                    [--profile paper] [--ledger PATH] [--record [PATH]]

For each experiment (default: all but ``robustness``, which reuses the foraging runs and is
timed as its table only) it runs the full grid — the study's 30 repetitions — through the
same sweep as ``swarmforage experiment`` into one ledger, and prints

    experiment   runs   wall time   runs/s

The gain search (540,000 runs, hours on two cores) is projected: a random sample of
``--gains-share`` (default 10 %) of its runs, drawn evenly over the grid (every
``1/share``-th run spec in a seeded shuffle, so worlds, gains and comms are all represented),
is run and timed, and the full wall time is ``sample time / share``. ``--share`` projects any
other experiment the same way (e.g. ``--share vision-foraging=0.02``, for a session that cannot
give its 211,680 runs the hours they take); such rows say "projected". Runs already in
``--ledger`` are not rerun (resume after an interruption), and their time is not counted,
so use a fresh ledger for figures you report.

A full-size run longer than one sitting can be spread over several: rerun the same command
on the same ``--ledger`` (it resumes), then ``--timestamps`` reads the time back from the
ledger instead of running anything: per experiment, the sum of the gaps between consecutive
stored batches (each run's ``finished_at``), leaving out gaps over ``--pause`` seconds (the
time between sittings); an experiment not yet complete is projected from the share stored
(fair for a ``--share`` sample, which is spread evenly; a full-size sweep cut short stores its
runs in grid order, so finish it before reading its time).
(On one sitting this agrees with the clock within its start-up: gains 1,268 s against 1,280 s.)

``--record`` also writes the figures as JSON to
``src/swarmforage/experiments/study_time.json`` (or PATH), which the ``reproduce`` report
shows under "How long it took". It replaces the rows of the experiments measured now and keeps
the others (so a full-size vision-foraging read back with ``--timestamps --record`` takes the
place of its projection); each row says the code version and date it was measured at (a
read-back: the versions of the code that made its runs).

This takes hours of the machine's cores; run it when nothing else does, e.g.
``nohup .venv/bin/python benchmarks/bench_study_time.py --ledger study.sqlite > study_time.txt &``.
"""

from __future__ import annotations

import argparse
import os
import random
import sys
import time
from pathlib import Path

RECORD = Path(__file__).resolve().parents[1] / "src" / "swarmforage" / "experiments" / "study_time.json"
DEFAULT = ("queue", "foraging", "scalability", "vision-foraging", "vision-1d", "gains")


class _Sample:
    """An experiment whose specs are a seeded, evenly spread share of another's (for the gain search)."""

    def __init__(self, experiment, share: float, seed: int = 13):
        self._e = experiment
        self.share = share
        self.seed = seed

    def __getattr__(self, name):
        return getattr(self._e, name)

    def specs(self, options=None):
        specs = self._e.specs(options)
        order = list(range(len(specs)))
        random.Random(self.seed).shuffle(order)
        step = max(1, round(1 / self.share))
        return [specs[i] for i in sorted(order[::step])]


def _from_timestamps(args) -> None:
    """Per experiment: stored runs, active time (gaps between stored batches up to ``--pause`` s), runs/s."""
    import sqlite3

    from swarmforage.experiments.base import GridOptions
    from swarmforage.experiments.registry import get

    db = sqlite3.connect(f"file:{args.ledger}?mode=ro", uri=True)
    print(f"from the timestamps of {args.ledger} (gaps over {args.pause:g} s are pauses)")
    print(f"{'experiment':<18}{'runs':>9}{'wall time':>14}{'runs/s':>9}  note")
    total = 0.0
    rows = []
    for name in [n.strip() for n in args.experiments.split(",") if n.strip()]:
        stored = db.execute("select r.finished_at, r.code_version from runs r join points p using (point) "
                            "where p.experiment = ?", (name,)).fetchall()
        stamps = sorted(t for t, _ in stored)
        versions = sorted({v for _, v in stored})  # the code that made the runs, not this reader
        if len(stamps) < 2:
            print(f"{name:<18}{len(stamps):>9}  (too few stored runs)")
            continue
        gaps = [b - a for a, b in zip(stamps, stamps[1:])]
        active = sum(g for g in gaps if g <= args.pause * 1000) / 1000
        pauses = sum(g > args.pause * 1000 for g in gaps)  # sittings ended and holds, alike
        full = len(get(name).specs(GridOptions(profile=args.profile)))
        rate = len(stamps) / active
        took, note = active, f"full size, from the ledger's timestamps ({pauses} gaps over {args.pause:g} s left out)"
        if len(stamps) < full:
            took, note = full / rate, f"{len(stamps)} of {full} stored; projected"
        total += took
        rows.append({"experiment": name, "runs": full, "wall_s": round(took, 1), "runs_per_s": round(rate, 3),
                     "note": note, "version": ", ".join(versions)})
        print(f"{name:<18}{full:>9}{took / 60:>10.1f} min{rate:>9.2f}  {note}", flush=True)
    print(f"{'total':<18}{'':>9}{total / 60:>10.1f} min ({total / 3600:.2f} h)")
    return rows


def _record(path: Path, rows: list[dict], args) -> None:
    """Write ``rows`` into the record at ``path``: replacing those experiments' rows, keeping the others."""
    import datetime
    import json

    from swarmforage.version import code_version

    measured = {"measured": datetime.date.today().isoformat(), "version": code_version()}
    try:
        record = json.loads(path.read_text())
    except (OSError, ValueError):
        record = {"rows": []}
    new = {row["experiment"]: {**measured, **row} for row in rows}  # a row's own version (the runs') wins
    kept = [new.pop(row["experiment"], row) for row in record["rows"]]
    record.update({"cores": os.cpu_count(), "workers": args.workers, "profile": args.profile,
                   "rows": kept + list(new.values())})
    if "version" not in record or any("version" not in row for row in rows):  # measured now (a read-back keeps the record's date and version)
        record.update({"date": measured["measured"], "version": measured["version"]})
    record["total_s"] = round(sum(row["wall_s"] for row in record["rows"]), 1)
    path.write_text(json.dumps(record, indent=1, ensure_ascii=False) + "\n")
    print(f"recorded in {path}")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--experiments", default=",".join(DEFAULT))
    ap.add_argument("--workers", type=int, default=os.cpu_count())
    ap.add_argument("--gains-share", type=float, default=0.10)
    ap.add_argument("--share", default="", help="NAME=SHARE,...: project these experiments from a sample too")
    ap.add_argument("--profile", default="paper", choices=("paper", "original"))
    ap.add_argument("--ledger", type=Path, default=Path("study_time.sqlite"))
    ap.add_argument("--record", type=Path, nargs="?", const=RECORD, default=None,
                    help=f"write the figures as JSON (default path {RECORD})")
    ap.add_argument("--timestamps", action="store_true", help="report the time from the ledger's timestamps; run nothing")
    ap.add_argument("--pause", type=float, default=120.0, help="with --timestamps: longer gaps (s) are pauses")
    args = ap.parse_args(argv)

    from swarmforage.executors import make_executor
    from swarmforage.experiments.base import GridOptions
    from swarmforage.experiments.registry import get
    from swarmforage.experiments.sweep import run_sweep
    from swarmforage.store import open_store

    print(f"full-size study on {os.cpu_count()} cores, {args.workers} workers, profile {args.profile}; "
          f"ledger {args.ledger}")
    print(f"{'experiment':<18}{'runs':>9}{'wall time':>14}{'runs/s':>9}  note")
    if args.timestamps:
        rows = _from_timestamps(args)
        if args.record is not None:
            _record(args.record, rows, args)
        return
    shares = {"gains": args.gains_share}
    for item in filter(None, (x.strip() for x in args.share.split(","))):
        key, _, value = item.partition("=")
        shares[key.strip()] = float(value)
    total = 0.0
    rows = []
    for name in [n.strip() for n in args.experiments.split(",") if n.strip()]:
        experiment = get(name)
        options = GridOptions(profile=args.profile)
        note = ""
        share = shares.get(name, 1.0)
        if share < 1.0:
            experiment = _Sample(experiment, share)
        with open_store(args.ledger) as st:
            t0 = time.monotonic()
            report = run_sweep(experiment, st, make_executor("local", args.workers), options)
            took = time.monotonic() - t0
        if report.interrupted:
            sys.exit(130)
        runs = report.added
        rate = runs / took if took > 0 else float("nan")
        if share < 1.0:
            full = len(get(name).specs(options))
            note = f"sample of {report.total} runs ({share:.0%}); projected for all {full}"
            took, runs = took / share, full
        total += took
        rows.append({"experiment": name, "runs": runs, "wall_s": round(took, 1), "runs_per_s": round(rate, 3),
                     "note": note})
        print(f"{name:<18}{runs:>9}{took / 60:>10.1f} min{rate:>9.2f}  {note}", flush=True)
    print(f"{'total':<18}{'':>9}{total / 60:>10.1f} min ({total / 3600:.2f} h)")
    if args.record is not None:
        _record(args.record, rows, args)


if __name__ == "__main__":
    main()
