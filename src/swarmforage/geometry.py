"""Cross-section geometry checks: is a world possible before it is simulated?

The sections of a configuration are each valid on their own, yet together they can describe
a world that cannot run: robots that start overlapping, inside the nest disc or against a
wall (such robots never move and the run is quietly censored), targets in the nest, a start
formation wider than the arena. These checks take plain values — the arena side ``L`` (m,
walls at ±L/2), the nest radius (m, a solid disc at the origin), the robot radius ``r`` (m)
and arrays of positions — and raise :class:`~swarmforage.config.ConfigError` naming the
field, the first offending value and what is allowed. They depend on numpy only.

Rules (``p`` a target, ``s`` a start position, ``ε = 1e-9`` m for rounding):

=========================  =======================================================
targets                    ``|p| >= nest_radius`` (outside the nest disc)
starts inside the arena    ``L/2 − max(|s_x|, |s_y|) > r`` (the body clears the walls)
starts outside the nest    ``|s| >= nest_radius + r − ε`` (the body clears the nest)
starts apart               ``|s_i − s_j| >= 2r − ε`` for every pair (bodies may touch)
=========================  =======================================================
"""

from __future__ import annotations

import math

import numpy as np

from .core.errors import ConfigError

__all__ = ["check_targets", "check_starts"]

_EPS = 1e-9  # m: ring formations put touching robots exactly 2r apart


def _config_error(field: str, value, allowed: str):
    return ConfigError(field, value, allowed)


def _point(p) -> tuple:
    return tuple(round(float(v), 6) for v in p)


def check_targets(targets: np.ndarray, nest_radius: float, field: str = "world.targets") -> None:
    """Targets ``(T, 2)`` m must lie outside the nest disc of ``nest_radius`` m.

    (The arena bound is checked by :class:`~swarmforage.config.WorldConfig` itself.)
    """
    t = np.asarray(targets, dtype=np.float64).reshape(-1, 2)
    inside = np.flatnonzero(np.hypot(t[:, 0], t[:, 1]) < nest_radius)
    if inside.size:
        k = int(inside[0])
        raise _config_error(f"{field}[{k}]", _point(t[k]),
                            f"must lie outside the nest (distance from (0, 0) >= {nest_radius:g} m); "
                            f"{inside.size} target(s) are inside it")


def check_starts(starts: np.ndarray, arena_side: float, robot_radius: float, nest_radius: float,
                 field: str = "world.starts", remedy: str = "") -> None:
    """Start poses ``(n, ≥2)`` (x, y in m) must be inside the arena clear of the walls, clear of
    the nest and not overlapping each other (rules in the module docstring).

    ``remedy`` is appended to the message (e.g. what to change for a generated formation).
    """
    s = np.asarray(starts, dtype=np.float64)
    s = s.reshape(len(s), -1)[:, :2]
    half, r = arena_side / 2.0, robot_radius
    tail = f"; {remedy}" if remedy else ""
    clearance = half - np.max(np.abs(s), axis=1)
    bad = np.flatnonzero(clearance <= r)
    if bad.size:
        k = int(bad[0])
        raise _config_error(f"{field}[{k}]", _point(s[k]),
                            f"must keep the robot (radius {r:g} m) inside the arena, off the walls at "
                            f"±{half:g} m (|x|, |y| < {half - r:g}); {bad.size} pose(s) do not{tail}")
    bad = np.flatnonzero(np.hypot(s[:, 0], s[:, 1]) < nest_radius + r - _EPS)
    if bad.size:
        k = int(bad[0])
        raise _config_error(f"{field}[{k}]", _point(s[k]),
                            f"must keep the robot clear of the nest (distance from (0, 0) >= "
                            f"{nest_radius:g} + {r:g} m); {bad.size} pose(s) do not{tail}")
    pair = first_overlap(s, 2.0 * r - _EPS)
    if pair is not None:
        i, j = pair
        d = math.hypot(*(s[i] - s[j]))
        raise _config_error(f"{field}[{j}]", _point(s[j]),
                            f"overlaps robot {i} at {_point(s[i])} ({d:.4g} m apart, bodies need >= 2r = "
                            f"{2 * r:g} m){tail}")


def first_overlap(xy: np.ndarray, min_gap: float) -> tuple[int, int] | None:
    """The first pair ``(i, j)``, ``i < j``, of points ``(n, 2)`` closer than ``min_gap``, or ``None``.

    Sweep along x: after sorting by x, a point can only be too close to the next ones whose x
    is within ``min_gap``; shift ``k`` compares every point with its ``k``-th successor, and
    the loop stops at the first shift where every x gap is ``>= min_gap`` (O(n·k), k the most
    points in one x band of width ``min_gap``).
    """
    n = len(xy)
    if n < 2 or min_gap <= 0:
        return None
    order = np.argsort(xy[:, 0], kind="stable")
    p = xy[order]
    found: list[tuple[int, int]] = []
    for k in range(1, n):
        dx = p[k:, 0] - p[:-k, 0]
        near = dx < min_gap
        if not near.any():
            break
        dy = p[k:, 1] - p[:-k, 1]
        hit = np.flatnonzero(near & (dx * dx + dy * dy < min_gap * min_gap))
        for h in hit[:1]:
            a, b = int(order[h]), int(order[h + k])
            found.append((min(a, b), max(a, b)))
    return min(found) if found else None
