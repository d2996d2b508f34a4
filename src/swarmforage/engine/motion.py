"""Kinematics: angle wrapping, turning toward a heading, and the disc collision test (SPEC §2)."""

from __future__ import annotations

import math

from numba import njit

PI = math.pi
TWO_PI = 2.0 * math.pi


@njit(cache=True)
def wrap(a):
    """Angle wrapped to [−π, π) by adding or subtracting 2π (exact for the small angles of a step)."""
    while a >= PI:
        a -= TWO_PI
    while a < -PI:
        a += TWO_PI
    return a


@njit(cache=True)
def clamp_turn(err, max_step):
    """The rotation (rad) toward ``err`` that a robot can make in one step: ``sign(err)·min(|err|, max_step)``."""
    if err > max_step:
        return max_step
    if err < -max_step:
        return -max_step
    return err


@njit(cache=True, fastmath={"nnan", "nsz"}, inline="always")  # lets the exact min-reduction vectorise
def nearest_robot_d2(i, nx, ny, xy, ghost):
    """Smallest squared distance (m²) from the point (nx, ny) to another robot's centre (parked ones excluded)."""
    best = 1e300
    for j in range(xy.shape[1]):
        dx = xy[0, j] - nx
        dy = xy[1, j] - ny
        d2 = dx * dx + dy * dy + ghost[j]
        d2 = 1e300 if j == i else d2
        best = d2 if d2 < best else best
    return best


@njit(cache=True)
def robot_at_d2(i, nx, ny, xy, ghost, d2):
    """Index of the first robot other than ``i`` at squared distance ``d2`` from (nx, ny)."""
    for j in range(xy.shape[1]):
        if j == i:
            continue
        dx = xy[0, j] - nx
        dy = xy[1, j] - ny
        if dx * dx + dy * dy + ghost[j] == d2:
            return j
    return -1


@njit(cache=True, inline="always")
def blocking_obstacle(i, nx, ny, xy, ghost, radius, half, nest_radius):
    """Whether robot ``i`` at the proposed centre (nx, ny) would overlap a wall, the nest or a robot.

    Returns ``(blocked, bearing)`` where ``bearing`` (rad, world frame) points from the
    robot's current centre to the contact of the most-penetrating obstacle.
    Overlap means: ``|x| > L/2 − r`` (walls), ``|p| < r_nest + r`` (nest), ``|p − p_j| < 2r`` (robots).
    """
    x = xy[0, i]
    y = xy[1, i]
    pen = 0.0
    bearing = 0.0
    lim = half - radius
    if nx - lim > pen:
        pen = nx - lim
        bearing = 0.0
    if -lim - nx > pen:
        pen = -lim - nx
        bearing = PI
    if ny - lim > pen:
        pen = ny - lim
        bearing = 0.5 * PI
    if -lim - ny > pen:
        pen = -lim - ny
        bearing = -0.5 * PI
    clear = nest_radius + radius
    q = nx * nx + ny * ny
    if q < clear * clear:
        p = clear - math.sqrt(q)
        if p > pen:
            pen = p
            bearing = math.atan2(-y, -x)
    d2 = nearest_robot_d2(i, nx, ny, xy, ghost)
    two_r = 2.0 * radius
    if d2 < two_r * two_r:
        p = two_r - math.sqrt(d2)
        if p > pen:
            j = robot_at_d2(i, nx, ny, xy, ghost, d2)
            pen = p
            bearing = math.atan2(xy[1, j] - y, xy[0, j] - x)
    return pen > 0.0, bearing
