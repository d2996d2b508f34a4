"""RepAtt (Algorithm 1 of the study): who broadcasts, and the tumble probability from the signals (SPEC §4–5).

The controller ``repatt``: searching robots broadcast repulsion, robots that see more targets
than they can carry broadcast attraction; a searching robot tumbles with
``P_t = min(1, P_b·G_r·G_a)``, the gains chosen by the sign of each filtered intensity's last
change. Homing and acquiring are :func:`~swarmforage.controllers.base.home_or_acquire`.
Its config is :class:`~swarmforage.config.RepAttConfig`, its own fields only.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..config import MOTION_FIELDS
from ..core.jit import kernel_jit
from ..modes import ATTRACTION, AVOID, HOME, PARKED, PICK, REPULSION, SEARCH, SILENT
from .base import Controller, home_or_acquire, tumble
from .repatt_config import RepAttConfig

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


class RepAttParams(NamedTuple):
    a_m: float
    a_d: float
    r_m: float
    r_d: float
    p_b: float  # P_b per step
    tumble_mu: float  # rad
    tumble_sigma: float  # rad
    bcast_rule: int  # RULE_PAPER or RULE_ORIGINAL
    home_none_left: bool


class TumbleState(NamedTuple):
    p_t: np.ndarray  # (n,) the tumble probability of each robot's last search step


def params(config, prepared=None) -> RepAttParams:
    c = config.controller
    return RepAttParams(a_m=c.a_m, a_d=c.a_d, r_m=c.r_m, r_d=c.r_d, p_b=c.base_tumble,
                        tumble_mu=math.radians(c.tumble_mean_deg), tumble_sigma=math.radians(c.tumble_std_deg),
                        bcast_rule=RULE_PAPER if c.broadcast_rule == "paper" else RULE_ORIGINAL,
                        home_none_left=c.home_when_none_left)


def state(config, cp, n: int, T: int) -> TumbleState:
    return TumbleState(np.full(n, cp.p_b))


@kernel_jit(inline="always")
def broadcast(i, st, pr, cs, cp):
    """:func:`broadcast_signal` of robot ``i``."""
    sw = st.swarm
    return broadcast_signal(cp.bcast_rule, sw.mode[i], sw.avoid_from[i], st.senses.seen_cnt[i],
                            pr.world.capacity - sw.carried[i])


@kernel_jit(inline="always")
def decide(i, key, st, pr, cs, cp):
    """Home, acquire, or search with the RepAtt tumble probability (Algorithm 1)."""
    goal = home_or_acquire(i, st, pr, cp.home_none_left)
    if goal != -3:  # modes.DRIVE: searching
        return goal
    st.swarm.mode[i] = SEARCH
    st.swarm.aiming[i] = False
    se = st.senses
    p_t = tumble_probability(cp.p_b, se.dI[0, i], se.dI[1, i], se.cnt[0, i] > 0, se.cnt[1, i] > 0, cp.a_m, cp.a_d,
                             cp.r_m, cp.r_d)
    cs.p_t[i] = p_t
    return tumble(i, key, p_t, cp.tumble_mu, cp.tumble_sigma, st, pr)


def label(config) -> str:
    return f"repatt {config.controller.gains} {config.comm.notation}"


CONTROLLER = Controller(name="repatt", config=RepAttConfig, params=params, state=state, decide=decide,
                        broadcast=broadcast, uses_sound=True, label=label,
                        committed_motion=MOTION_FIELDS, checked=False)
