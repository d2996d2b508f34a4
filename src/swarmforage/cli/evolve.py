"""``swarmforage evolve``: evolve the ``mlp`` controller's network (docs/design.md, "Neuroevolution").

::

    swarmforage evolve SPEC.toml [--generations G] [--popsize P] [--method cma|openai-es] [--seed S]
                                 [--store LEDGER] [--workers N] [--executor local|dask] [--out DIR]
                                 [--json] [--quiet]

The spec file (:func:`swarmforage.design.evolve.load_evolve_spec`) gives the base configuration,
the instances and the strategy's settings; the flags override them. Progress goes to stderr;
``DIR`` (default ``SPEC-evolve/`` beside the spec) gets ``best.toml`` (replay it with
``swarmforage run --config DIR/best.toml``), ``fitness.png`` and the CSV tables. ``--json`` prints
``{"score", "runs", "method", "generations", "wall_s", "best_toml", "replay", "validation"}``.
An interrupted evolution resumes from the same ``--store``.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from .common import require_writable_folder


def register(subparsers) -> None:
    """Add the ``evolve`` command."""
    p = subparsers.add_parser(
        "evolve", help="evolve the mlp controller's network (CMA-ES or OpenAI-ES) on instances, through the ledger",
        description="Neuroevolution of the built-in mlp controller: an evolution strategy over its weights, each "
                    "generation evaluated on the spec's instances (runs stored in the ledger, resumable), then "
                    "the result validated on fresh seeds and saved as a config that `swarmforage run --config` replays.")
    p.add_argument("spec", metavar="SPEC.toml", help="the evolution spec: [evolve], [instances], [base]")
    p.add_argument("--generations", type=int, default=None, help="generations (default: the spec's, else 20)")
    p.add_argument("--popsize", type=int, default=None, help="vectors per generation (default: the spec's or the strategy's)")
    p.add_argument("--method", choices=("cma", "openai-es"), default=None, help="strategy (default: the spec's, else cma)")
    p.add_argument("--seed", type=int, default=None, help="the strategy's seed (default: the spec's, else 0)")
    p.add_argument("--store", default=None, metavar="LEDGER", help="ledger of the runs (resumable; default: the spec's store, else a temporary one)")
    p.add_argument("--workers", type=int, default=None, help="worker processes (default: all cores)")
    p.add_argument("--executor", choices=("local", "dask"), default="local", help="where the runs go (default local)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS", help="Dask scheduler address (with --executor dask)")
    p.add_argument("--out", default=None, metavar="DIR", help="folder for best.toml, fitness.png and the tables")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a summary")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.set_defaults(handler=_evolve)


def _finite(x):
    return x if isinstance(x, float) and math.isfinite(x) else (None if isinstance(x, float) else x)


def _evolve(args: argparse.Namespace) -> int:
    from ..design.evolve import evolve, load_evolve_spec

    spec = load_evolve_spec(args.spec)
    for name in ("generations", "popsize", "method", "seed", "store"):
        if getattr(args, name) is not None:
            spec[name] = getattr(args, name)
    out = Path(args.out) if args.out else Path(args.spec).with_name(Path(args.spec).stem + "-evolve")
    require_writable_folder("--out", out)
    out.mkdir(parents=True, exist_ok=True)
    result = evolve(workers=args.workers, executor=args.executor, scheduler=args.scheduler,
                    progress=not (args.quiet or args.json), **spec)
    paths = result.save(out)
    replay = result.replay_command(str(paths["best.toml"])) if len(result.validation_runs) else None
    if args.json:
        rows = [{k: _finite(v) for k, v in r.items()} for r in result.validation.to_dict("records")]
        print(json.dumps({"score": _finite(result.score), "runs": result.runs, "method": result.method,
                          "generations": len(result.generations), "wall_s": round(result.wall_s, 3),
                          "best_toml": str(paths["best.toml"]), "replay": replay, "validation": rows}))
        return 0
    print(f"evolve {result.method}: {len(result.generations)} generations, {result.runs} runs, "
          f"{result.wall_s:.1f} s wall")
    if len(result.validation):
        print(result.validation.to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    print(f"best network: {paths['best.toml']}  (figure: {paths['fitness.png']})")
    if replay:
        print(f"replay: {replay}")
    return 0
