"""The routing instance of the centralised baseline and its kinematic evaluation (SPEC §7).

A plan is a list of *routes*, one per robot. A route is a list of waypoints: a target
index ``j >= 0`` (drive to target ``j``, pick it on arrival, then stand still for the
service time) or :data:`NEST` (``-1``: drive to the nest at (0, 0), which ends a trip).
Every trip ends at the nest, so a route that does anything ends with ``-1``; an idle
robot has the empty route ``[]``.

Kinematic rule (no collisions, no turning time): straight lines at speed ``v``; a robot
that arrives at a target picks it at that instant and then stops for ``service`` seconds.
With ``t`` the clock of one robot::

    t += |p - q| / v        # drive from p to the next waypoint q
    pick(q) at t            # if q is a target
    t += service            # the stop after each pick

The *makespan* of a plan is the time of the ``k``-th pickup over all robots. Returns to
the nest after a robot's last pickup cost nothing for it (they only add distance).
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..config import ConfigError

__all__ = [
    "NEST",
    "PAD",
    "Problem",
    "Routes",
    "pickup_times",
    "makespan_s",
    "total_distance_m",
    "lower_bound_s",
    "check_plan",
    "check_routes_array",
    "check_routes_for",
]

#: Waypoint value for "drive to the nest" (end of a trip).
NEST = -1
#: Padding after a robot's last waypoint in the kernel array (:func:`~swarmforage.planning.routes_for`).
PAD = -2

Routes = Sequence[Sequence[int]]


@dataclass(frozen=True, eq=False)
class Problem:
    """One planning instance: where the targets and robots are and how the robots move.

    Attributes
    ----------
    targets : ndarray, shape (T, 2)
        Target positions, m.
    starts : ndarray, shape (n, 3)
        Robot start poses ``(x, y, yaw)``, m, m, rad (the yaw is ignored for travel).
    k : int
        Targets the plan must collect, ``1 <= k <= T``.
    capacity : int
        Targets a robot carries per trip (SPEC: 5).
    speed : float
        Forward speed ``v``, m/s.
    service : float
        Stop after each pick, s (SPEC: 5 s).
    """

    targets: np.ndarray
    starts: np.ndarray
    k: int
    capacity: int = 5
    speed: float = 0.6
    service: float = 5.0

    def __post_init__(self):
        targets = np.ascontiguousarray(self.targets, dtype=np.float64)
        starts = np.ascontiguousarray(self.starts, dtype=np.float64)
        if targets.ndim != 2 or targets.shape[1] != 2 or len(targets) == 0 or not np.isfinite(targets).all():
            raise ConfigError("plan.targets", targets.shape, "must be a non-empty (T, 2) array of finite x, y in m")
        if starts.ndim != 2 or starts.shape[1] != 3 or len(starts) == 0 or not np.isfinite(starts).all():
            raise ConfigError("plan.starts", starts.shape, "must be a non-empty (n, 3) array of finite x, y, yaw")
        if isinstance(self.k, bool) or not isinstance(self.k, (int, np.integer)) or not 1 <= self.k <= len(targets):
            raise ConfigError("plan.k", self.k, f"must be an integer in [1, {len(targets)}] (the number of targets)")
        if isinstance(self.capacity, bool) or not isinstance(self.capacity, (int, np.integer)) or self.capacity < 1:
            raise ConfigError("plan.capacity", self.capacity, "must be an integer >= 1")
        if not (isinstance(self.speed, (int, float)) and math.isfinite(self.speed) and self.speed > 0):
            raise ConfigError("plan.speed", self.speed, "must be a finite number > 0 (m/s)")
        if not (isinstance(self.service, (int, float)) and math.isfinite(self.service) and self.service >= 0):
            raise ConfigError("plan.service", self.service, "must be a finite number >= 0 (s)")
        targets.flags.writeable = False
        starts.flags.writeable = False
        object.__setattr__(self, "targets", targets)
        object.__setattr__(self, "starts", starts)
        object.__setattr__(self, "k", int(self.k))
        object.__setattr__(self, "capacity", int(self.capacity))
        object.__setattr__(self, "speed", float(self.speed))
        object.__setattr__(self, "service", float(self.service))

    @property
    def n_robots(self) -> int:
        return len(self.starts)

    @property
    def n_targets(self) -> int:
        return len(self.targets)

    def key(self) -> str:
        """SHA-256 over everything that defines the instance: equal problems have equal keys.

        Hashes the exact float64 bytes of the targets and of the start positions (the yaw
        does not enter the plan), then ``n, capacity, speed, service, k``.
        """
        h = hashlib.sha256()
        h.update(self.targets.tobytes())
        h.update(np.ascontiguousarray(self.starts[:, :2]).tobytes())
        h.update(repr((self.n_robots, self.capacity, self.speed, self.service, self.k)).encode())
        return h.hexdigest()

    def distances_to_targets(self) -> np.ndarray:
        """``(n, T)`` straight-line distances from each start position to each target, m."""
        diff = self.starts[:, None, :2] - self.targets[None, :, :]
        return np.hypot(diff[..., 0], diff[..., 1])


# --------------------------------------------------------------------------- evaluation
def pickup_times(problem: Problem, routes: Routes) -> np.ndarray:
    """Pickup time of every visited target, by the kinematic rule of the module docstring.

    Returns
    -------
    ndarray, shape (T,)
        Time of the pickup of target ``j``, s; ``inf`` for targets the plan does not visit.
        A target visited twice raises ``ValueError``.
    """
    _check_shape(problem, routes)
    times = np.full(problem.n_targets, np.inf)
    for r, route in enumerate(routes):
        x, y = problem.starts[r, 0], problem.starts[r, 1]
        t = 0.0
        for node in route:
            qx, qy = _waypoint(problem, node)
            t += math.hypot(qx - x, qy - y) / problem.speed
            x, y = qx, qy
            if node >= 0:
                if math.isfinite(times[node]):
                    raise ValueError(f"target {node} is visited twice")
                times[node] = t
                t += problem.service
    return times


def makespan_s(problem: Problem, routes: Routes, k: int | None = None) -> float:
    """Time of the ``k``-th pickup over the whole plan, s (``k`` defaults to ``problem.k``).

    Raises ``ValueError`` when the plan picks fewer than ``k`` targets.
    """
    k = problem.k if k is None else int(k)
    times = np.sort(pickup_times(problem, routes))
    if k < 1 or not math.isfinite(times[k - 1]):
        raise ValueError(f"the plan picks {int(np.isfinite(times).sum())} targets, fewer than k = {k}")
    return float(times[k - 1])


def total_distance_m(problem: Problem, routes: Routes) -> float:
    """Total straight-line length of all routes, returns to the nest included, m."""
    _check_shape(problem, routes)
    total = 0.0
    for r, route in enumerate(routes):
        x, y = problem.starts[r, 0], problem.starts[r, 1]
        for node in route:
            qx, qy = _waypoint(problem, node)
            total += math.hypot(qx - x, qy - y)
            x, y = qx, qy
    return total


def check_plan(problem: Problem, routes: Routes) -> None:
    """Raise ``ValueError`` unless the plan is feasible.

    Feasible: one route per robot; waypoints are target indices or :data:`NEST`; no trip
    carries more than ``capacity`` targets; every non-empty route ends at the nest; no
    target is visited twice; exactly ``k`` targets are visited.
    """
    _check_shape(problem, routes)
    seen: set[int] = set()
    for r, route in enumerate(routes):
        load = 0
        for node in route:
            node = int(node)
            if node == NEST:
                load = 0
                continue
            if not 0 <= node < problem.n_targets:
                raise ValueError(f"robot {r}: waypoint {node} is neither a target index nor {NEST} (nest)")
            if node in seen:
                raise ValueError(f"robot {r}: target {node} is visited twice")
            seen.add(node)
            load += 1
            if load > problem.capacity:
                raise ValueError(f"robot {r}: a trip carries more than capacity = {problem.capacity} targets")
        if len(route) and int(route[-1]) != NEST:
            raise ValueError(f"robot {r}: the route does not end at the nest")
    if len(seen) != problem.k:
        raise ValueError(f"the plan visits {len(seen)} targets, not k = {problem.k}")


def check_routes_array(routes, n_robots: int, n_targets: int) -> np.ndarray:
    """The kernel's ``(n, L)`` waypoint array, checked before it reaches the compiled loop.

    Each entry must be a target index ``0 <= j < n_targets``, :data:`NEST` (``-1``) or
    :data:`PAD` (``-2``); there must be one row per robot and at least one column. Returns
    the array as contiguous int64; raises :class:`ConfigError` naming the first bad entry
    (an index out of range would read outside the target arrays).
    """
    try:
        arr = np.asarray(routes)
    except (ValueError, TypeError):  # ragged lists
        raise ConfigError("routes", type(routes).__name__, "must be an (n_robots, L) array of waypoints "
                                                             "(see swarmforage.planning.routes_array)") from None
    if arr.ndim != 2 or arr.shape[0] != n_robots or arr.shape[1] < 1:
        raise ConfigError("routes", f"shape {arr.shape}", f"must be ({n_robots}, L >= 1): one row of waypoints per robot")
    if arr.dtype.kind not in "iu":
        if arr.dtype.kind != "f" or not np.isfinite(arr).all() or not np.array_equal(arr, np.round(arr)):
            raise ConfigError("routes", f"dtype {arr.dtype}", "must hold integer waypoints")
    bad = np.argwhere((arr < PAD) | (arr >= n_targets))
    if len(bad):
        r, c = (int(v) for v in bad[0])
        raise ConfigError(f"routes[{r}, {c}]", int(arr[r, c]),
                          f"must be a target index in [0, {n_targets}), {NEST} (nest) or {PAD} (end)")
    return np.ascontiguousarray(arr, dtype=np.int64)


def check_routes_for(config, routes) -> np.ndarray:
    """:func:`check_routes_array` for the robots and targets of a
    :class:`~swarmforage.config.SimConfig` (what ``simulate(..., routes=...)`` calls)."""
    from ..worlds import resolve_targets

    return check_routes_array(routes, config.swarm.n_robots, len(resolve_targets(config.world)))


def _check_shape(problem: Problem, routes: Routes) -> None:
    if len(routes) != problem.n_robots:
        raise ValueError(f"{len(routes)} routes for {problem.n_robots} robots")


def _waypoint(problem: Problem, node: int) -> tuple[float, float]:
    if node == NEST:
        return 0.0, 0.0
    if not 0 <= node < problem.n_targets:
        raise ValueError(f"waypoint {node} is neither a target index nor {NEST} (nest)")
    return float(problem.targets[node, 0]), float(problem.targets[node, 1])


# --------------------------------------------------------------------------- lower bound
def lower_bound_s(problem: Problem) -> float:
    r"""A lower bound on the makespan of every feasible plan, s.

    The largest of three bounds, each valid for any plan that picks ``k`` distinct targets.
    Notation: ``p_j`` target ``j``, ``s_r`` robot ``r``'s start, ``v`` the speed, ``c`` the
    capacity, ``σ`` the service time; robot ``r`` picks ``m_r`` targets and its last pickup
    is at ``T_r = P_r / v + (m_r − 1)·σ``, ``P_r`` its path length up to that pickup (each
    pickup but the last is followed by a stop of ``σ``); the makespan is ``M = max_r T_r``.
    Let ``b_j = min(min_r |s_r − p_j|, |p_j|)`` (the shortest leg into ``j`` from a start or
    the nest — every trip's first target is reached by such a leg) and ``ρ = min_j |p_j|``
    (the shortest leg from a target into the nest).

    **1. Reach and service.** Let ``e_j = min_r |s_r − p_j| / v``. If ``j`` is robot ``r``'s
    ``i``-th pickup, it happens at ``>= e_j + (i−1)·σ`` and each of the ``m_r − i`` later
    pickups follows one more stop, so ``T_r >= e_j + (m_r − 1)·σ`` for every ``j`` it picks.
    A plan of makespan ``M`` thus gives each robot a set ``S_r`` with
    ``|S_r| <= 1 + (M − max_{j∈S_r} e_j) / σ``. Whether ``k`` targets can be covered by ``n``
    such sets is decided exactly by a greedy rule: keep the ``k`` targets of smallest ``e``
    (exchanging a target for one of smaller ``e`` never breaks a set's limit), sort them by
    ``e`` descending, and let each set take the largest remaining ``e`` and as many of the
    next ones as its limit allows (the set holding the largest remaining ``e`` has the
    tightest limit, so giving it the next-hardest targets is optimal by exchange). The least
    feasible ``M`` is found by bisection; the value returned is the bisection's infeasible
    end, never above that least ``M``. This contains the plain reach bound ``M >= e_(k)``.

    **2. Busiest robot.** Some robot picks ``m >= ⌈k/n⌉`` targets in ``t >= ⌈m/c⌉`` trips.
    Each trip starts with a leg from a start or the nest to a target (``>= min_j b_j``), and
    each of its trips but the last also ends with a leg into the nest (``>= ρ``) before the
    robot's last pickup; these legs are distinct. So, with ``m = ⌈k/n⌉``, ``t = ⌈m/c⌉``
    (the bound grows with ``m``)::

        M >= (t·min_j b_j + (t − 1)·ρ) / v + (m − 1)·σ

    **3. Work.** Summing ``T_r <= M`` over the ``n' <= min(n, k)`` robots that pick anything,
    ``n'·M >= Σ_r P_r / v + (k − n')·σ``. Each picked target ``j`` is reached by its own leg,
    from a start, the nest or another target, of length ``>= a_j = min(b_j, min_{i≠j}
    |p_i − p_j|)``; for the first target of each trip, ``>= b_j``. There are at least
    ``⌈k/c⌉`` trips (distinct first targets), at most ``n'`` of them a robot's last, so at
    least ``R = ⌈k/c⌉ − n'`` legs into the nest come before their robot's last pickup, each
    ``>= ρ``. With ``A`` the sum of the ``k`` smallest ``a_j`` and ``B`` the sum of the
    ``⌈k/c⌉`` smallest ``b_j − a_j`` (``>= 0``)::

        M >= ((A + B + max(R, 0)·ρ) / v + (k − n')·σ) / n'

    The right side decreases in ``n'``, so ``n' = min(n, k)`` gives a bound for every plan.
    """
    return max(_reach_service_bound(problem), _busiest_robot_bound(problem), _work_bound(problem))


def _leg_minima(problem: Problem) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(b, a, nest)``, each ``(T,)`` m: shortest leg into each target from a start or the
    nest; the same or from another target; distance to the nest."""
    nest = np.hypot(problem.targets[:, 0], problem.targets[:, 1])
    b = np.minimum(problem.distances_to_targets().min(axis=0), nest)
    diff = problem.targets[:, None, :] - problem.targets[None, :, :]
    between = np.hypot(diff[..., 0], diff[..., 1])
    np.fill_diagonal(between, np.inf)
    return b, np.minimum(b, between.min(axis=1)), nest


def _reach_service_bound(problem: Problem) -> float:
    e = np.sort(problem.distances_to_targets().min(axis=0) / problem.speed)[: problem.k][::-1]
    s, n = problem.service, problem.n_robots

    def feasible(m: float) -> bool:
        if e[0] > m:
            return False
        i, groups = 0, 0
        while i < len(e):
            groups += 1
            if groups > n:
                return False
            size = len(e) if s == 0 else 1 + int(math.floor((m - e[i]) / s + 1e-12))
            i += max(size, 1)
        return True

    lo, hi = float(e[0]), float(e[0] + len(e) * s + 1.0)
    if feasible(lo):
        return lo
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        if feasible(mid):
            hi = mid
        else:
            lo = mid
    return lo


def _busiest_robot_bound(problem: Problem) -> float:
    b, _, nest = _leg_minima(problem)
    m = -(-problem.k // problem.n_robots)
    trips = -(-m // problem.capacity)
    return (trips * b.min() + (trips - 1) * nest.min()) / problem.speed + (m - 1) * problem.service


def _work_bound(problem: Problem) -> float:
    b, a, nest = _leg_minima(problem)
    n_active = min(problem.n_robots, problem.k)
    min_trips = -(-problem.k // problem.capacity)
    legs = np.sort(a)[: problem.k].sum() + np.sort(b - a)[:min_trips].sum()
    travel = legs + max(min_trips - n_active, 0) * nest.min()
    return (travel / problem.speed + (problem.k - n_active) * problem.service) / n_active
