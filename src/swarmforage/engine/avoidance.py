"""Obstacle avoidance after a bump (Algorithm 1, step 1)."""

from __future__ import annotations

import math

from ..core.jit import kernel_jit

_DEG = math.pi / 180.0


@kernel_jit
def avoidance_turn(rel_bearing, u_side, u_angle):
    """Turn (rad, + = left) for an obstacle at ``rel_bearing`` (rad, relative to the heading, + = left).

    Right (−90°…−30°) → 45° left; left (30°…90°) → 45° right; in front (within ±30°) →
    a uniform angle in [90°, 180°] to a uniformly chosen side.
    """
    if rel_bearing < -30.0 * _DEG:
        return 45.0 * _DEG
    if rel_bearing > 30.0 * _DEG:
        return -45.0 * _DEG
    angle = (90.0 + 90.0 * u_angle) * _DEG
    return angle if u_side < 0.5 else -angle
