"""Command ``tune``: race a controller's fields on instances within a budget of runs, then validate.

::

    swarmforage tune SPEC.toml [--budget RUNS] [--store LEDGER] [--workers N] [--executor dask]
                     [--method race|tpe] [--seed S] [--validate REPS] [--figures DIR] [--json]

The spec file's format is in docs/design.md (:mod:`swarmforage.design.spec`). Progress (runs
spent / budget, candidates alive, best score) goes to stderr; the result to stdout: a summary
and the validation table, or with ``--json`` one object
``{"best": {...}, "runs": N, "score": x, "elites": [...], ...}``. Rerunning with the same
``--store`` continues an interrupted tune and reruns nothing stored.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from ..config import ConfigError

__all__ = ["register"]


def register(subparsers) -> None:
    p = subparsers.add_parser("tune", help="tune a controller's fields by iterated racing over instances (docs/design.md)",
                              description="Tune the fields of a spec's [space] on its [instances] within --budget runs "
                                          "(reference runs included), then validate the elites on fresh seeds.")
    p.add_argument("spec", metavar="SPEC.toml", help="the tuning spec ([tune], [base], [space], [instances])")
    p.add_argument("--budget", type=int, default=None, metavar="RUNS", help="runs the search may spend (overrides tune.budget)")
    p.add_argument("--store", default=None, metavar="LEDGER",
                   help="results ledger (default: tune.store of the spec, else a temporary one); rerun to continue")
    p.add_argument("--method", default=None, choices=("race", "tpe"), help="iterated racing (default) or Optuna TPE + pruning")
    p.add_argument("--seed", type=int, default=None, help="seed of the search (overrides tune.seed)")
    p.add_argument("--validate", type=int, default=None, metavar="REPS",
                   help="fresh repetitions per instance for the validation (overrides tune.validate; 0: none)")
    p.add_argument("--executor", default="local", choices=("local", "dask"), help="local processes (default) or Dask")
    p.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT", help="Dask scheduler address (default: a local cluster)")
    p.add_argument("--workers", type=int, default=None, help="worker processes (default: one per core)")
    p.add_argument("--figures", default=None, metavar="DIR",
                   help="write tune-alive.png (candidates alive vs runs) and tune-elites.png (validation) here")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a summary")
    p.set_defaults(handler=_tune)


def _clean(x):
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_clean(v) for v in x]
    return x


def _tune(args: argparse.Namespace) -> int:
    from ..design.spec import load_tune_spec
    from ..design.tuner import tune

    figures = None
    if args.figures is not None:
        from .common import require_writable_folder

        figures = require_writable_folder("--figures", args.figures)
        figures.mkdir(parents=True, exist_ok=True)
    kwargs = load_tune_spec(args.spec)
    for flag, key in (("budget", "budget"), ("seed", "seed"), ("validate", "validate"), ("method", "method")):
        if getattr(args, flag) is not None:
            kwargs[key] = getattr(args, flag)
    if args.store is not None:
        kwargs["store"] = args.store
    if "budget" not in kwargs:
        raise ConfigError("--budget", None, "give the runs the search may spend (--budget RUNS or tune.budget)")
    if isinstance(kwargs["budget"], bool) or kwargs["budget"] < 1:
        raise ConfigError("--budget", kwargs["budget"], "must be an integer >= 1")
    result = tune(**kwargs, workers=args.workers, executor=args.executor, scheduler=args.scheduler)
    if figures is not None:
        from ..design.figures import plot_alive, plot_elites, save_figure

        save_figure(plot_alive(result.trace), Path(figures) / "tune-alive.png")
        if len(result.validation):
            save_figure(plot_elites(result.validation), Path(figures) / "tune-elites.png")
    if args.json:
        print(json.dumps(_clean(result.to_json_dict())))
        return 0
    out = sys.stdout
    print(f"best: {', '.join(f'{k} = {v}' for k, v in result.best.items())}", file=out)
    print(f"score: {result.score:.4f}   runs: {result.runs} of {kwargs['budget']}"
          f" (+ {result.validation_runs} validation runs)   method: {result.method}", file=out)
    if len(result.validation):
        table = result.validation[["name", "instance", "score", "ci_low", "ci_high", "reps", "censored"]]
        print(table.to_string(index=False, float_format=lambda v: f"{v:.4f}"), file=out)
    return 0
