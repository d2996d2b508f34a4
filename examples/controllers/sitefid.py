"""Site fidelity: a robot remembers where it picked a target and, after delivering, drives back there.

Register and run it::

    swarmforage run --controller examples/controllers/sitefid.py:SITEFID --json
    swarmforage run --controller examples/controllers/sitefid.py:SITEFID --set controller.forget_prob=0.2

Searching, homing and acquiring are Random Walk's (:func:`home_or_acquire`, :func:`tumble` with
``P_b = base_tumble`` per step). On top of it, through the controller interface's events:

- ``picked``: the robot remembers the picked target's position as its *site*;
- ``delivered``: after a delivery (the engine calls it when ``decide`` delivered), a robot
  with a site sets out for it;
- ``decide``: while set out, it heads for the site (``GOAL_POINT``, with the engine's turning
  rules) — still acquiring any target it sees on the way — until its centre is within
  ``arrive_radius`` of it; then it searches there as Random Walk does;
- ``bumped``: at each bump on the way it forgets the site with probability ``forget_prob``
  (a draw of its own in the bump hook: ``hook_key``, index range ``DRAWS_BUMPED``).

Its state (``site_x``, ``site_y``, ``going``) is visible read-only as
``Simulation.controller_views``. It broadcasts nothing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from swarmforage import ConfigError
from swarmforage.controllers.base import (DRAWS_BUMPED, Controller, go_to, home_or_acquire, hook_key, near,
                                          tumble)
from swarmforage.core import rng
from swarmforage.core.jit import kernel_jit
from swarmforage.modes import DRIVE, SEARCH


def _number(name, value, lo, hi):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not lo <= value <= hi:
        raise ConfigError(f"controller.{name}", value, f"must be a number in [{lo}, {hi}]")


@dataclass(frozen=True)
class SiteFidelityConfig:
    """The ``controller`` section of site fidelity (probabilities per 25 ms step or per bump)."""

    kind: str = "sitefid"
    base_tumble: float = 0.0025  # P_b per step while searching
    tumble_mean_deg: float = 180.0
    tumble_std_deg: float = 90.0
    arrive_radius: float = 0.5  # m; at the site once the centre is this close
    forget_prob: float = 0.0  # probability of forgetting the site at each bump on the way

    def __post_init__(self):
        _number("base_tumble", self.base_tumble, 0.0, 1.0)
        _number("forget_prob", self.forget_prob, 0.0, 1.0)
        _number("tumble_mean_deg", self.tumble_mean_deg, -360.0, 360.0)
        _number("tumble_std_deg", self.tumble_std_deg, 0.0, 3600.0)
        _number("arrive_radius", self.arrive_radius, 0.05, 50.0)


class SiteFidelityParams(NamedTuple):
    p_b: float
    tumble_mu: float  # rad
    tumble_sigma: float  # rad
    arrive_radius: float  # m
    forget_p: float


class SiteFidelityState(NamedTuple):
    site_x: np.ndarray  # (n,) m, where the robot last picked a target (NaN: no site)
    site_y: np.ndarray  # (n,) m
    going: np.ndarray  # (n,) int64, 1 while it heads back to its site


def params(config, prepared=None) -> SiteFidelityParams:
    c = config.controller
    return SiteFidelityParams(c.base_tumble, math.radians(c.tumble_mean_deg), math.radians(c.tumble_std_deg),
                              c.arrive_radius, c.forget_prob)


def state(config, cp, n, T) -> SiteFidelityState:
    return SiteFidelityState(np.full(n, np.nan), np.full(n, np.nan), np.zeros(n, dtype=np.int64))


@kernel_jit(inline="always")
def decide(i, key, st, pr, cs, cp):
    """Home or acquire as the study does; else back to the site while set out; else Random Walk's search."""
    goal = home_or_acquire(i, st, pr, False)
    if goal != DRIVE:
        return goal
    st.swarm.mode[i] = SEARCH
    if cs.going[i] != 0:
        x = cs.site_x[i]
        y = cs.site_y[i]
        if not near(i, x, y, cp.arrive_radius, st):
            return go_to(i, x, y, st)  # aiming stays the engine's: it pauses once per turn toward the site
        cs.going[i] = 0  # arrived: search here
    st.swarm.aiming[i] = False
    return tumble(i, key, cp.p_b, cp.tumble_mu, cp.tumble_sigma, st, pr)


@kernel_jit(inline="always")
def picked(i, t, st, pr, cs, cp):
    """Remember where target ``t`` was as the site."""
    cs.site_x[i] = pr.world.targets[t, 0]
    cs.site_y[i] = pr.world.targets[t, 1]


@kernel_jit(inline="always")
def delivered(i, count, st, pr, cs, cp):
    """Set out for the site after a delivery (if there is one)."""
    if cs.site_x[i] == cs.site_x[i]:  # not NaN
        cs.going[i] = 1


@kernel_jit(inline="always")
def bumped(i, rel, st, pr, cs, cp):
    """On the way to the site, forget it with probability ``forget_p`` per bump."""
    if cs.going[i] != 0 and rng.uniform(hook_key(i, st, pr), rng.CONTROLLER, DRAWS_BUMPED) < cp.forget_p:
        cs.going[i] = 0
        cs.site_x[i] = math.nan
        cs.site_y[i] = math.nan


SITEFID = Controller(name="sitefid", config=SiteFidelityConfig, params=params, state=state, decide=decide,
                     picked=picked, delivered=delivered, bumped=bumped)
