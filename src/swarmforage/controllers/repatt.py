"""RepAtt (Algorithm 1 of the study): who broadcasts, and the tumble probability from the signals (SPEC §4–5)."""

from __future__ import annotations

from ..engine.jit import kernel_jit

# Mode codes shared with the kernel (= indices of result.STATE_NAMES).
SEARCH, ACQUIRE, HOME, AVOID, PICK, PARKED = 0, 1, 2, 3, 4, 5
SILENT, REPULSION, ATTRACTION = 0, 1, 2
RULE_PAPER, RULE_ORIGINAL = 0, 1


@kernel_jit
def broadcast_signal(rule, mode, avoid_from, found, cap_left):
    """Signal a robot broadcasts this step: 0 silent, 1 repulsion, 2 attraction.

    Paper: searching with ``found == 0`` → repulsion; ``found > cap_left`` → attraction,
    except homing and avoiding robots, which are silent. Original: repulsion from every robot
    in the searching state with nothing seen (also while it avoids an obstacle met while
    searching, or stands picking); attraction from every robot with ``found > cap_left``,
    homing robots included. ``found == 0`` and ``found > cap_left ≥ 0`` exclude each other.
    """
    if rule == RULE_PAPER:
        if mode == HOME or mode == AVOID or mode == PARKED:
            return SILENT
        if mode == SEARCH and found == 0:
            return REPULSION
        if found > cap_left:
            return ATTRACTION
        return SILENT
    if mode == PARKED:
        return SILENT
    if found == 0 and (mode == SEARCH or mode == PICK or (mode == AVOID and avoid_from == SEARCH)):
        return REPULSION
    if found > cap_left:
        return ATTRACTION
    return SILENT


@kernel_jit
def tumble_probability(p_b, dI_r, dI_a, heard_r, heard_a, a_m, a_d, r_m, r_d):
    """``P_t = min(1, P_b·G_r·G_a)`` (Algorithm 1).

    ``ΔI_r > 0 → G_r = r_m``, ``ΔI_r < 0 → G_r = 1/r_d``; ``ΔI_a > 0 → G_a = 1/a_d``,
    ``ΔI_a < 0 → G_a = a_m``; a signal nobody broadcasts (``heard_k`` false) leaves its gain 1.
    """
    g_r = 1.0
    g_a = 1.0
    if heard_r:
        if dI_r > 0.0:
            g_r = r_m
        elif dI_r < 0.0:
            g_r = 1.0 / r_d
    if heard_a:
        if dI_a > 0.0:
            g_a = 1.0 / a_d
        elif dI_a < 0.0:
            g_a = a_m
    p = p_b * g_r * g_a
    return 1.0 if p > 1.0 else p
