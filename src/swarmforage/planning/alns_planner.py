"""Assembly of the planner: the ``alns`` loop with our state and operators, and :func:`plan`.

The search is the adaptive large neighbourhood search of Ropke & Pisinger (2006), as the
study used (SPEC §7): each iteration a destroy and a repair operator are drawn by a
segmented roulette wheel (adaptive weights, updated at the end of every segment from the
scores the pair earned), the candidate is accepted by simulated annealing, and the run
stops after a fixed number of iterations. The start solution is the greedy insertion of
``k`` targets into empty routes (:func:`greedy_plan`).
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from alns import ALNS
from alns.accept import SimulatedAnnealing
from alns.select import SegmentedRouletteWheel
from alns.stop import MaxIterations

from ..config import ConfigError
from .operators import (CriticalRemoval, Insertion, RandomRemoval, RelatedRemoval, RemovalSize,
                        WorstRemoval)
from .problem import Problem, check_plan, lower_bound_s, makespan_s, total_distance_m
from .state import DIST_WEIGHT, RouteState, kernel_data

__all__ = ["ALNSParams", "Plan", "Progress", "plan", "greedy_plan"]

#: ``progress(done, total, best_makespan_s, elapsed_s)``, called once per iteration.
Progress = Callable[[int, int, float, float], None]


@dataclass(frozen=True)
class ALNSParams:
    """Settings of the search (defaults: the study's 25,000 iterations).

    Attributes
    ----------
    iterations : ALNS iterations.
    removal : how many visits each destroy removes (:class:`~.operators.RemovalSize`).
    scores : roulette-wheel scores for a new best, better, accepted, rejected candidate.
    decay : weight of the old operator weight at the end of a segment, in [0, 1].
    segment : iterations per segment.
    start_worse, start_accept : the initial temperature accepts a candidate
        ``start_worse`` (fraction of the start objective) worse with probability
        ``start_accept``.
    end_worse : the final temperature accepts a candidate ``end_worse`` worse (fraction)
        with probability ``start_accept``; the temperature falls exponentially in between.
    dist_weight : weight of the total distance in the objective, s/m (tie-break).
    """

    iterations: int = 25_000
    removal: RemovalSize = field(default_factory=RemovalSize)
    scores: tuple[float, float, float, float] = (33.0, 9.0, 13.0, 0.0)
    decay: float = 0.8
    segment: int = 100
    start_worse: float = 0.05
    start_accept: float = 0.5
    end_worse: float = 0.0005
    dist_weight: float = DIST_WEIGHT

    def __post_init__(self):
        if isinstance(self.iterations, bool) or not isinstance(self.iterations, int) or self.iterations < 0:
            raise ConfigError("plan.iterations", self.iterations, "must be an integer >= 0")
        if not 0.0 <= self.decay <= 1.0:
            raise ConfigError("plan.decay", self.decay, "must be in [0, 1]")
        if not isinstance(self.segment, int) or self.segment < 1:
            raise ConfigError("plan.segment", self.segment, "must be an integer >= 1")
        if len(self.scores) != 4 or any(s < 0 for s in self.scores):
            raise ConfigError("plan.scores", self.scores, "must be four numbers >= 0")
        if not 0.0 < self.end_worse <= self.start_worse:
            raise ConfigError("plan.end_worse", self.end_worse, f"must be in (0, start_worse = {self.start_worse}]")
        if not 0.0 < self.start_accept < 1.0:
            raise ConfigError("plan.start_accept", self.start_accept, "must be in (0, 1)")
        if not self.dist_weight >= 0.0:
            raise ConfigError("plan.dist_weight", self.dist_weight, "must be >= 0 (s/m)")


@dataclass(frozen=True)
class Plan:
    """A plan and its kinematic figures.

    Attributes
    ----------
    routes : per robot, the waypoints (target index, or ``-1`` = nest, ending every trip).
    makespan_s : time of the ``k``-th pickup, s (by :func:`~.problem.makespan_s`).
    total_distance_m : all routes, returns included, m.
    lower_bound_s : :func:`~.problem.lower_bound_s` of the instance, s.
    iterations, seed : how it was searched (0 iterations: the greedy start).
    runtime_s : wall time of the search, s (not part of the plan's identity).
    """

    routes: tuple[tuple[int, ...], ...]
    makespan_s: float
    total_distance_m: float
    lower_bound_s: float
    iterations: int
    seed: int
    runtime_s: float = 0.0

    def to_dict(self) -> dict:
        return {
            "makespan_s": self.makespan_s,
            "total_distance_m": self.total_distance_m,
            "lower_bound_s": self.lower_bound_s,
            "iterations": self.iterations,
            "seed": self.seed,
            "runtime_s": self.runtime_s,
            "routes": [list(r) for r in self.routes],
        }


def _operators(removal: RemovalSize):
    destroy = [
        ("random", RandomRemoval(removal)),
        ("worst", WorstRemoval(removal)),
        ("related", RelatedRemoval(removal)),
        ("critical", CriticalRemoval(removal)),
    ]
    repair = [("greedy", Insertion(1)), ("regret2", Insertion(2)), ("regret3", Insertion(3))]
    return destroy, repair


def _annealing(params: ALNSParams, start_objective: float) -> SimulatedAnnealing:
    """Exponential cooling from ``T0`` to ``T1`` over ``params.iterations`` iterations."""
    log_p = -math.log(params.start_accept)
    t0 = max(params.start_worse * start_objective / log_p, 1e-9)
    t1 = max(params.end_worse * start_objective / log_p, 1e-9)
    step = (t1 / t0) ** (1.0 / max(params.iterations, 1))
    return SimulatedAnnealing(t0, t1, step, method="exponential")


class _ReportingStop:
    """``MaxIterations`` that also reports progress (a stopping criterion is called once per iteration)."""

    def __init__(self, iterations: int, progress: Progress | None):
        self._stop = MaxIterations(iterations)
        self._total = iterations
        self._done = -1
        self._progress = progress
        self._t0 = time.perf_counter()

    def __call__(self, rng, best, current) -> bool:
        self._done += 1
        if self._progress is not None:
            self._progress(self._done, self._total, best.makespan, time.perf_counter() - self._t0)
        return self._stop(rng, best, current)


def greedy_plan(problem: Problem, dist_weight: float = DIST_WEIGHT) -> RouteState:
    """The start solution: greedy insertion of ``k`` targets into empty routes (no randomness)."""
    state = RouteState.empty(kernel_data(problem, dist_weight), problem.n_robots)
    return Insertion(1)(state, None)


def plan(problem: Problem, iterations: int | None = None, seed: int = 0, params: ALNSParams | None = None,
         progress: Progress | None = None) -> Plan:
    """Plan routes for ``problem`` by ALNS.

    Parameters
    ----------
    problem : the instance.
    iterations : overrides ``params.iterations`` when given.
    seed : seeds the planner's own :class:`numpy.random.Generator`; same seed ⇒ same plan.
    params : search settings (:class:`ALNSParams` defaults when ``None``).
    progress : optional ``progress(done, total, best_makespan_s, elapsed_s)``.

    Returns
    -------
    Plan
        Feasible (checked by :func:`~.problem.check_plan`); its figures are recomputed by
        the reference evaluation of :mod:`.problem`, not taken from the search.
    """
    params = params or ALNSParams()
    if iterations is not None:
        params = dataclasses.replace(params, iterations=iterations)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ConfigError("plan.seed", seed, "must be an integer >= 0")
    t0 = time.perf_counter()
    start = greedy_plan(problem, params.dist_weight)
    best = start
    if params.iterations > 0:
        rng = np.random.default_rng(int(seed))
        alns = ALNS(rng)
        destroy, repair = _operators(params.removal)
        for name, op in destroy:
            alns.add_destroy_operator(op, name=name)
        for name, op in repair:
            alns.add_repair_operator(op, name=name)
        select = SegmentedRouletteWheel(list(params.scores), params.decay, params.segment, len(destroy), len(repair))
        result = alns.iterate(start, select, _annealing(params, start.objective()),
                              _ReportingStop(params.iterations, progress))
        best = result.best_state
    routes = tuple(tuple(r) for r in best.routes())
    check_plan(problem, routes)
    return Plan(routes=routes, makespan_s=makespan_s(problem, routes), total_distance_m=total_distance_m(problem, routes),
                lower_bound_s=lower_bound_s(problem), iterations=params.iterations, seed=int(seed),
                runtime_s=time.perf_counter() - t0)
