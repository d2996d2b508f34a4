"""Kinematics: angle wrapping, turning toward a heading, and the disc collision test (SPEC §2).

The robot part of the collision test looks only at each robot's neighbour (Verlet) list,
which holds every robot that can touch it within the step (:func:`refresh_neighbours`).
"""

from __future__ import annotations

import math

from ..core.jit import kernel_jit
from ..modes import PARKED

PI = math.pi
TWO_PI = 2.0 * math.pi


#: rad; below this magnitude :func:`wrap` adds or subtracts 2π step by step (at most 1,000 times),
#: which is bit for bit what every run has done; beyond it, one ``fmod``. No angle of a valid
#: configuration comes near it (a tumble of 3600° std would need a normal draw beyond 100σ).
WRAP_EXACT = 1000.0 * TWO_PI


@kernel_jit
def wrap(a):
    """Angle ``a`` (rad) wrapped to [−π, π); NaN if ``a`` is not finite. Bounded work for any input.

    For ``|a| < WRAP_EXACT``: ``a ∓ 2π`` repeated until in range (exact for the small angles
    of a step, and the results every run was made with). Beyond: ``a − 2π·⌊(a + π)/2π⌋``,
    clamped into range — one operation, so a huge heading written by a plug-in cannot hang a
    run. ±inf and NaN give NaN (the engine's plug-in checks report it, engine.kernel).
    """
    if -PI <= a < PI:  # most calls: already in range (the old loop's two compares, nothing more)
        return a
    if -WRAP_EXACT < a < WRAP_EXACT:
        while a >= PI:
            a -= TWO_PI
        while a < -PI:
            a += TWO_PI
        return a
    if not math.isfinite(a):
        return math.nan
    r = a - TWO_PI * math.floor((a + PI) / TWO_PI)  # = a mod 2π shifted into [−π, π), up to rounding
    if r >= PI:  # rounding of a huge a: clamp into range
        r -= TWO_PI
    if not -PI <= r < PI:
        r = 0.0 if not -PI <= r - TWO_PI < PI else r - TWO_PI
    return r


@kernel_jit
def clamp_turn(err, max_step):
    """The rotation (rad) toward ``err`` that a robot can make in one step: ``sign(err)·min(|err|, max_step)``."""
    if err > max_step:
        return max_step
    if err < -max_step:
        return -max_step
    return err


@kernel_jit
def refresh_neighbours(xy, nbr, nbr_cnt, nbr_at, reach2, move2):
    """Rebuild every robot's neighbour list if any robot is farther than ``sqrt(move2)`` from where it was at the last build.

    Robot ``i``'s list holds, in increasing index, every robot ``j ≠ i`` within ``sqrt(reach2)
    = 2r + skin`` of it at the build (a Verlet list). Called once per step before anyone
    moves, with ``sqrt(move2) = skin/2 − v·dt``: during the step a robot's proposed centre
    and any other robot's centre are then each within ``skin/2`` of where they were at the
    build, so a pair missing from the lists is more than ``2r`` apart — it cannot overlap.
    ``nbr_at`` NaN (never built) forces a build.
    """
    n = xy.shape[1]
    stale = False
    for i in range(n):
        dx = xy[0, i] - nbr_at[0, i]
        dy = xy[1, i] - nbr_at[1, i]
        if not (dx * dx + dy * dy <= move2):
            stale = True
    if not stale:
        return
    for i in range(n):
        x = xy[0, i]
        y = xy[1, i]
        nbr_at[0, i] = x
        nbr_at[1, i] = y
        c = 0
        for j in range(n):
            dx = xy[0, j] - x
            dy = xy[1, j] - y
            if dx * dx + dy * dy <= reach2 and j != i:
                nbr[i, c] = j
                c += 1
        nbr_cnt[i] = c


@kernel_jit(inline="always")
def overlapping_robot(i, nx, ny, xy, mode, clear2, nbr, nbr_cnt):
    """``(j, d²)`` of the robot closest to the point (nx, ny) among those closer than ``sqrt(clear2)``.

    Only robot ``i``'s neighbours are looked at (:func:`refresh_neighbours`: every robot that
    can be that close is on the list, in increasing index, so ties go to the lowest index as
    in a scan of all robots). Parked robots (``mode == PARKED``) are skipped; ``(-1, clear2)``
    when there is none.
    """
    best = clear2
    jb = -1
    for q in range(nbr_cnt[i]):
        j = nbr[i, q]
        dx = xy[0, j] - nx
        dy = xy[1, j] - ny
        d2 = dx * dx + dy * dy
        if d2 < best and mode[j] != PARKED:
            best = d2
            jb = j
    return jb, best


@kernel_jit(inline="always")
def blocking_obstacle(i, nx, ny, xy, mode, radius, half, nest_radius, nbr, nbr_cnt):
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
    j, d2 = overlapping_robot(i, nx, ny, xy, mode, two_r * two_r, nbr, nbr_cnt)
    if j >= 0:
        p = two_r - math.sqrt(d2)
        if p > pen:
            pen = p
            bearing = math.atan2(xy[1, j] - y, xy[0, j] - x)
    return pen > 0.0, bearing
