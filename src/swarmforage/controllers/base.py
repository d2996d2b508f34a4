"""The controller interface: what a controller provides, and the compiled helpers it may call.

A controller is a :class:`Controller` record registered by name
(:func:`swarmforage.controllers.register_controller`). The engine calls three compiled
functions of it, each with the same arguments — robot ``i``, then the engine's records
``st`` (:class:`~swarmforage.engine.state.State`) and ``pr``
(:class:`~swarmforage.engine.state.Params`), then the controller's own ``cs`` (per-robot
state, a NamedTuple of arrays) and ``cp`` (parameters, a NamedTuple of numbers/arrays):

``broadcast(i, st, pr, cs, cp) -> int``
    the signal robot ``i`` broadcasts this step (``modes.SILENT``, ``REPULSION`` or
    ``ATTRACTION``); called for every robot, before anyone acts, only if ``uses_sound``.
``decide(i, k_step, st, pr, cs, cp) -> int``
    for a robot that has no committed motion left (no pick stop, pause, turn or escape run):
    a target index ``t >= 0`` (head for it and grab it in reach), ``modes.GOAL_NEST``,
    ``modes.DRIVE`` (one step straight ahead on the current heading) or ``modes.HOLD``
    (nothing more this step). It sets ``st.swarm.mode[i]`` to the mode it is in and may
    change the heading, commit a turn (:func:`commit_turn`), deliver (:func:`deliver`) and
    write its own ``cs``. ``k_step`` keys its random draws: ``rng.robot_key(k_step, i)``
    (:mod:`swarmforage.core.rng`).
``picked(i, t, st, pr, cs, cp) -> None``
    robot ``i`` has just grabbed target ``t``.

Everything else — sensing, the sound sums and filter, the pick stop, turning, driving,
collisions, avoidance — is the engine's. All three functions are compiled with
``kernel_jit(inline="always")`` (numba, no reference counting: they must not allocate).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable, NamedTuple

import numpy as np

from ..core import rng
from ..core.jit import CompiledIdentities, digest, kernel_jit
from ..modes import ACQUIRE, DRIVE, GOAL_NEST, HOLD, HOME, SEARCH, SILENT
from ..engine.motion import wrap
from ..engine.state import DELIVERED, PICKED

__all__ = ["Controller", "NoState", "no_state", "silent", "nothing_on_pick", "at_home", "deliver", "commit_turn",
           "nearest_seen", "home_or_acquire", "tumble"]


class NoState(NamedTuple):
    """The per-robot state of a controller that keeps none."""

    unused: np.ndarray  # (1,)


def no_state(config, cp, n: int, T: int) -> NoState:
    return NoState(np.zeros(1))


@dataclass(frozen=True)
class Controller(CompiledIdentities):
    """A controller as the engine sees it.

    Attributes
    ----------
    name : registry name (the ``controller.kind`` of a configuration).
    config : its frozen config dataclass; a field ``kind`` whose default is ``name``, then its
        own fields, validated in ``__post_init__`` with :class:`~swarmforage.config.ConfigError`.
    params : ``params(config: SimConfig, prepared) -> cp`` (a NamedTuple the compiled functions read).
    decide, broadcast, picked : the compiled functions (module docstring).
    state : ``state(config, cp, n, T) -> cs``, its initial per-robot state (default: none).
    prepare : ``prepare(config, **options) -> prepared`` run once before a simulation (e.g.
        the route planner of route following); ``None`` for nothing.
    uses_sound : the engine computes broadcasts, sound sums and the filter only if true.
    uses_vision : the engine updates the seen sets only if true.
    may_abandon : an acquiring robot may give up its target after a bump (original profile).
    committed_motion : the fields of its config section that set the engine's committed motions
        (of ``config.MOTION_FIELDS``: ``pick_time``, ``escape_min``, ``escape_max``, ``escape_run``,
        ``abandon_prob``); the others keep :class:`~swarmforage.config.CommittedMotionConfig`'s
        defaults for the profile. The built-ins name all five; default: none.
    label : ``label(config) -> str``, a short human label (default: the name).
    """

    name: str
    config: type
    params: Callable[..., Any]
    decide: Any
    broadcast: Any = None
    picked: Any = None
    state: Callable[..., Any] = no_state
    prepare: Callable[..., Any] | None = None
    uses_sound: bool = False
    uses_vision: bool = True
    may_abandon: bool = True
    committed_motion: tuple[str, ...] = ()
    label: Callable[..., str] | None = None
    source: str | None = field(default=None, compare=False)  # "path.py:NAME" or "module:NAME" it was loaded from

    def __post_init__(self):
        if self.broadcast is None:
            object.__setattr__(self, "broadcast", silent)
        if self.picked is None:
            object.__setattr__(self, "picked", nothing_on_pick)

    def _identity(self, of: Callable[..., str]) -> str:
        """A digest of the compiled functions' identities (by ``of``) and the flags: two equal
        ``identity`` values compile to the same engine (:class:`~swarmforage.core.jit.CompiledIdentities`)."""
        parts = [of(self.decide, self.broadcast, self.picked)]
        parts += [str(self.uses_sound), str(self.uses_vision), str(self.may_abandon)]
        return digest("|".join(parts))


@kernel_jit(inline="always")
def silent(i, st, pr, cs, cp):
    """Broadcast nothing."""
    return SILENT


@kernel_jit(inline="always")
def nothing_on_pick(i, t, st, pr, cs, cp):
    """Do nothing after a pick."""
    return None


# --------------------------------------------------------------------------- helpers for controllers
@kernel_jit(inline="always")
def at_home(i, st, pr):
    """Whether robot ``i``'s centre is within the home radius of the nest (at the origin)."""
    x = st.swarm.xy[0, i]
    y = st.swarm.xy[1, i]
    return x * x + y * y <= pr.world.home_radius * pr.world.home_radius


@kernel_jit(inline="always")
def deliver(i, st):
    """Robot ``i`` drops everything it carries at the nest (counted as delivered)."""
    st.tallies.counters[DELIVERED] += st.swarm.carried[i]
    st.swarm.carried[i] = 0


@kernel_jit(inline="always")
def commit_turn(i, angle, st, pr):
    """Commit robot ``i`` to an in-place turn of ``angle`` rad (+ = left), after the profile's pause."""
    st.swarm.turn_left[i] = angle
    if pr.world.pause_steps > 0:
        st.swarm.pause_left[i] = pr.world.pause_steps


@kernel_jit(inline="always")
def nearest_seen(i, st, pr):
    """Index of the nearest target in robot ``i``'s seen set (−1 if it sees none)."""
    xy = st.swarm.xy
    targets = pr.world.targets
    seen_list = st.senses.seen_list
    best = 1e300
    tb = -1
    x = xy[0, i]
    y = xy[1, i]
    for q in range(st.senses.seen_cnt[i]):
        t = seen_list[i, q]
        dx = targets[t, 0] - x
        dy = targets[t, 1] - y
        d2 = dx * dx + dy * dy
        if d2 < best:
            best = d2
            tb = t
    return tb


@kernel_jit(inline="always")
def home_or_acquire(i, st, pr, home_none_left):
    """Algorithm 1 steps 2 and 4: home when full (or, with ``home_none_left``, loaded and nothing left), else the nearest seen target.

    At home: deliver, turn 180° and search again (``HOLD``). Returns ``GOAL_NEST``, a target,
    ``HOLD``, or ``DRIVE`` when the robot is searching (the caller then decides about tumbling).
    """
    sw = st.swarm
    mode = sw.mode
    carried = sw.carried
    m = mode[i]
    if m != HOME and (carried[i] >= pr.world.capacity or (
            home_none_left and carried[i] > 0 and st.tallies.counters[PICKED] == pr.world.T)):
        m = HOME
    if m == HOME:
        if at_home(i, st, pr):
            deliver(i, st)  # drop everything, turn 180°, search again
            mode[i] = SEARCH
            sw.aiming[i] = False
            commit_turn(i, math.pi, st, pr)
            return HOLD
        mode[i] = HOME
        return GOAL_NEST
    if st.senses.seen_cnt[i] > 0:
        mode[i] = ACQUIRE
        return nearest_seen(i, st, pr)
    return DRIVE


@kernel_jit(inline="always")
def tumble(i, k_step, p_t, mu, sigma, st, pr):
    """A searching robot tumbles with probability ``p_t``: a turn of ``N(mu, sigma²)`` rad, wrapped.

    A turn larger than the turn threshold is committed (in place, ``HOLD``); a smaller one
    changes the heading at once and the robot drives on (``DRIVE``). Draws: ``TUMBLE`` 0
    (whether) and normal 1 (the angle) under robot ``i``'s key.
    """
    kr = rng.robot_key(k_step, i)
    if rng.uniform(kr, rng.TUMBLE, 0) < p_t:
        delta = wrap(mu + sigma * rng.normal(kr, rng.TUMBLE, 1))
        if abs(delta) > pr.world.turn_threshold:
            commit_turn(i, delta, st, pr)
            return HOLD
        st.swarm.heading[i] = wrap(st.swarm.heading[i] + delta)
    return DRIVE
