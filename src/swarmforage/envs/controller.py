"""The controller the environments run: each robot moves and signals by its action, or by the scripted controller it wraps.

:func:`agent_controller(base)` builds a :class:`~swarmforage.controllers.base.Controller`
around a registered one (``rw``, ``repatt``, …) through the ordinary controller door
(docs/extending.md): robots marked ``learner`` take their motion and signal from the
arrays :class:`AgentState` that the environment writes from Python before each step; the
others call the wrapped controller's own compiled functions with its own state and
parameters, so they behave exactly as in :func:`swarmforage.simulate`.

Motions (what a learner's ``decide`` does when it decides, i.e. has no committed motion):

``KEEP``     search: drive one step straight ahead on the current heading;
``TUMBLE``   search: tumble now — a turn of ``θ = wrap(μ + σ·z)``, ``z`` the run's own normal
             draw ``rng.normal(robot_key(step_key(seed, k), i), TUMBLE, 1)`` (the draw RepAtt's
             tumble uses); a turn above the turn threshold is committed in place (SPEC §5 step 5);
``TARGET``   acquire: head for the nearest target it sees (and pick it in reach); ``KEEP`` if it
             sees none or its load is full (capacity);
``HOME``     home: head for the nest; inside the home radius, drop the load (delivered), turn
             180° and search again (SPEC §5 step 2); ``KEEP`` if it carries nothing.

Signals: ``SILENT``/``REPULSION``/``ATTRACTION`` (:mod:`swarmforage.modes`), or
``SCRIPTED`` (−1) for the wrapped controller's broadcast rule.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from ..controllers.base import Controller, at_home, commit_turn, deliver, nearest_seen, tumble
from ..core.jit import kernel_jit
from ..modes import ACQUIRE, DRIVE, GOAL_NEST, HOLD, HOME, PARKED, SEARCH, SILENT

__all__ = ["KEEP", "TUMBLE", "TARGET", "GO_HOME", "MOTION_NAMES", "SCRIPTED", "AgentParams", "AgentState",
           "agent_controller", "act_on"]

KEEP, TUMBLE, TARGET, GO_HOME = 0, 1, 2, 3
MOTION_NAMES = ("keep", "tumble", "target", "home")
SCRIPTED = -1  # signal: the wrapped controller's own broadcast rule


class AgentParams(NamedTuple):
    base: Any  # the wrapped controller's parameters
    tumble_mu: float  # rad, mean tumble angle
    tumble_sigma: float  # rad, its standard deviation


class AgentState(NamedTuple):
    base: Any  # the wrapped controller's state
    learner: np.ndarray  # (n,) bool: robot i acts by motion[i] / signal[i]
    motion: np.ndarray  # (n,) int64, KEEP / TUMBLE / TARGET / GO_HOME for the next decision
    signal: np.ndarray  # (n,) int64, SILENT / REPULSION / ATTRACTION for the next broadcasts, or SCRIPTED
    held: np.ndarray  # (n,) int64, simulation steps the current motion has run (decision-level stepping)


@kernel_jit(inline="always")
def act_on(i, k_step, motion, st, pr, mu, sigma):
    """Robot ``i``'s decision for ``motion`` (module docstring); returns the engine's goal code."""
    sw = st.swarm
    if motion == GO_HOME and sw.carried[i] > 0:
        if at_home(i, st, pr):  # as home_or_acquire: drop everything, turn 180°, search again
            deliver(i, st)
            sw.mode[i] = SEARCH
            sw.aiming[i] = False
            commit_turn(i, math.pi, st, pr)
            return HOLD
        sw.mode[i] = HOME
        return GOAL_NEST
    if motion == TARGET and st.senses.seen_cnt[i] > 0 and sw.carried[i] < pr.world.capacity:
        sw.mode[i] = ACQUIRE
        return nearest_seen(i, st, pr)
    sw.mode[i] = SEARCH
    sw.aiming[i] = False
    if motion == TUMBLE:
        return tumble(i, k_step, 1.0, mu, sigma, st, pr)  # u < 1 always: tumble, angle from the run's draw
    return DRIVE


_BUILT: dict[tuple, Controller] = {}


def agent_controller(base: Controller) -> Controller:
    """The controller of :mod:`swarmforage.envs` wrapping ``base`` (built once per process and base)."""
    key = (base.name, base.identity)
    if key not in _BUILT:
        _BUILT[key] = _build(base)
    return _BUILT[key]


def _build(base: Controller) -> Controller:
    base_decide = base.decide
    base_broadcast = base.broadcast
    base_picked = base.picked

    def decide(i, k_step, st, pr, cs, cp):
        if cs.learner[i]:
            return act_on(i, k_step, cs.motion[i], st, pr, cp.tumble_mu, cp.tumble_sigma)
        return base_decide(i, k_step, st, pr, cs.base, cp.base)

    def broadcast(i, st, pr, cs, cp):
        s = cs.signal[i]
        if cs.learner[i] and s != SCRIPTED:
            return SILENT if st.swarm.mode[i] == PARKED else s
        return base_broadcast(i, st, pr, cs.base, cp.base)

    def picked(i, t, st, pr, cs, cp):
        if not cs.learner[i]:
            base_picked(i, t, st, pr, cs.base, cp.base)

    tag = f"{base.name}_{base.identity}"
    for fn in (decide, broadcast, picked):  # numba's disk cache names its index files after these
        fn.__qualname__ = f"agents_{tag}.{fn.__name__}"
    compiled = {fn.__name__: kernel_jit(fn, inline="always", label=f"envs.{fn.__name__}[{tag}]")
                for fn in (decide, broadcast, picked)}

    def params(config, prepared=None) -> AgentParams:
        c = config.controller
        # RepAtt's tumble angle (SPEC §5: θ ~ N(180°, 90°)) unless the section sets its own
        mu = math.radians(getattr(c, "tumble_mean_deg", 180.0))
        sigma = math.radians(getattr(c, "tumble_std_deg", 90.0))
        return AgentParams(base.params(config, prepared), mu, sigma)

    def state(config, cp, n: int, T: int) -> AgentState:
        return AgentState(base.state(config, cp.base, n, T), np.zeros(n, dtype=np.bool_),
                          np.zeros(n, dtype=np.int64), np.full(n, SCRIPTED, dtype=np.int64),
                          np.zeros(n, dtype=np.int64))

    return Controller(name=f"agents-{base.name}", config=base.config, params=params, state=state,
                      decide=compiled["decide"], broadcast=compiled["broadcast"], picked=compiled["picked"],
                      prepare=base.prepare, uses_sound=True, uses_vision=True, may_abandon=base.may_abandon,
                      label=base.label)
