"""Random Walk (SPEC §5): RepAtt with all gains 1 — silent, tumbling with the base probability ``P_b``.

It computes no sound: nobody broadcasts, so the signals could not change a decision.
"""

from __future__ import annotations

from ..config import ControllerConfig
from ..core.jit import kernel_jit
from ..modes import SEARCH
from .base import Controller, home_or_acquire, tumble
from .repatt import params, state


@kernel_jit(inline="always")
def decide(i, k_step, st, pr, cs, cp):
    """Home, acquire, or search tumbling with ``P_b`` (Algorithm 1 with G_r = G_a = 1)."""
    goal = home_or_acquire(i, st, pr, cp.home_none_left)
    if goal != -3:  # modes.DRIVE: searching
        return goal
    st.swarm.mode[i] = SEARCH
    st.swarm.aiming[i] = False
    cs.p_t[i] = cp.p_b
    return tumble(i, k_step, cp.p_b, cp.tumble_mu, cp.tumble_sigma, st, pr)


CONTROLLER = Controller(name="rw", config=ControllerConfig, params=params, state=state, decide=decide,
                        label=lambda config: "rw")
