"""The ALNS solution state: a struct of route arrays, with the objective cached.

Objective (minimised): ``makespan_s + dist_weight · total_distance_m`` — the makespan
(time of the ``k``-th pickup) first, total distance as tie-break. With the default
``dist_weight = 1e-6`` s/m, a plan of a few km shifts the objective by a few ms, well below
any makespan difference that matters, so the order is lexicographic in practice.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from . import _kernels as K
from .problem import NEST, Problem, Routes

__all__ = ["DIST_WEIGHT", "KernelData", "kernel_data", "RouteState"]

#: Weight of the total distance in the objective, s/m (tie-break).
DIST_WEIGHT = 1e-6


class KernelData(NamedTuple):
    """The instance as the kernels see it (see :mod:`._kernels` for the layout of ``D``)."""

    D: np.ndarray  # (T + 1 + n, T + 1 + n) distances, m
    n_targets: int  # T
    k: int  # targets to collect
    speed: float  # m/s
    service: float  # s
    capacity: int  # targets per trip
    lmax: int  # columns of the route arrays
    dist_weight: float  # s/m


def kernel_data(problem: Problem, dist_weight: float = DIST_WEIGHT) -> KernelData:
    """Build the kernels' arrays for ``problem``."""
    pts = np.concatenate([problem.targets, np.zeros((1, 2)), problem.starts[:, :2]])
    diff = pts[:, None, :] - pts[None, :, :]
    D = np.ascontiguousarray(np.hypot(diff[..., 0], diff[..., 1]))
    # one robot doing everything: k targets and a separator between each two trips, plus room to insert
    lmax = problem.k + -(-problem.k // problem.capacity) + 2
    return KernelData(D, problem.n_targets, problem.k, problem.speed, problem.service, problem.capacity,
                      lmax, float(dist_weight))


class RouteState:
    """One plan, as arrays.

    Attributes
    ----------
    data : KernelData
        The instance (shared, read-only).
    seq : ndarray, shape (n, lmax), int32
        Waypoints per robot, ``seq[r, :lens[r]]`` (layout in :mod:`._kernels`), ``-2`` after.
    lens : ndarray, shape (n,), int64
    path : ndarray, shape (n,)
        Length from the start to the last target, m.
    cnt : ndarray, shape (n,), int64
        Pickups per robot.
    """

    __slots__ = ("data", "seq", "lens", "path", "cnt", "makespan", "distance")

    def __init__(self, data: KernelData, seq: np.ndarray, lens: np.ndarray):
        self.data = data
        self.seq = seq
        self.lens = lens
        n = len(lens)
        self.path = np.zeros(n)
        self.cnt = np.zeros(n, dtype=np.int64)
        self.refresh()

    # -- construction ---------------------------------------------------------------
    @classmethod
    def empty(cls, data: KernelData, n_robots: int) -> "RouteState":
        return cls(data, np.full((n_robots, data.lmax), -2, dtype=np.int32), np.zeros(n_robots, dtype=np.int64))

    @classmethod
    def from_routes(cls, data: KernelData, routes: Routes) -> "RouteState":
        """From public routes (each trip ends with ``-1``, see :mod:`.problem`)."""
        state = cls.empty(data, len(routes))
        for r, route in enumerate(routes):
            inner = [int(x) for x in route]
            while inner and inner[-1] == NEST:
                inner.pop()
            state.seq[r, : len(inner)] = inner
            state.lens[r] = len(inner)
        K.remove_targets(state.seq, state.lens, np.zeros(data.n_targets, dtype=np.bool_))  # normalise
        state.refresh()
        return state

    def copy(self) -> "RouteState":
        new = object.__new__(RouteState)
        new.data = self.data
        new.seq = self.seq.copy()
        new.lens = self.lens.copy()
        new.path = self.path.copy()
        new.cnt = self.cnt.copy()
        new.makespan = self.makespan
        new.distance = self.distance
        return new

    # -- views ----------------------------------------------------------------------
    def refresh(self) -> None:
        """Recompute ``path``, ``cnt``, the makespan and the distance from ``seq``."""
        d = self.data
        self.makespan, self.distance = K.evaluate(self.seq, self.lens, d.D, d.n_targets, d.speed, d.service,
                                                  self.path, self.cnt)

    def objective(self) -> float:
        """``makespan_s + dist_weight · total_distance_m`` (what ALNS minimises)."""
        return self.makespan + self.data.dist_weight * self.distance

    def finish_times(self) -> np.ndarray:
        """``(n,)`` time of each robot's last pickup, s (0 for an idle robot)."""
        d = self.data
        return K.finish_times(self.path, self.cnt, d.speed, d.service)

    def visited(self) -> np.ndarray:
        """Indices of the targets the plan visits, ascending."""
        flat = self.seq[self.seq >= 0]
        return np.sort(flat).astype(np.int64)

    def unvisited(self) -> np.ndarray:
        mask = np.ones(self.data.n_targets, dtype=bool)
        mask[self.seq[self.seq >= 0]] = False
        return np.flatnonzero(mask)

    def routes(self) -> list[list[int]]:
        """Public routes: every trip, the last included, ends with ``-1``; idle robots ``[]``."""
        out = []
        for r in range(len(self.lens)):
            route = [int(x) for x in self.seq[r, : self.lens[r]]]
            out.append(route + [NEST] if route else [])
        return out
