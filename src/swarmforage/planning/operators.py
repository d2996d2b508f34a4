"""Destroy (removal) and repair (insertion) operators of the planner.

Every operator is a small callable ``op(state, rng) -> state`` as the ``alns`` package
expects; ``rng`` is the planner's :class:`numpy.random.Generator`, the only source of
randomness. Destroy operators return a modified **copy**; repair operators fill the copy
they are given. The heavy loops are the compiled kernels of :mod:`._kernels`.

Removal (Ropke & Pisinger 2006), each taking ``q`` visited targets out, with ``q`` drawn
uniformly from the :class:`RemovalSize` range:

* :class:`RandomRemoval` — ``q`` visited targets uniformly at random;
* :class:`WorstRemoval` — targets ranked by the distance their removal saves (the detour
  they cause), picked at rank ``floor(u^p · remaining)``, ``u ~ U[0, 1)``;
* :class:`RelatedRemoval` — Shaw removal: a random seed target, then targets close to a
  random one already removed, at rank ``floor(u^p · remaining)`` by distance;
* :class:`CriticalRemoval` — makespan-specific: targets of the robots that finish last,
  taken robot by robot from the latest, so the longest routes are rebuilt.

Insertion (:class:`Insertion`): greedy (``regret = 1``) or regret-2 / regret-3, inserting
targets from the pool (removed + never visited) until the plan holds ``k`` again; the cost
of an option is the makespan it leads to, tie-broken by the added distance
(:func:`._kernels.best_insertion`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..config import ConfigError
from . import _kernels as K
from .state import RouteState

__all__ = [
    "RemovalSize",
    "RandomRemoval",
    "WorstRemoval",
    "RelatedRemoval",
    "CriticalRemoval",
    "Insertion",
]


@dataclass(frozen=True)
class RemovalSize:
    """How many visits a destroy operator removes: ``q ~ U{lo, …, min(hi, ⌈fraction·visited⌉)}``.

    Ropke & Pisinger (2006) use ``lo = 4`` and ``hi = min(100, 0.4·visits)``; the study
    removed up to 50 or 100 visits per iteration.
    """

    lo: int = 4
    hi: int = 100
    fraction: float = 0.4

    def __post_init__(self):
        if isinstance(self.lo, bool) or not isinstance(self.lo, int) or self.lo < 1:
            raise ConfigError("plan.remove_min", self.lo, "must be an integer >= 1")
        if isinstance(self.hi, bool) or not isinstance(self.hi, int) or self.hi < self.lo:
            raise ConfigError("plan.remove_max", self.hi, f"must be an integer >= remove_min = {self.lo}")
        if not 0.0 < self.fraction <= 1.0:
            raise ConfigError("plan.remove_fraction", self.fraction, "must be in (0, 1]")

    def draw(self, rng: np.random.Generator, n_visited: int) -> int:
        hi = min(self.hi, max(1, math.ceil(self.fraction * n_visited)), n_visited)
        lo = min(self.lo, hi)
        return int(rng.integers(lo, hi + 1))


class _Operator:
    """Gives instances the ``__name__`` that ``alns`` logs (the class name)."""

    @property
    def __name__(self) -> str:
        return str(type(self).__name__)  # the class's own name, not this property


def _removed(state: RouteState, targets: np.ndarray) -> RouteState:
    """A copy of ``state`` without ``targets``."""
    new = state.copy()
    mask = np.zeros(state.data.n_targets, dtype=np.bool_)
    mask[targets] = True
    K.remove_targets(new.seq, new.lens, mask)
    new.refresh()
    return new


@dataclass(frozen=True)
class RandomRemoval(_Operator):
    """``q`` visited targets, uniformly at random."""

    size: RemovalSize

    def __call__(self, state: RouteState, rng: np.random.Generator) -> RouteState:
        visited = state.visited()
        q = self.size.draw(rng, len(visited))
        return _removed(state, rng.choice(visited, size=q, replace=False))


@dataclass(frozen=True)
class WorstRemoval(_Operator):
    """Targets of large detour, picked at rank ``floor(u^power · remaining)`` (largest first)."""

    size: RemovalSize
    power: float = 3.0  # Ropke & Pisinger's p_worst

    def __call__(self, state: RouteState, rng: np.random.Generator) -> RouteState:
        visited = state.visited()
        q = self.size.draw(rng, len(visited))
        d = state.data
        savings = np.zeros(d.n_targets)
        K.removal_savings(state.seq, state.lens, d.D, d.n_targets, savings)
        order = visited[np.argsort(-savings[visited], kind="stable")]
        return _removed(state, K.pick_ranked(order, rng.random(q), self.power, q))


@dataclass(frozen=True)
class RelatedRemoval(_Operator):
    """Shaw removal: targets close to one another (see :func:`._kernels.shaw_pick`)."""

    size: RemovalSize
    power: float = 6.0  # Ropke & Pisinger's p (Shaw)

    def __call__(self, state: RouteState, rng: np.random.Generator) -> RouteState:
        visited = state.visited()
        q = self.size.draw(rng, len(visited))
        seed_pos = int(rng.integers(len(visited)))
        picked = K.shaw_pick(visited, state.data.D, seed_pos, rng.random(q), rng.random(q), self.power, q)
        return _removed(state, picked)


@dataclass(frozen=True)
class CriticalRemoval(_Operator):
    """The targets of the robots that finish last; robots ranked by last-pickup time, latest
    first, at rank ``floor(u^power · remaining)``, until ``q`` targets are out."""

    size: RemovalSize
    power: float = 3.0

    def __call__(self, state: RouteState, rng: np.random.Generator) -> RouteState:
        visited = state.visited()
        q = self.size.draw(rng, len(visited))
        finish = state.finish_times()
        robots = K.pick_ranked(np.argsort(-finish, kind="stable"), rng.random(len(finish)), self.power,
                               len(finish))
        picked: list[int] = []
        for r in robots:
            if len(picked) >= q:
                break
            route = state.seq[r, : state.lens[r]]
            picked.extend(int(x) for x in route[route >= 0][: q - len(picked)])
        return _removed(state, np.asarray(picked, dtype=np.int64))


@dataclass(frozen=True)
class Insertion(_Operator):
    """Greedy (``regret = 1``) or regret-``regret`` insertion up to ``k`` visited targets."""

    regret: int = 1

    def __call__(self, state: RouteState, rng: np.random.Generator | None) -> RouteState:
        # deterministic: rng is part of the operator interface only
        d = state.data
        pool = state.unvisited()
        need = d.k - (d.n_targets - len(pool))
        K.repair(state.seq, state.lens, state.path, state.cnt, d.D, d.n_targets, pool, need, self.regret,
                 d.speed, d.service, d.capacity, d.dist_weight)
        state.refresh()
        return state
