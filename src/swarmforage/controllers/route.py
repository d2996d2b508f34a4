"""Route following (``alns``): each robot drives its planned waypoints, then parks (docs/alns.md).

The plan is made in this controller's preparation step (:func:`prepare`), which plans with
ALNS — or fetches the plan from the cache — when no routes are given; it never happens as a
side effect of anything else. Robots use no vision and no sound: they know their targets.
"""

from __future__ import annotations

import logging
from typing import NamedTuple

import numpy as np

from ..config import MOTION_FIELDS
from ..core.jit import kernel_jit
from ..modes import ACQUIRE, GOAL_NEST, HOLD, HOME, PARKED
from .base import Controller, at_home, deliver
from .route_config import RouteConfig

NEST_STOP = -1  # route entry: go to the nest
ROUTE_END = -2  # route entry: plan finished

log = logging.getLogger("swarmforage")


class RouteParams(NamedTuple):
    routes: np.ndarray  # (n, L) int64: target >= 0, NEST_STOP, ROUTE_END


class RouteState(NamedTuple):
    route_pos: np.ndarray  # (n,) int64 index of each robot's next waypoint


def prepare(config, routes=None, progress=None):
    """The ``(n, L)`` waypoint array: ``routes`` if given, else planned (and cached) from the config."""
    if routes is None:
        from ..planning import routes_for

        log.info("route following: planning ALNS routes (or reading them from the plan cache)")
        routes = routes_for(config, progress=progress) if progress is not None else routes_for(config)
    else:  # given routes: out-of-range indices would make the kernel read outside its arrays
        from ..planning.problem import check_routes_for

        routes = check_routes_for(config, routes)
    return np.ascontiguousarray(routes, dtype=np.int64)


def params(config, prepared) -> RouteParams:
    return RouteParams(routes=prepared)


def state(config, cp, n: int, T: int) -> RouteState:
    return RouteState(np.zeros(n, dtype=np.int64))


@kernel_jit(inline="always")
def decide(i, key, st, pr, cs, cp):
    """The next waypoint of robot ``i``'s plan (deliver at nest stops, skip picked targets), then park."""
    routes = cp.routes
    route_pos = cs.route_pos
    mode = st.swarm.mode
    L = routes.shape[1]
    while True:
        w = routes[i, route_pos[i]] if route_pos[i] < L else ROUTE_END
        if w == ROUTE_END:
            mode[i] = PARKED
            return HOLD
        if w == NEST_STOP:
            if at_home(i, st, pr):
                deliver(i, st)
                route_pos[i] += 1
                continue
            mode[i] = HOME
            return GOAL_NEST
        if st.targets.picked[w] != 0:  # taken already (never in a valid plan)
            route_pos[i] += 1
            continue
        mode[i] = ACQUIRE
        return w


@kernel_jit(inline="always")
def picked(i, t, st, pr, cs, cp):
    """A planned target grabbed: on to the next waypoint."""
    cs.route_pos[i] += 1


CONTROLLER = Controller(name="alns", config=RouteConfig, params=params, state=state, decide=decide,
                        picked=picked, prepare=prepare, uses_vision=False, may_abandon=False,
                        label=lambda config: "alns",
                        committed_motion=MOTION_FIELDS, checked=False)
