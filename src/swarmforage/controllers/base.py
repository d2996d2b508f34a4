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
``decide(i, key, st, pr, cs, cp) -> int``
    for a robot that has no committed motion left (no pick stop, pause, turn or escape run):
    a target index ``t >= 0`` (head for it and grab it in reach), ``modes.GOAL_NEST``,
    ``modes.GOAL_POINT`` (head for the point set with :func:`go_to`), ``modes.DRIVE`` (one
    step straight ahead on the current heading) or ``modes.HOLD`` (nothing more this step).
    It sets ``st.swarm.mode[i]`` to the mode it is in and may change the heading, commit a
    turn (:func:`commit_turn`), deliver (:func:`deliver`) and write its own ``cs``. ``key``
    (uint64, called ``k_step`` in older code: the same value) is the step's **random key**,
    not the step number: draw with ``rng.uniform(rng.robot_key(key, i), rng.CONTROLLER, j)``
    (:mod:`swarmforage.core.rng`); the step number is :func:`step_of` and the time :func:`time_of`.
``picked(i, t, st, pr, cs, cp) -> None``
    robot ``i`` has just grabbed target ``t`` (optional).
``delivered(i, count, st, pr, cs, cp) -> None``
    robot ``i``'s ``decide`` has just delivered ``count >= 1`` targets at the nest (optional:
    the engine calls it when the delivered counter rose during that ``decide``).
``bumped(i, rel, st, pr, cs, cp) -> None``
    robot ``i`` touched an obstacle on its front half, at bearing ``rel`` rad relative to its
    heading (+ = left), and the engine has begun its avoidance (optional).

In a hook without ``key``, :func:`hook_key` gives the same robot key; each hook draws from its
own index range (``DRAWS_*``). The engine checks what each hook leaves (the decision, the
robot's mode, heading and committed turn, the goal point, the signal) and stops the run with
a :class:`~swarmforage.core.errors.PluginError` naming the controller, the robot and the step
if it cannot use it (docs/reliability.md, "What a plug-in's output cannot do").

Everything else — sensing, the sound sums and filter, the pick stop, turning, driving,
collisions, avoidance — is the engine's. All of these functions are compiled with
``kernel_jit(inline="always")`` (numba, no reference counting: they must not allocate).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable, NamedTuple

import numpy as np

from ..core import rng
from ..core.jit import CompiledIdentities, digest, kernel_jit
from ..modes import ACQUIRE, DRIVE, GOAL_NEST, GOAL_POINT, HOLD, HOME, SEARCH, SILENT
from ..engine.motion import wrap
from ..engine.state import DELIVERED, PICKED, STEP

__all__ = ["Controller", "NoState", "no_state", "silent", "nothing_on_pick", "nothing_on_delivery", "nothing_on_bump",
           "at_home", "deliver", "commit_turn", "nearest_seen", "home_or_acquire", "tumble", "go_to", "near",
           "step_of", "time_of", "hook_key", "DRAWS_DECIDE", "DRAWS_BROADCAST", "DRAWS_PICKED", "DRAWS_DELIVERED",
           "DRAWS_BUMPED"]

# Index offsets of rng.CONTROLLER draws, one range of 2^32 indices per hook, so that the draws
# of a robot's hooks in one step never coincide: draw ``j`` of hook H is
# ``rng.uniform(key, rng.CONTROLLER, DRAWS_H + j)`` (decide's are 0, 1, … as before).
DRAWS_DECIDE = 0
DRAWS_BROADCAST = 1 << 32
DRAWS_PICKED = 2 << 32
DRAWS_DELIVERED = 3 << 32
DRAWS_BUMPED = 4 << 32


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
    delivered, bumped : the optional event hooks (module docstring; default: nothing).
    uses_sound : the engine computes broadcasts, sound sums and the filter only if true; a
        ``uses_sound(config) -> bool`` callable decides it per configuration (a controller
        that is silent in some settings skips the whole hearing phase there).
    uses_vision : the engine updates the seen sets only if true.
    may_abandon : an acquiring robot may give up its target after a bump (original profile).
    committed_motion : the fields of its config section that set the engine's committed motions
        (of ``config.MOTION_FIELDS``: ``pick_time``, ``escape_min``, ``escape_max``, ``escape_run``,
        ``abandon_prob``); the others keep :class:`~swarmforage.config.CommittedMotionConfig`'s
        defaults for the profile. The built-ins name all five; default: none.
    label : ``label(config) -> str``, a short human label (default: the name).
    checked : whether the engine checks this controller's output after its hooks (the cheap
        checks of engine/kernel.py: decision, mode, heading, committed turn, goal point,
        signal). ``True`` (the default) for every plug-in. The built-ins ``rw``, ``repatt`` and
        ``alns`` set ``False``: their outputs are valid by construction, and
        ``tests/test_engine_safety.py`` runs each of them with the checks compiled in and
        finds the same result bit for bit and no fault, so the study's runs pay nothing for
        the checks. A plug-in that sets it gives up the one-line error for a bad output (a NaN
        heading then drives a robot off the arena); ``check_plugins=True`` compiles the checks
        back in for any controller.
    """

    name: str
    config: type
    params: Callable[..., Any]
    decide: Any
    broadcast: Any = None
    picked: Any = None
    state: Callable[..., Any] = no_state
    prepare: Callable[..., Any] | None = None
    uses_sound: bool | Callable[..., bool] = False
    uses_vision: bool = True
    may_abandon: bool = True
    committed_motion: tuple[str, ...] = ()
    label: Callable[..., str] | None = None
    source: str | None = field(default=None, compare=False)  # "path.py:NAME" or "module:NAME" it was loaded from
    delivered: Any = None
    bumped: Any = None
    checked: bool = True

    def __post_init__(self):
        for name, default in _DEFAULT_HOOKS.items():
            if getattr(self, name) is None:
                object.__setattr__(self, name, default())
        if not isinstance(self.checked, bool):
            from ..core.errors import ConfigError

            raise ConfigError(f"controller {self.name!r} checked", self.checked, "must be True or False")
        if not (isinstance(self.uses_sound, bool) or callable(self.uses_sound)):
            from ..core.errors import ConfigError

            raise ConfigError(f"controller {self.name!r} uses_sound", self.uses_sound,
                              "must be True, False or a function uses_sound(config) -> bool")

    def default_hook(self, name: str) -> bool:
        """Whether the hook ``name`` (``broadcast``, ``picked``, ``delivered``, ``bumped``) is the do-nothing default."""
        return getattr(self, name) is _DEFAULT_HOOKS[name]()

    def sound_for(self, config) -> bool:
        """Whether this controller broadcasts (and the engine computes hearing) under ``config``."""
        if isinstance(self.uses_sound, bool):
            return self.uses_sound
        try:
            flag = self.uses_sound(config)
        except Exception as exc:  # noqa: BLE001 - a plug-in's function: one line, not a traceback
            from ..core.errors import plugin_raised

            raise plugin_raised(self.name, "uses_sound(config)", exc) from exc
        return bool(flag)

    def for_config(self, config) -> "Controller":
        """This record with ``uses_sound`` decided for ``config`` (itself when it is a plain flag)."""
        if isinstance(self.uses_sound, bool):
            return self
        import dataclasses

        return dataclasses.replace(self, uses_sound=self.sound_for(config))

    def _identity(self, of: Callable[..., str]) -> str:
        """A digest of the compiled functions' identities (by ``of``) and the flags: two equal
        ``identity`` values compile to the same engine (:class:`~swarmforage.core.jit.CompiledIdentities`).

        The event hooks and ``checked=False`` count only when given."""
        parts = [of(self.decide, self.broadcast, self.picked)]
        parts += [_flag(self.uses_sound), str(self.uses_vision), str(self.may_abandon)]
        for name in ("delivered", "bumped"):
            if not self.default_hook(name):
                parts.append(f"{name}:{of(getattr(self, name))}")
        if not self.checked:
            parts.append("unchecked")
        return digest("|".join(parts))


def _flag(value) -> str:
    """A flag as the identity sees it: ``True``/``False``, or a function by its name and source."""
    if isinstance(value, bool):
        return str(value)
    import inspect

    try:
        src = inspect.getsource(value)
    except (OSError, TypeError):
        src = getattr(getattr(value, "__code__", None), "co_code", b"").hex()
    return f"callable:{getattr(value, '__qualname__', type(value).__name__)}:{digest(src)}"


@kernel_jit(inline="always")
def silent(i, st, pr, cs, cp):
    """Broadcast nothing."""
    return SILENT


@kernel_jit(inline="always")
def nothing_on_pick(i, t, st, pr, cs, cp):
    """Do nothing after a pick."""
    return None


@kernel_jit(inline="always")
def nothing_on_delivery(i, count, st, pr, cs, cp):
    """Do nothing after a delivery."""
    return None


@kernel_jit(inline="always")
def nothing_on_bump(i, rel, st, pr, cs, cp):
    """Do nothing after a bump."""
    return None


_DEFAULT_HOOKS = {"broadcast": lambda: silent, "picked": lambda: nothing_on_pick,
                  "delivered": lambda: nothing_on_delivery, "bumped": lambda: nothing_on_bump}


@kernel_jit(inline="always")
def step_of(st):
    """The number of the step being made (0, 1, …; its time is ``step·dt``): not the random key."""
    return st.tallies.counters[STEP]


@kernel_jit(inline="always")
def time_of(st, pr):
    """Simulated seconds at the start of the step being made, ``step_of(st)·dt``."""
    return st.tallies.counters[STEP] * pr.world.dt


@kernel_jit(inline="always")
def hook_key(i, st, pr):
    """Robot ``i``'s random key of the step being made: ``rng.robot_key(key, i)`` for the ``key`` decide gets.

    For the hooks that get no key (``broadcast``, ``picked``, ``delivered``, ``bumped``); draw
    ``rng.uniform(hook_key(i, st, pr), rng.CONTROLLER, DRAWS_<HOOK> + j)``.
    """
    return rng.robot_key(rng.step_key(pr.world.seed, st.tallies.counters[STEP]), i)


@kernel_jit(inline="always")
def go_to(i, x, y, st):
    """Set robot ``i``'s goal point to (x, y) m and return ``GOAL_POINT`` (``return go_to(i, x, y, st)`` in decide).

    The engine then steers as for a target or the nest (turn in place while the bearing error
    exceeds the turn threshold — after the profile's pause —, else drive and correct by at most
    ``ω·dt`` per step); it never stops at the point: the controller decides, each step, what to do
    there (:func:`near`). The point must be finite (else the run stops with a PluginError).
    """
    st.swarm.goal_xy[0, i] = x
    st.swarm.goal_xy[1, i] = y
    return GOAL_POINT


@kernel_jit(inline="always")
def near(i, x, y, radius, st):
    """Whether robot ``i``'s centre is within ``radius`` m of (x, y)."""
    dx = st.swarm.xy[0, i] - x
    dy = st.swarm.xy[1, i] - y
    return dx * dx + dy * dy <= radius * radius


# --------------------------------------------------------------------------- helpers for controllers
@kernel_jit(inline="always")
def at_home(i, st, pr):
    """Whether robot ``i``'s centre is within the home radius of the nest (at the origin)."""
    x = st.swarm.xy[0, i]
    y = st.swarm.xy[1, i]
    return x * x + y * y <= pr.world.home_radius * pr.world.home_radius


@kernel_jit(inline="always")
def deliver(i, st):
    """Robot ``i`` drops everything it carries (``counters[DELIVERED] += carried[i]``, ``carried[i] = 0``).

    It does not check where the robot is: call it when :func:`at_home`. The engine calls the
    controller's ``delivered`` hook after the ``decide`` that called it, if anything was carried."""
    st.tallies.counters[DELIVERED] += st.swarm.carried[i]
    st.swarm.carried[i] = 0


@kernel_jit(inline="always")
def commit_turn(i, angle, st, pr):
    """Commit robot ``i`` to an in-place turn of ``angle`` rad **relative** to its heading (+ = left), after the profile's pause.

    It replaces any turn still committed. From the next step the engine turns it by at most
    ``ω·dt`` a step until the angle is done (no decide meanwhile); the robot stands still while
    turning. Return ``HOLD`` from decide after it (the turn begins in the next step)."""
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

    It writes ``mode[i]``: ``HOME`` (``GOAL_NEST``), ``ACQUIRE`` (a target), ``SEARCH`` after a
    delivery (``HOLD``: ``carried[i]`` is 0, a 180° turn is committed, ``aiming[i]`` is false);
    on ``DRIVE`` the mode is left as it was (the caller sets ``SEARCH``).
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
def tumble(i, key, p_t, mu, sigma, st, pr):
    """A searching robot tumbles with probability ``p_t``: a turn of ``N(mu, sigma²)`` rad, wrapped.

    A turn larger than the turn threshold is committed (in place, ``HOLD``); a smaller one
    changes the heading at once and the robot drives on (``DRIVE``). Draws: ``TUMBLE`` 0
    (whether) and normal 1 (the angle) under robot ``i``'s key.
    """
    kr = rng.robot_key(key, i)
    if rng.uniform(kr, rng.TUMBLE, 0) < p_t:
        delta = wrap(mu + sigma * rng.normal(kr, rng.TUMBLE, 1))
        if abs(delta) > pr.world.turn_threshold:
            commit_turn(i, delta, st, pr)
            return HOLD
        st.swarm.heading[i] = wrap(st.swarm.heading[i] + delta)
    return DRIVE
