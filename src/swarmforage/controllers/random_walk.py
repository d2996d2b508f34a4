"""Random Walk (SPEC §5): RepAtt with all gains 1 — silent, tumbling with the base probability ``P_b``.

It computes no sound: nobody broadcasts, so the signals could not change a decision. Its
config is :class:`~swarmforage.config.RandomWalkConfig`, its own fields only.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..config import MOTION_FIELDS
from ..core.jit import kernel_jit
from ..modes import SEARCH
from .base import Controller, home_or_acquire, tumble
from .repatt import TumbleState
from .random_walk_config import RandomWalkConfig


class RandomWalkParams(NamedTuple):
    p_b: float  # P_b per step
    tumble_mu: float  # rad
    tumble_sigma: float  # rad
    home_none_left: bool


def params(config, prepared=None) -> RandomWalkParams:
    c = config.controller
    return RandomWalkParams(p_b=c.base_tumble, tumble_mu=math.radians(c.tumble_mean_deg),
                            tumble_sigma=math.radians(c.tumble_std_deg), home_none_left=c.home_when_none_left)


def state(config, cp, n: int, T: int) -> TumbleState:
    return TumbleState(np.full(n, cp.p_b))


@kernel_jit(inline="always")
def decide(i, key, st, pr, cs, cp):
    """Home, acquire, or search tumbling with ``P_b`` (Algorithm 1 with G_r = G_a = 1)."""
    goal = home_or_acquire(i, st, pr, cp.home_none_left)
    if goal != -3:  # modes.DRIVE: searching
        return goal
    st.swarm.mode[i] = SEARCH
    st.swarm.aiming[i] = False
    cs.p_t[i] = cp.p_b
    return tumble(i, key, cp.p_b, cp.tumble_mu, cp.tumble_sigma, st, pr)


CONTROLLER = Controller(name="rw", config=RandomWalkConfig, params=params, state=state, decide=decide,
                        label=lambda config: "rw",
                        committed_motion=MOTION_FIELDS, checked=False)
