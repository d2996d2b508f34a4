"""Kinematics: angle wrapping, turning toward a heading, and the disc collision test (SPEC §2)."""

from __future__ import annotations

import math

from .jit import kernel_jit

PI = math.pi
TWO_PI = 2.0 * math.pi


@kernel_jit
def wrap(a):
    """Angle wrapped to [−π, π) by adding or subtracting 2π (exact for the small angles of a step)."""
    while a >= PI:
        a -= TWO_PI
    while a < -PI:
        a += TWO_PI
    return a


@kernel_jit
def clamp_turn(err, max_step):
    """The rotation (rad) toward ``err`` that a robot can make in one step: ``sign(err)·min(|err|, max_step)``."""
    if err > max_step:
        return max_step
    if err < -max_step:
        return -max_step
    return err


@kernel_jit(inline="always")
def overlapping_robot(i, nx, ny, xy, ghost, clear2):
    """``(j, d²)`` of the robot closest to the point (nx, ny) among those closer than ``sqrt(clear2)``.

    Robot ``i`` and parked robots (``ghost = 1e30``) are skipped; ``(-1, clear2)`` when there
    is none. A first pass only counts the robots within reach — an integer sum, which
    vectorises — and the search for the closest runs only when there is one (rarely).
    """
    n = xy.shape[1]
    hits = 0
    for j in range(n):
        dx = xy[0, j] - nx
        dy = xy[1, j] - ny
        hits += 1 if dx * dx + dy * dy + ghost[j] < clear2 else 0
    dx = xy[0, i] - nx
    dy = xy[1, i] - ny
    hits -= 1 if dx * dx + dy * dy + ghost[i] < clear2 else 0
    best = clear2
    jb = -1
    if hits == 0:
        return jb, best
    for j in range(n):
        dx = xy[0, j] - nx
        dy = xy[1, j] - ny
        d2 = dx * dx + dy * dy
        if d2 < best and j != i and ghost[j] == 0.0:
            best = d2
            jb = j
    return jb, best


@kernel_jit(inline="always")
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
    two_r = 2.0 * radius
    j, d2 = overlapping_robot(i, nx, ny, xy, ghost, two_r * two_r)
    if j >= 0:
        p = two_r - math.sqrt(d2)
        if p > pen:
            pen = p
            bearing = math.atan2(xy[1, j] - y, xy[0, j] - x)
    return pen > 0.0, bearing
