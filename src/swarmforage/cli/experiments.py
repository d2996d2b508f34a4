"""Commands ``experiment``, ``table``, ``plot``, ``export``, ``reproduce`` and ``demo``: parse, call the API, print.

Progress goes to stderr (runs done/total, runs per second, ETA); tables to stdout.
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import sys
from pathlib import Path
from typing import Callable, Iterator

from ..config import ConfigError
from ..progress import SweepBar

__all__ = ["register"]

DEFAULT_STORE = "results.sqlite"
DEMO_WORLDS = ("One50m", "Uniform50m")
DEMO_ALGORITHMS = ("rw", "n0q1", "n100q40")
DEMO_REPS = 5


# --------------------------------------------------------------------------- options
def _grid_options(p: argparse.ArgumentParser, selection: bool = False) -> None:
    what = "select the stored runs of this grid: " if selection else ""
    p.add_argument("--reps", type=int, default=None, help=f"{what}repetitions per grid point (default 30)")
    p.add_argument("--worlds", default=None, metavar="W1,W2", help=f"{what}comma-separated worlds (default: the experiment's)")
    p.add_argument("--algorithms", default=None, metavar="A1,A2",
                   help=f"{what}comma-separated algorithm labels: rw, n0q1, n100q40, alns, nXqY (default: the experiment's)")
    p.add_argument("--quick", action="store_true", help=f"{what}the quick variant (fewer reps, coarser grid, shorter time limit)")
    p.add_argument("--max-time", type=float, default=None, metavar="S", help=f"{what}simulated seconds before a run is censored")
    # default None, read as paper: so that table/plot can tell "--profile paper" (select the paper
    # runs of a ledger that holds both profiles) from no selection at all
    p.add_argument("--profile", default=None, choices=("paper", "original"),
                   help=f"{what}the switches runs start from: paper (the study's text, default) or original (its code)")


def _executor_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--executor", default="local", choices=("local", "dask"), help="local processes (default) or Dask")
    p.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT", help="Dask scheduler address (default: a local cluster)")
    p.add_argument("--workers", type=int, default=None, help="worker processes (default: one per core)")
    p.add_argument("--worker-timeout", type=float, default=None, metavar="S",
                   help="dask: stop (keeping the stored runs) after S seconds with no worker connected (default 300)")


def _split(text: str | None) -> tuple[str, ...] | None:
    if text is None:
        return None
    return tuple(s.strip() for s in text.split(",") if s.strip())


def _options(args: argparse.Namespace):
    from ..experiments.base import GridOptions
    from ..experiments.registry import names

    if args.profile not in (None, "paper") and getattr(args, "name", None) not in names():
        raise ConfigError("--profile", args.profile, "applies to the study's experiments; a user experiment sets "
                                                     "profile in its TOML's [base]")

    return GridOptions(reps=args.reps, worlds=_split(args.worlds), algorithms=_split(args.algorithms),
                       quick=args.quick, max_time=args.max_time, profile=args.profile or "paper")


def _selection(args: argparse.Namespace):
    """Grid options for table/plot, or ``None`` (all stored runs) when none was given."""
    given = (any(getattr(args, k) is not None for k in ("reps", "worlds", "algorithms", "max_time")) or args.quick
             or args.profile is not None)
    return _options(args) if given else None


def _executor_factory(args: argparse.Namespace):
    from ..executors import make_executor

    make_executor(args.executor, args.workers, args.scheduler, args.worker_timeout)  # validate now, before any run
    return lambda: make_executor(args.executor, args.workers, args.scheduler, args.worker_timeout)


# --------------------------------------------------------------------------- before a sweep
def prepare_sweep(experiment, store, options, local: bool = True, stream=None) -> None:
    """What the coordinator does before a sweep of simulations, so that its workers only simulate.

    ``local``: the workers are processes of this machine (``--executor local``), sharing its
    plan cache and numba cache.

    1. Plans, here and with a progress bar, the ALNS routes that the pending ``alns`` runs
       need and the plan cache lacks. Workers would each plan them unseen (and those that
       need the same plan would wait for it); planned here, they read the cache. A plan is
       made once and kept on disk (``$SWARMFORAGE_CACHE``), so this costs time only on a
       sweep's first start. With Dask (not ``local``) the workers may be other machines that
       do not share that folder, and the scheduler is only reached once the sweep starts (a
       wrong address must fail at once, not after the plans): the workers plan, and this
       says so in one line.
    2. Says :data:`~swarmforage.progress.COMPILING` when some pending run's kernel has not
       been compiled on this machine yet (``local`` only: the workers compile it while they
       start).
    """
    import json

    from ..config import SimConfig
    from ..experiments.runners import run_simulation
    from ..planning import plan_key
    from ..planning.cache import default_cache
    from ..planning.for_config import problem_from_config
    from ..progress import compiling_note
    from .plan import PlanProgress
    from .run import kernel_needs_compiling

    if experiment.run is not run_simulation:
        return
    finished = store.keys(experiment.namespace)
    configs: dict[str, SimConfig] = {}
    for spec in experiment.specs(options):
        if spec.run_key not in finished and spec.config_key not in configs:
            configs[spec.config_key] = SimConfig.from_dict(json.loads(spec.config_json))
    cache = default_cache()
    plans: dict[str, tuple] = {}  # plan_key -> (problem, iterations, seed)
    for config in configs.values():
        c = config.controller
        if c.kind == "alns":
            task = (problem_from_config(config), c.plan_iterations, c.plan_seed)
            key = plan_key(*task)
            if key not in plans and not cache.has(*task):
                plans[key] = task
    if plans and not local:
        print(f"{experiment.name}: {len(plans)} ALNS route plans are not cached; the workers make them before "
              "their alns runs (no progress shown meanwhile)", file=stream or sys.stderr, flush=True)
        return
    for i, (problem, iterations, seed) in enumerate(plans.values(), 1):
        printer = PlanProgress(f"{experiment.name}: plan routes {i}/{len(plans)}", stream)
        try:
            cache.get(problem, iterations, seed, progress=printer)
        finally:
            printer.finish()
    engines = {(c.controller.kind, c.comm.noise_form): c for c in configs.values()}
    if local and any(kernel_needs_compiling(c) for c in engines.values()):
        compiling_note(stream)


def _sweep_with_bar(experiment, store, options, factory, args: argparse.Namespace):
    """Plan what the sweep needs (:func:`prepare_sweep`), then run it on ``factory()`` with a
    progress bar; returns the :class:`~swarmforage.experiments.sweep.SweepReport`."""
    from ..experiments.sweep import run_sweep

    prepare_sweep(experiment, store, options, local=args.executor == "local")
    printer = SweepBar()
    try:
        return run_sweep(experiment, store, factory(), options, progress=printer)
    finally:
        printer.close()


def _finish(report) -> int:
    for msg in report.errors:
        print(f"swarmforage experiment: run failed: {msg}", file=sys.stderr)
    if report.interrupted:
        print(f"swarmforage experiment: interrupted; {report.reused + report.added} of {report.total} runs are stored, "
              f"{report.total - report.reused - report.added} runs remain; rerun the same command to continue",
              file=sys.stderr)
        return 130
    if report.failed:
        print(f"swarmforage experiment: {report.failed} runs failed (not stored; a rerun retries them)", file=sys.stderr)
        return 1
    return 0


# --------------------------------------------------------------------------- handlers
def _cmd_experiment(args: argparse.Namespace) -> int:
    from ..experiments.user import resolve_experiment
    from ..store import open_store

    experiment = _user_with(args, "collect") or resolve_experiment(args.name)
    options = _options(args)
    experiment.resolve(options)  # reject bad options before opening anything
    factory = _executor_factory(args)
    with open_store(args.store) as store:
        report = _sweep_with_bar(experiment, store, options, factory, args)
    return _finish(report)


def _table_of(args: argparse.Namespace):
    from ..experiments.user import resolve_experiment
    from ..experiments.tables import select_runs
    from ..store import open_store

    experiment = _user_with(args, "metric") or resolve_experiment(args.name)
    selection = _selection(args)
    with open_store(args.store, readonly=True) as store:
        runs = select_runs(experiment, store, selection)
    if not runs:
        raise ConfigError("--store", args.store, f"holds no runs of {experiment.name} for these options "
                                                 f"(run: swarmforage experiment {args.name} --store {args.store})")
    return experiment, experiment.table(runs)


def _cmd_table(args: argparse.Namespace) -> int:
    _, tab = _table_of(args)
    sys.stdout.write(tab.to_json() + "\n" if args.json else tab.to_text())
    return 0


def _cmd_plot(args: argparse.Namespace) -> int:
    from ..experiments.figures import FIGURE_FORMATS, save_figure

    if Path(args.out).suffix.lower() not in FIGURE_FORMATS:
        raise ConfigError("--out", args.out, "must end in " + ", ".join(FIGURE_FORMATS))
    experiment, tab = _table_of(args)
    path = save_figure(experiment.plot(tab), args.out)
    print(f"wrote {path}", file=sys.stderr)
    return 0


def _user_with(args: argparse.Namespace, option: str):
    """A user experiment with ``--collect`` / ``--metric`` applied, or ``None`` when the option is not given."""
    value = getattr(args, option, None)
    if value is None:
        return None
    if not args.name.endswith(".toml"):
        raise ConfigError(f"--{option}", value, "applies to user experiments (a .toml file) only")
    from ..experiments.user import load_user_experiment

    return load_user_experiment(args.name, **{option: value})


def _cmd_export(args: argparse.Namespace) -> int:
    from ..atomic import atomic_path
    from ..store import export_collected, export_runs, open_store
    from .common import refuse_overwriting_inputs

    refuse_overwriting_inputs({"--out": args.out}, {"--store": args.store})
    if Path(args.out).is_dir():
        raise ConfigError("--out", args.out, "is a folder; must be a file path (e.g. runs.csv)")
    export = export_collected if args.what == "collected" else export_runs
    with open_store(args.store, readonly=True) as store:
        _check_export_selection(store, args)  # an empty selection is an error, not an empty file
        with atomic_path(args.out) as tmp:  # old --out kept on failure
            n = export(store, tmp, args.format, args.experiment)
    print(f"wrote {n} {'per-step rows' if args.what == 'collected' else 'runs'} to {args.out}", file=sys.stderr)
    return 0


def _check_export_selection(store, args: argparse.Namespace) -> None:
    """Refuse (exit 2, nothing written) an ``--experiment`` the ledger lacks, and a selection of no rows."""
    names = store.experiments()
    if args.experiment is not None and args.experiment not in names:
        raise ConfigError("--experiment", args.experiment, f"is not in {args.store} (its experiments: "
                                                           f"{', '.join(names) or 'none'})")
    if args.what == "collected":
        keys = store.keys(args.experiment) if args.experiment is not None else None
        if not store.has_collected(keys):
            where = f"experiment {args.experiment!r} of {args.store}" if args.experiment else str(args.store)
            raise ConfigError("--what", "collected", f"{where} holds no per-step data (collect it with "
                                                     "swarmforage experiment FILE.toml --collect STEPS)")
    elif store.count(args.experiment) == 0:
        raise ConfigError("--store", args.store, "holds no runs to export")


@contextlib.contextmanager
def _runs_bar(what: str, per_part: bool = False) -> Iterator[Callable[[int, int], None]]:
    """A ``progress(done, total)`` callback drawing a bar of runs named ``what``, closed on the way out
    (``per_part``: a new bar for each part whose ``done`` starts again at 0, e.g. each digest restored)."""
    from ..progress import advance, bar

    shown = None

    def progress(done: int, total: int) -> None:
        nonlocal shown
        if shown is None:
            shown = bar(total, what, unit="runs")
        advance(shown, done)
        if per_part and done == total:
            shown.close()
            shown = None

    try:
        yield progress
    finally:
        if shown is not None:
            shown.close()


def _cmd_ledger_check(args: argparse.Namespace) -> int:
    from ..store import check_ledger

    report = check_ledger(args.ledger)
    if report.ok:
        print(f"{args.ledger}: intact (schema {report.version}): {report.readable} runs of "
              f"{len(report.experiments)} experiment(s), every row reads and every result decodes")
        return 0
    for line in report.problems[:20]:
        print(f"{args.ledger}: {line}")
    if len(report.problems) > 20:
        print(f"{args.ledger}: ... {len(report.problems) - 20} more problems")
    total = report.runs if report.runs is not None else "an unknown number of"
    raise ConfigError("LEDGER", args.ledger, f"is damaged ({len(report.problems)} problem(s), listed above); "
                                             f"{report.readable} of {total} runs read intact (copy them with "
                                             f"swarmforage ledger recover {args.ledger} NEW.sqlite)")


def _cmd_ledger_recover(args: argparse.Namespace) -> int:
    from ..store import check_ledger, recover_ledger

    with _runs_bar("ledger recover") as progress:
        copied, report = recover_ledger(args.old, args.new, progress=progress)
    after = check_ledger(args.new)
    if not after.ok:  # pragma: no cover - a copy of intact runs is intact
        raise ConfigError("NEW", args.new, f"did not check intact after the copy: {after.problems[0]}")
    total = report.runs if report.runs is not None else "an unknown number of"
    lost = "" if report.ok else f"; {len(report.problems)} problem(s) found in {args.old} (swarmforage ledger check)"
    print(f"recovered {copied} of {total} runs from {args.old} into {args.new} (checked intact){lost}", file=sys.stderr)
    return 0


def _cmd_ledger_convert(args: argparse.Namespace) -> int:
    from ..store import convert_ledger

    with _runs_bar("ledger convert") as progress:
        n = convert_ledger(args.old, args.new, progress=progress)
    old, new = Path(args.old).stat().st_size, Path(args.new).stat().st_size
    print(f"converted {n} runs: {args.old} ({old / 1e6:.1f} MB) -> {args.new} ({new / 1e6:.1f} MB), every row "
          "checked identical", file=sys.stderr)
    return 0


def _cmd_ledger_digest(args: argparse.Namespace) -> int:
    from ..experiments.digests import write_digest
    from ..store import open_store
    from .common import refuse_overwriting_inputs

    refuse_overwriting_inputs({"--out": args.out}, {"LEDGER": args.ledger,
                                                    **{f"--after {a}": a for a in args.after}})
    options = _options(argparse.Namespace(**{**vars(args), "name": args.experiment}))
    with open_store(args.ledger, readonly=True) as store:
        n = write_digest(store, args.experiment, args.out, options, after=args.after)
    size = Path(args.out).stat().st_size
    print(f"wrote the digest of {n} runs of {args.experiment} to {args.out} ({size / 1e3:.0f} kB, "
          f"{size / n:.1f} bytes a run)", file=sys.stderr)
    return 0


def _cmd_ledger_restore(args: argparse.Namespace) -> int:
    from ..experiments.digests import restore_digests
    from ..store import open_store

    with _runs_bar("ledger restore", per_part=True) as progress, open_store(args.into) as store:
        report = restore_digests(args.digests, store, progress=progress)
    print(f"restored {report.added} runs into {args.into} from {len(args.digests)} digest(s); "
          f"{report.present} were there already (and agree)", file=sys.stderr)
    return 0


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from ..experiments.registry import names
    from ..experiments.reproduce import reproduce

    chosen = _split(args.experiments) or None
    if chosen:
        for n in chosen:
            if n not in names():
                raise ConfigError("--experiments", n, "must be among " + ", ".join(names()))
    printer = SweepBar()
    try:
        path = reproduce(args.out, _executor_factory(args), quick=args.quick, store=args.store, experiments=chosen,
                         progress=printer, reps=args.reps, max_time=args.max_time,
                         profiles=_split(args.profiles) or (),
                         prepare=functools.partial(prepare_sweep, local=args.executor == "local"),
                         stored_only=args.stored_only)
    finally:
        printer.close()
    print(f"wrote {path}", file=sys.stderr)
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from ..experiments.base import GridOptions
    from ..experiments.figures import save_figure
    from ..experiments.registry import get
    from ..experiments.tables import select_runs
    from ..store import open_store

    from .common import require_folder

    out = require_folder("--out", args.out)
    out.mkdir(parents=True, exist_ok=True)
    experiment = get("foraging")
    options = GridOptions(reps=DEMO_REPS, worlds=DEMO_WORLDS, algorithms=DEMO_ALGORITHMS)
    store_path = out / "demo.sqlite"
    print(f"demo: foraging experiment, {', '.join(DEMO_ALGORITHMS)} on {', '.join(DEMO_WORLDS)}, "
          f"{DEMO_REPS} repetitions; ledger {store_path}", file=sys.stderr)
    factory = _executor_factory(args)
    with open_store(store_path) as store:
        code = _finish(_sweep_with_bar(experiment, store, options, factory, args))
        if code:
            return code
        tab = experiment.table(select_runs(experiment, store, options))
    sys.stdout.write(tab.to_text())
    fig = save_figure(experiment.plot(tab), out / "demo_foraging.png")
    print(f"wrote {fig}", file=sys.stderr)
    return 0


# --------------------------------------------------------------------------- registration
def register(subparsers) -> None:
    """Add this module's commands to the ``swarmforage`` parser."""
    p = subparsers.add_parser("experiment", help="run (or continue) an experiment of the study or a user TOML sweep",
                              description="Run every run of the experiment that the store does not hold yet. "
                                          "Ctrl-C stops cleanly; rerunning the command continues.")
    p.add_argument("name", metavar="NAME", help="gains, queue, foraging, robustness, scalability, vision-foraging, "
                                                "vision-1d, or a user experiment .toml file")
    _grid_options(p)
    p.add_argument("--store", default=DEFAULT_STORE, help=f"results ledger (SQLite; default {DEFAULT_STORE})")
    _executor_options(p)
    p.add_argument("--collect", type=int, default=None, metavar="STEPS",
                   help="user experiments: store per-step data of each run every STEPS steps (docs/data.md)")
    p.set_defaults(handler=_cmd_experiment)

    p = subparsers.add_parser("table", help="print an experiment's table from a store")
    p.add_argument("name", metavar="NAME")
    p.add_argument("--store", default=DEFAULT_STORE)
    p.add_argument("--json", action="store_true", help="JSON instead of text (all parts, all rows)")
    _grid_options(p, selection=True)
    p.add_argument("--metric", default=None, metavar="NAME",
                   help="user experiments: show this stored custom metric instead of t_90 (one of its metrics)")
    p.set_defaults(handler=_cmd_table)

    p = subparsers.add_parser("plot", help="draw an experiment's figure from a store")
    p.add_argument("name", metavar="NAME")
    p.add_argument("--store", default=DEFAULT_STORE)
    p.add_argument("--out", required=True, help="figure file: .png, .pdf or .svg")
    _grid_options(p, selection=True)
    p.add_argument("--metric", default=None, metavar="NAME",
                   help="user experiments: show this stored custom metric instead of t_90 (one of its metrics)")
    p.set_defaults(handler=_cmd_plot)

    p = subparsers.add_parser("export", help="export a store's runs to Parquet or CSV")
    p.add_argument("--store", default=DEFAULT_STORE)
    p.add_argument("--format", default="parquet", choices=("parquet", "csv"))
    p.add_argument("--out", required=True)
    p.add_argument("--experiment", default=None, help="only this experiment's runs (its store namespace)")
    p.add_argument("--what", default="runs", choices=("runs", "collected"),
                   help="runs (one row each, default) or the per-step data collected with --collect")
    p.set_defaults(handler=_cmd_export)

    p = subparsers.add_parser("ledger", help="ledger maintenance: convert, check, recover, digest, restore")
    sub = p.add_subparsers(dest="ledger_command", metavar="ACTION")
    sub.required = True
    c = sub.add_parser("convert", help="copy a ledger (schema 1 or 2) into a new schema-2 file, checking every row",
                       description="Copies every run of OLD into the new file NEW (which must not exist) in the "
                                   "current compact schema, then checks every row reads back identical.")
    c.add_argument("old", metavar="OLD")
    c.add_argument("new", metavar="NEW")
    c.set_defaults(handler=_cmd_ledger_convert)
    c = sub.add_parser("check", help="check a ledger fully: SQLite's integrity check, the schema, every run's result",
                       description="Reads LEDGER (never writes): SQLite's PRAGMA integrity_check, the schema's "
                                   "invariants, and that every run's row reads and its result decodes. Exit 0 when "
                                   "intact; else the problems, and exit 2.")
    c.add_argument("ledger", metavar="LEDGER")
    c.set_defaults(handler=_cmd_ledger_check)
    c = sub.add_parser("recover", help="copy every intact run of a damaged ledger into a new ledger",
                       description="Copies every run of OLD whose row reads and whose result decodes (with its "
                                   "per-step data and metrics) into the new file NEW (which must not exist), then "
                                   "checks NEW.")
    c.add_argument("old", metavar="OLD")
    c.add_argument("new", metavar="NEW")
    c.set_defaults(handler=_cmd_ledger_recover)
    c = sub.add_parser("digest", help="write the times of an experiment's stored runs to a small file (docs/reproduction.md)",
                       description="Writes, of every run of LEDGER in the grid of --experiment and the grid options, "
                                   "what its table reads (t_90, t_end, censored, with labels, repetition, version and "
                                   "finishing time) as gzip'd CSV, a few bytes a run: a long study's progress to "
                                   "commit, restored on another machine with 'swarmforage ledger restore'.")
    c.add_argument("ledger", metavar="LEDGER")
    c.add_argument("--experiment", required=True, metavar="NAME",
                   help="gains, queue, foraging, robustness or vision-foraging (experiments whose tables read only times)")
    c.add_argument("--out", required=True, metavar="FILE.csv.gz")
    c.add_argument("--after", nargs="+", default=[], metavar="DIGEST",
                   help="earlier digests of the same experiment and options: their runs are left out")
    _grid_options(c, selection=True)
    c.set_defaults(handler=_cmd_ledger_digest)
    c = sub.add_parser("restore", help="add the runs of run digests to a ledger, checked against the current grid",
                       description="Adds each run of the DIGEST files that --into lacks, rebuilding its configuration, "
                                   "seed and run key from the current grid; a row made with another configuration, or "
                                   "one that disagrees with a run the ledger holds, stops the restore of that digest "
                                   "before anything of it is written.")
    c.add_argument("digests", nargs="+", metavar="DIGEST")
    c.add_argument("--into", required=True, metavar="LEDGER", help="ledger to add the runs to (created if missing)")
    c.set_defaults(handler=_cmd_ledger_restore)

    p = subparsers.add_parser("reproduce", help="run every experiment, write figures, tables and a report")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--quick", action="store_true", help="the quick variant of every experiment (< 20 min on 2 cores)")
    p.add_argument("--reps", type=int, default=None, help="repetitions per grid point (default: each experiment's)")
    p.add_argument("--max-time", type=float, default=None, metavar="S",
                   help="simulated seconds per run for every experiment (default: each experiment's)")
    p.add_argument("--store", default=None, help="ledger (default OUT/results.sqlite)")
    p.add_argument("--experiments", default=None, metavar="E1,E2", help="only these experiments")
    p.add_argument("--profiles", default="paper", metavar="P1,P2",
                   help="profiles to run and report side by side: paper, original or paper,original (default paper)")
    p.add_argument("--stored-only", action="store_true",
                   help="run nothing: report the experiments whose runs are all in --store and list the others with "
                        "how many of their runs are stored (reads the ledger while a study still writes to it)")
    _executor_options(p)
    p.set_defaults(handler=_cmd_reproduce)

    p = subparsers.add_parser("demo", help="the foraging experiment for RW, N0-Q1, N100-Q40 on One50m and "
                                           "Uniform50m, 5 repetitions, then its table and figure")
    p.add_argument("--out", default="out/demo", help="folder for the ledger and the figure (default out/demo)")
    _executor_options(p)
    p.set_defaults(handler=_cmd_demo)
