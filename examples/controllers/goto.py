"""Go to a point: every robot heads for (x, y) and parks when it is there — the GOAL_POINT decision in one file.

Register and run it::

    swarmforage run --controller examples/controllers/goto.py:GOTO --set controller.x=10 --set controller.y=-5 --json

``decide`` returns ``go_to(i, x, y, st)`` (the engine steers with its own turning rules: turn
in place while the bearing error exceeds the turn threshold, else drive and correct by at most
``ω·dt`` a step) until the robot's centre is within ``radius`` m of the point; then it parks
(``modes.PARKED``: it takes no further part, and other robots drive through it). It neither
looks nor broadcasts, so nothing is ever picked: a run lasts ``run.max_time``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from swarmforage import ConfigError
from swarmforage.controllers.base import Controller, go_to, near
from swarmforage.core.jit import kernel_jit
from swarmforage.modes import HOLD, PARKED, SEARCH


@dataclass(frozen=True)
class GoToConfig:
    """The ``controller`` section: the point (m, arena coordinates, nest at the origin) and the arrival radius."""

    kind: str = "goto"
    x: float = 10.0  # m
    y: float = 10.0  # m
    radius: float = 0.3  # m; parked once the centre is this close

    def __post_init__(self):
        for name in ("x", "y", "radius"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ConfigError(f"controller.{name}", value, "must be a finite number (m)")
        if self.radius < 0.0:
            raise ConfigError("controller.radius", self.radius, "must be >= 0 m")


class GoToParams(NamedTuple):
    x: float  # m
    y: float  # m
    radius: float  # m


def params(config, prepared=None) -> GoToParams:
    c = config.controller
    return GoToParams(float(c.x), float(c.y), float(c.radius))


@kernel_jit(inline="always")
def decide(i, key, st, pr, cs, cp):
    """Park within ``radius`` of the point, else head for it (``GOAL_POINT``)."""
    if near(i, cp.x, cp.y, cp.radius, st):
        st.swarm.mode[i] = PARKED
        return HOLD
    st.swarm.mode[i] = SEARCH
    return go_to(i, cp.x, cp.y, st)


GOTO = Controller(name="goto", config=GoToConfig, params=params, decide=decide, uses_vision=False)
