"""A beacon controller: only robots that see targets broadcast; searchers climb the attraction gradient.

Register and run it::

    swarmforage run --controller examples/controllers/beacon.py:BEACON --json

A robot that sees at least one target broadcasts attraction; everyone else is silent. A
searching robot that hears attraction tumbles with ``p_closer`` while the filtered
attraction intensity rose over the last block (``ΔI_a > 0``: it is getting closer), with
``p_farther`` while it fell, and with ``p_base`` when it heard nothing or no change. The
tumble angle is ``N(180°, tumble_std_deg²)``. Homing and acquiring are the study's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from swarmforage import ConfigError
from swarmforage.controllers.base import Controller, home_or_acquire, tumble
from swarmforage.core.jit import kernel_jit
from swarmforage.modes import ATTRACTION, DRIVE, PARKED, SEARCH, SILENT


def _probability(name, value):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0.0 <= value <= 1.0:
        raise ConfigError(f"controller.{name}", value, "must be a probability in [0, 1]")


@dataclass(frozen=True)
class BeaconConfig:
    """The ``controller`` section of the beacon controller (probabilities per 25 ms step)."""

    kind: str = "beacon"
    p_base: float = 0.0025
    p_closer: float = 0.0005
    p_farther: float = 0.05
    tumble_std_deg: float = 90.0

    def __post_init__(self):
        for name in ("p_base", "p_closer", "p_farther"):
            _probability(name, getattr(self, name))
        if isinstance(self.tumble_std_deg, bool) or not isinstance(self.tumble_std_deg, (int, float)) \
                or not 0.0 <= self.tumble_std_deg <= 3600.0:
            raise ConfigError("controller.tumble_std_deg", self.tumble_std_deg, "must be in [0, 3600] degrees")


class BeaconParams(NamedTuple):
    p_base: float
    p_closer: float
    p_farther: float
    mu: float  # rad
    sigma: float  # rad


def params(config, prepared=None) -> BeaconParams:
    c = config.controller
    return BeaconParams(c.p_base, c.p_closer, c.p_farther, math.pi, math.radians(c.tumble_std_deg))


@kernel_jit(inline="always")
def broadcast(i, st, pr, cs, cp):
    """Attraction from every robot that sees a target (parked robots are silent)."""
    if st.senses.seen_cnt[i] > 0 and st.swarm.mode[i] != PARKED:
        return ATTRACTION
    return SILENT


@kernel_jit(inline="always")
def decide(i, k_step, st, pr, cs, cp):
    """Home or acquire as in the study; else tumble with the probability the attraction gradient sets."""
    goal = home_or_acquire(i, st, pr, False)
    if goal != DRIVE:
        return goal
    st.swarm.mode[i] = SEARCH
    st.swarm.aiming[i] = False
    p = cp.p_base
    if st.senses.cnt[1, i] > 0:
        d = st.senses.dI[1, i]
        if d > 0.0:
            p = cp.p_closer
        elif d < 0.0:
            p = cp.p_farther
    return tumble(i, k_step, p, cp.mu, cp.sigma, st, pr)


BEACON = Controller(name="beacon", config=BeaconConfig, params=params, decide=decide, broadcast=broadcast,
                    uses_sound=True)
