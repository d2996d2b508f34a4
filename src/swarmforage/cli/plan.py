"""``swarmforage plan``: plan routes by ALNS, or evaluate a route file (SPEC §7).

::

    swarmforage plan --world One50m --robots 36 --targets 180 [--iterations N] [--seed S]
                     [--speed V] [--layout CSV] [--starts CSV] [--out routes.csv] [--json]
    swarmforage plan --evaluate FILE.xy|FILE.csv --world One50m [--speed 0.605] --targets 180 --json

Progress (iterations done/total, best makespan, rate, ETA) goes to stderr
(:class:`PlanProgress`); ``--json`` prints one JSON object on stdout with ``makespan_s``,
``total_distance_m``, ``lower_bound_s`` and ``routes`` (per robot, target indices with
``-1`` for each return to the nest).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ..config import ConfigError, ControllerConfig, RouteConfig, RunLimits, SimConfig, SwarmConfig
from . import UsageError
from .common import add_world_options, refuse_overwriting_inputs, world_from_args


def register(subparsers) -> None:
    """Add the ``plan`` command."""
    p = subparsers.add_parser(
        "plan", help="plan routes with ALNS (the centralised baseline), or evaluate a route file",
        description="Plan routes for n robots to collect k targets (capacity per trip, straight lines at --speed, "
                    "--service s per pick, every trip ends at the nest), minimising the time of the k-th pickup. "
                    "With --evaluate, score an existing plan (.xy from the study, or our .csv) by the same rule.")
    add_world_options(p)
    p.add_argument("--robots", type=int, default=None, help="robots (default 36; with --evaluate, the file's count)")
    p.add_argument("--targets", type=int, default=None, metavar="K",
                   help="targets to collect (default ceil(0.9 x T), 180 of 200)")
    p.add_argument("--iterations", type=int, default=RouteConfig.plan_iterations,
                   help=f"ALNS iterations (default {RouteConfig.plan_iterations})")
    p.add_argument("--seed", type=int, default=0, help="planner seed (default 0)")
    p.add_argument("--speed", type=float, default=SwarmConfig.speed, help=f"m/s (default {SwarmConfig.speed})")
    p.add_argument("--capacity", type=int, default=SwarmConfig.capacity, help=f"targets per trip (default {SwarmConfig.capacity})")
    p.add_argument("--service", type=float, default=RouteConfig.pick_time,
                   help=f"stop after each pick, s (default {RouteConfig.pick_time:g})")
    p.add_argument("--evaluate", default=None, metavar="FILE", help="evaluate this route file (.xy or .csv) instead of planning")
    p.add_argument("--out", default=None, metavar="CSV", help="write the routes as CSV (robot,order,kind,target,x,y)")
    p.add_argument("--no-cache", action="store_true", help="plan afresh, not from/to the plan cache ($SWARMFORAGE_CACHE)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a summary")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.set_defaults(handler=_plan)


def _config(args: argparse.Namespace, n_robots: int) -> SimConfig:
    world = world_from_args(args)
    if world.starts is not None and len(world.starts) != n_robots:
        raise UsageError(f"--robots {n_robots}: --starts holds {len(world.starts)} poses")
    return SimConfig(world=world,
                     swarm=SwarmConfig(n_robots=n_robots, speed=args.speed, capacity=args.capacity),
                     controller=ControllerConfig(kind="alns", plan_targets=args.targets, plan_iterations=args.iterations,
                                                 plan_seed=args.seed, pick_time=args.service),
                     run=RunLimits())


def _problem(args: argparse.Namespace, n_robots: int):
    from ..planning import problem_from_config
    from ..worlds import resolve_targets

    config = _config(args, n_robots)
    n_targets = len(resolve_targets(config.world))
    if args.targets is not None and not 1 <= args.targets <= n_targets:
        raise ConfigError("--targets", args.targets, f"must be in [1, {n_targets}] (the world's targets)")
    return problem_from_config(config)


def _plan(args: argparse.Namespace) -> int:
    from ..planning import write_routes_csv

    refuse_overwriting_inputs({"--out": args.out}, {"--layout": args.layout, "--starts": args.starts,
                                                     "--evaluate": args.evaluate})
    if args.out:  # a folder (or a missing one) is a bad argument, refused before the search: exit 2
        from ..recording import check_writable

        check_writable(Path(args.out), "--out")
    problem, out = _evaluate(args) if args.evaluate else _search(args)
    out.update({"world": args.world, "n_robots": problem.n_robots, "k": problem.k, "capacity": problem.capacity,
                "speed": problem.speed, "service": problem.service})
    if args.out:
        write_routes_csv(args.out, out["routes"], problem.targets, problem.starts)
    if args.json:
        print(json.dumps(out))
    else:
        _summary(out, args)
    return 0


def _search(args: argparse.Namespace):
    from ..planning import PlanCache, cache_dir, plan
    from .common import require_writable_folder

    problem = _problem(args, 36 if args.robots is None else args.robots)
    if not args.no_cache:  # before planning: a plan that cannot be cached is not lost after minutes of search
        require_writable_folder("plan cache ($SWARMFORAGE_CACHE)", cache_dir())
    progress = None if args.quiet else PlanProgress()
    try:
        if args.no_cache:
            result = plan(problem, iterations=args.iterations, seed=args.seed, progress=progress)
        else:
            result = PlanCache().get(problem, args.iterations, args.seed, progress=progress)
    finally:
        if progress is not None:
            progress.finish()
    return problem, result.to_dict()


def _evaluate(args: argparse.Namespace):
    """Score a route file by the kinematic rule, after checking that it keeps its own rules.

    A plan that breaks them — a trip over ``--capacity``, a route that does not end at the
    nest, a target visited twice, not exactly ``k`` targets (``--targets``, default
    ``ceil(0.9 T)``), a target that is not in the layout — is an error naming the first
    violation: its makespan would mean nothing (it could fall below the lower bound). The
    study's -200 plans are evaluated with ``--targets 200``. ``exactly_k`` stays in the JSON
    (always true now) for readers of older output."""
    from ..planning import check_plan, lower_bound_s, makespan_s, read_routes, total_distance_m
    from ..worlds import resolve_targets

    routes = read_routes(args.evaluate, resolve_targets(world_from_args(args)))
    if args.robots is not None and args.robots != len(routes):
        raise UsageError(f"--robots {args.robots}: {args.evaluate} holds {len(routes)} robots")
    problem = _problem(args, len(routes))
    try:
        makespan = makespan_s(problem, routes)
    except ValueError as exc:  # fewer pickups than --targets
        raise UsageError(f"--evaluate {args.evaluate}: {exc}") from None
    try:
        check_plan(problem, routes)
    except ValueError as exc:
        visited = sum(1 for route in routes for node in route if int(node) >= 0)
        hint = (f" (give --targets {visited} to evaluate it as a {visited}-target plan)"
                if str(exc).startswith("the plan visits") else "")
        raise UsageError(f"--evaluate {args.evaluate}: breaks the plan's rules: {exc}{hint}") from None
    exactly_k = True
    return problem, {"file": str(args.evaluate), "makespan_s": makespan,
                     "total_distance_m": total_distance_m(problem, routes), "lower_bound_s": lower_bound_s(problem),
                     "exactly_k": exactly_k, "routes": routes}


def _summary(out: dict, args: argparse.Namespace) -> None:
    trips = sum(r.count(-1) for r in out["routes"])
    what = f"evaluated {out['file']}" if args.evaluate else f"planned {out['iterations']} iterations, seed {out['seed']}"
    print(f"{what}: {out['world']}, {out['n_robots']} robots, k = {out['k']}, v = {out['speed']:g} m/s")
    print(f"  makespan (k-th pickup) {out['makespan_s']:.2f} s   lower bound {out['lower_bound_s']:.2f} s   "
          f"total distance {out['total_distance_m']:.1f} m   trips {trips}")
    if args.out:
        print(f"  wrote {args.out}")


class PlanProgress:
    """The planner's progress as a :func:`~swarmforage.progress.bar` on stderr::

        plan: 1200/5000 iterations |####            | 480.00 iterations/s, ETA 00:07, best makespan 812.40 s

    Called as the planner's ``progress(done, total, best_makespan_s, elapsed_s)``. The bar
    starts at the first report, so the one-off compilation of the planner's kernels is not
    in its rate or ETA. ``finish()`` writes the final line.
    """

    def __init__(self, desc: str = "plan", stream=None):
        self._desc = desc
        self._stream = stream
        self._bar = None

    def __call__(self, done: int, total: int, best_makespan: float, elapsed: float) -> None:
        from ..progress import advance, bar

        if self._bar is None:
            self._bar = bar(total, self._desc, unit="iterations", initial=done, stream=self._stream)
        advance(self._bar, done, f"best makespan {best_makespan:.2f} s")

    def finish(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None
