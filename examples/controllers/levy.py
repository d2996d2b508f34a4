"""A Lévy walk: searching robots drive straight runs of power-law length, then turn to a uniform heading.

Register and run it::

    swarmforage run --controller examples/controllers/levy.py:LEVY --json

Run lengths follow a Pareto law truncated at ``max_step``:
``l = min_step · u^(−1/(mu − 1))`` for ``u ~ U(0, 1]``, kept below ``max_step`` (m), so
``P(l > x) = (x / min_step)^(1 − mu)``; ``mu`` near 1 gives long ballistic runs, ``mu = 3``
is close to Brownian motion. At the end of a run the robot turns (in place, committed) by
``U(−π, π)``. Homing and acquiring are the study's (:func:`home_or_acquire`). It broadcasts
nothing and listens to nothing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from swarmforage import ConfigError
from swarmforage.controllers.base import Controller, commit_turn, home_or_acquire
from swarmforage.core import rng
from swarmforage.core.jit import kernel_jit
from swarmforage.modes import DRIVE, HOLD, SEARCH


@dataclass(frozen=True)
class LevyConfig:
    """The ``controller`` section of a Lévy walk."""

    kind: str = "levy"
    mu: float = 2.0  # Lévy exponent, 1 < mu <= 3
    min_step: float = 0.5  # m, shortest run
    max_step: float = 50.0  # m, longest run
    home_when_none_left: bool = False

    def __post_init__(self):
        if isinstance(self.mu, bool) or not isinstance(self.mu, (int, float)) or not 1.0 < self.mu <= 3.0:
            raise ConfigError("controller.mu", self.mu, "must be a number in (1, 3]")
        if isinstance(self.min_step, bool) or not isinstance(self.min_step, (int, float)) or not self.min_step > 0:
            raise ConfigError("controller.min_step", self.min_step, "must be a length > 0 (m)")
        if isinstance(self.max_step, bool) or not isinstance(self.max_step, (int, float)) \
                or not self.max_step >= self.min_step:
            raise ConfigError("controller.max_step", self.max_step, f"must be a length >= min_step = {self.min_step}")
        if not isinstance(self.home_when_none_left, bool):
            raise ConfigError("controller.home_when_none_left", self.home_when_none_left, "must be true or false")


class LevyParams(NamedTuple):
    inv_shape: float  # 1 / (mu - 1)
    min_step: float  # m
    max_step: float  # m
    home_none_left: bool


class LevyState(NamedTuple):
    run_left: np.ndarray  # (n,) m still to drive on the current run


def params(config, prepared=None) -> LevyParams:
    c = config.controller
    return LevyParams(1.0 / (c.mu - 1.0), float(c.min_step), float(c.max_step), c.home_when_none_left)


def state(config, cp, n, T) -> LevyState:
    return LevyState(np.zeros(n))  # 0: every robot starts with a new run


@kernel_jit(inline="always")
def decide(i, k_step, st, pr, cs, cp):
    """Home or acquire as in the study; else go on with the current run, or start a new one."""
    goal = home_or_acquire(i, st, pr, cp.home_none_left)
    if goal != DRIVE:
        return goal
    st.swarm.mode[i] = SEARCH
    st.swarm.aiming[i] = False
    if cs.run_left[i] > 0.0:
        cs.run_left[i] -= pr.world.step_len
        return DRIVE
    kr = rng.robot_key(k_step, i)
    u = 1.0 - rng.uniform(kr, rng.CONTROLLER, 0)  # (0, 1]
    length = cp.min_step * u ** (-cp.inv_shape)
    cs.run_left[i] = length if length < cp.max_step else cp.max_step
    commit_turn(i, math.pi * (2.0 * rng.uniform(kr, rng.CONTROLLER, 1) - 1.0), st, pr)
    return HOLD


LEVY = Controller(name="levy", config=LevyConfig, params=params, state=state, decide=decide)
