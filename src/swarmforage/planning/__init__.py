"""Centralised baseline: ALNS route planning with full knowledge (SPEC §7).

Data flows one way: a :class:`~swarmforage.config.SimConfig` (or a
:class:`Problem`) → :func:`plan` (ALNS, cached by :class:`PlanCache`) → a :class:`Plan`
of routes → :func:`routes_for`'s ``(n, L)`` int32 waypoint array for the kernel.

=================  =========================================================
module             what it holds
=================  =========================================================
``problem``        the instance, the kinematic rule, makespan, distance, lower bound
``state``          the ALNS solution state (route arrays)
``operators``      destroy (random, worst, related, critical) and repair (greedy, regret)
``_kernels``       the compiled loops the operators use
``alns_planner``   the ``alns`` assembly and :func:`plan`
``routes_io``      our route CSV and the study's ``.xy`` files
``cache``          plans in memory and on disk
``for_config``     :func:`routes_for`: the kernel interface
=================  =========================================================
"""

from .alns_planner import ALNSParams, Plan, greedy_plan, plan
from .cache import PlanCache, cache_dir, plan_key
from .for_config import plan_targets, problem_from_config, routes_array, routes_for
from .operators import RemovalSize
from .problem import (NEST, PAD, Problem, check_plan, lower_bound_s, makespan_s, pickup_times,
                      total_distance_m)
from .routes_io import read_routes, read_routes_csv, read_xy, write_routes_csv

__all__ = [
    "ALNSParams", "Plan", "plan", "greedy_plan",
    "PlanCache", "cache_dir", "plan_key",
    "plan_targets", "problem_from_config", "routes_array", "routes_for",
    "RemovalSize",
    "NEST", "PAD", "Problem", "check_plan", "lower_bound_s", "makespan_s", "pickup_times", "total_distance_m",
    "read_routes", "read_routes_csv", "read_xy", "write_routes_csv",
]
