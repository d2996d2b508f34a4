"""The environments' compiled half: B worlds stepped, observed and masked in one call (docs/envs.md).

A *world* is one run's records ``(st, pr, cs, cp)`` — the engine's state and parameters and
the wrapped controller's (:mod:`swarmforage.envs.controller`) — kept in a
``numba.typed.List``, so that one call passes all B worlds for the cost of one argument.
:func:`make_stepper` builds, around one compiled engine, the function that for every
stepped world

1. writes the learners' motions and signals into the controller state,
2. finishes the sensed step and senses the next one (the engine's ``act_sense``), repeating
   while no learner is at a decision (:func:`at_decision`) when stepping is
   ``decision``-level (``until_decision``): then a ``TARGET`` or ``GO_HOME`` goes on to its
   end (the pick, the nest) and only the learners at a decision get a new motion,
3. counts each robot's picks and deliveries over those steps (a robot either grabs one
   target or drops its whole load in a step, so the change of its load tells which),

and then, for every world, writes the observation (:func:`observe_world`), the action mask
(:func:`mask_world`) and whether the stopping rule or the time limit holds.

Everything here is compiled with numba's reference counting (a typed list needs it); the
engine functions it calls are the engine's own (compiled without it, :mod:`swarmforage.core.jit`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..core.jit import stable_dispatcher
from ..engine.kernel import stop_reason_kernel as stop_reason
from ..modes import ACQUIRE, AVOID, HOME, PARKED, PICK, SEARCH
from .controller import GO_HOME, KEEP, TARGET, TUMBLE

__all__ = ["OBS_SIZE", "is_deciding", "at_decision", "observe_world", "mask_world", "make_stepper"]

OBS_SIZE = 12  # len(episode.OBS_FIELDS)
KEEP_STEPS = 40  # simulation steps (1 s) a KEEP runs at most under decision-level stepping
_STEP, _PICKED = 0, 1  # engine.state.STEP, PICKED


def _jit(fn):
    return stable_dispatcher(njit(cache=True)(fn))


@stable_dispatcher
@njit(cache=True, inline="always")
def is_deciding(i, mode, pause_left, turn_left, run_left):
    """Whether robot ``i`` decides in the next act phase: the formula of :attr:`Simulation.deciding`
    (no pick stop, pause, committed turn or escape run; not parked). Arrays of ``st.swarm``."""
    m = mode[i]
    return not (m == PARKED or m == PICK or pause_left[i] != 0 or turn_left[i] != 0.0
                or (m == AVOID and run_left[i] > 0.0))


@stable_dispatcher
@njit(cache=True, inline="always")
def at_decision(i, options, mode, pause_left, turn_left, run_left, seen_cnt, carried, capacity, motion, held):
    """Whether learner ``i``'s next action takes effect. Without ``options``: whenever it decides
    (:func:`is_deciding`). With ``options`` (decision-level stepping) a motion is carried out
    to its end: a ``TARGET`` while it still acquires a target it sees (to the pick), a
    ``GO_HOME`` while it still heads home (to the delivery), a ``KEEP`` (also a ``TARGET`` or
    ``GO_HOME`` that is a ``KEEP``: nothing seen, or nothing carried) for :data:`KEEP_STEPS`
    steps (1 s) unless it comes to see a target it could pick or has bumped into something.
    (The arrays are bound once per world by the callers: a call taking whole records would
    count references to every array in them, per robot and step.)"""
    if not is_deciding(i, mode, pause_left, turn_left, run_left):
        return False
    if options:
        m = mode[i]
        a = motion[i]
        if a == TARGET and m == ACQUIRE and seen_cnt[i] > 0:
            return False
        if a == GO_HOME and m == HOME:
            return False
        if (m == SEARCH and held[i] < KEEP_STEPS and a != TUMBLE
                and not (seen_cnt[i] > 0 and carried[i] < capacity)):
            return False
    return True


@_jit
def _wrap(a):
    """Angle wrapped into [−π, π)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@stable_dispatcher
@njit(cache=True, inline="always")
def observe_world(st, pr, cs, options, only_learners, out, scaled, sigma_r, sigma_a, found_scale):
    """Fill ``out`` (n, 12) float32 with every robot's observation (the fields of ``episode.OBS_FIELDS``).

    Raw: ΔI_r, ΔI_a, heard flags, found, m to the nearest seen target, its bearing, carried,
    bumped, m to the nest, its bearing, deciding. Scaled (``scaled``): ``tanh(ΔI_r/σ_r)``,
    ``tanh(ΔI_a/σ_a)``, ``tanh(found/found_scale)``, distances / arena side, bearings / π,
    carried / capacity — every field then in [−1, 1] (distances in [0, √2]). ``deciding`` is
    :func:`at_decision` (with ``options`` as the stepping has it). ``only_learners``: the
    other rows are left as they are (a single-learner world reads one row).
    """
    sw = st.swarm
    se = st.senses
    xy = sw.xy
    mode = sw.mode
    pause_left = sw.pause_left
    turn_left = sw.turn_left
    run_left = sw.run_left
    carried = sw.carried
    heading = sw.heading
    seen_cnt = se.seen_cnt
    seen_list = se.seen_list
    dI = se.dI
    heard = se.cnt
    motion = cs.motion
    held = cs.held
    targets = pr.world.targets
    n = pr.world.n
    side = 2.0 * pr.world.half
    cap = pr.world.capacity
    learner = cs.learner
    for i in range(n):
        if only_learners and not learner[i]:
            continue
        x = xy[0, i]
        y = xy[1, i]
        h = heading[i]
        found = seen_cnt[i]
        best = np.inf
        bx = 0.0
        by = 0.0
        for q in range(found):
            t = seen_list[i, q]
            dx = targets[t, 0] - x
            dy = targets[t, 1] - y
            d2 = dx * dx + dy * dy
            if d2 < best:
                best = d2
                bx = dx
                by = dy
        t_dist = 0.0
        t_bear = 0.0
        if found > 0:
            t_dist = math.sqrt(best)
            t_bear = _wrap(math.atan2(by, bx) - h)
        n_dist = math.sqrt(x * x + y * y)
        n_bear = _wrap(math.atan2(-y, -x) - h)
        d_r = dI[0, i]
        d_a = dI[1, i]
        f = float(found)
        c = float(carried[i])
        if scaled:
            d_r = math.tanh(d_r / sigma_r)
            d_a = math.tanh(d_a / sigma_a)
            f = math.tanh(f / found_scale)
            t_dist /= side
            n_dist /= side
            t_bear /= math.pi
            n_bear /= math.pi
            c /= cap
        out[i, 0] = d_r
        out[i, 1] = d_a
        out[i, 2] = 1.0 if heard[0, i] > 0 else 0.0
        out[i, 3] = 1.0 if heard[1, i] > 0 else 0.0
        out[i, 4] = f
        out[i, 5] = t_dist
        out[i, 6] = t_bear
        out[i, 7] = c
        out[i, 8] = 1.0 if mode[i] == AVOID else 0.0
        out[i, 9] = n_dist
        out[i, 10] = n_bear
        out[i, 11] = 1.0 if at_decision(i, options, mode, pause_left, turn_left, run_left, seen_cnt, carried, cap,
                                        motion, held) else 0.0


@stable_dispatcher
@njit(cache=True, inline="always")
def mask_world(st, pr, cs, options, only_learners, out, n_signals):
    """Fill ``out`` (n, A) int8 with each robot's action mask: 1 where the action may make a difference.

    A robot whose next motion does not take effect (:func:`at_decision`) has only ``KEEP``
    (with each signal) open; a deciding robot that sees no target, or carries a full load,
    cannot ``TARGET``, and one that carries nothing cannot ``GO_HOME`` (either would be
    ``KEEP``). ``n_signals`` is 3 (``a = 3·motion + signal``)
    or 1 (``a = motion``).
    """
    n = pr.world.n
    cap = pr.world.capacity
    sw = st.swarm
    mode = sw.mode
    pause_left = sw.pause_left
    turn_left = sw.turn_left
    run_left = sw.run_left
    carried = sw.carried
    seen_cnt = st.senses.seen_cnt
    motion = cs.motion
    held = cs.held
    learner = cs.learner
    for i in range(n):
        if only_learners and not learner[i]:
            continue
        deciding = at_decision(i, options, mode, pause_left, turn_left, run_left, seen_cnt, carried, cap, motion,
                               held)
        sees = seen_cnt[i] > 0 and carried[i] < cap
        loaded = carried[i] > 0
        for m in range(GO_HOME + 1):
            ok = m == KEEP or (deciding and (m != TARGET or sees) and (m != GO_HOME or loaded))
            for s in range(n_signals):
                out[i, m * n_signals + s] = 1 if ok else 0


def make_stepper(engine):
    """The compiled ``step_worlds`` around ``engine`` (an :class:`~swarmforage.engine.kernel.Engine`
    of the wrapped controller); one per engine, cached on disk by numba.

    ``step_worlds(worlds, active, motion, signal, until_decision, only_learners, scaled, sigma_r,
    sigma_a, found_scale, n_signals, before, picked, delivered, steps, obs, mask, status)``:

    - ``worlds``: typed list of ``(st, pr, cs, cp)``; ``active`` (B,) bool: the worlds to step;
    - ``motion``, ``signal`` (B, n) int64: the actions' parts (read for learners only);
    - ``before`` (B, n) int64: scratch; outputs ``picked``, ``delivered`` (B, n) int64 per
      robot over the step, ``steps`` (B,) simulation steps made, ``obs`` (B, n, 12) float32,
      ``mask`` (B, n, A) int8 (the learners' rows only with ``only_learners``), ``status`` (B,)
      int64: 0 running, 1 stopping rule (terminated),
      2 time limit (truncated).
    """
    act_sense = engine.act_sense

    def step_worlds(worlds, active, motion, signal, until_decision, only_learners, scaled, sigma_r, sigma_a,
                    found_scale, n_signals, before, picked, delivered, steps, obs, mask, status):
        for b in range(len(worlds)):
            st, pr, cs, cp = worlds[b]
            n = pr.world.n
            cap = pr.world.capacity
            sw = st.swarm
            mode = sw.mode
            pause_left = sw.pause_left
            turn_left = sw.turn_left
            run_left = sw.run_left
            carried = sw.carried
            seen_cnt = st.senses.seen_cnt
            learner = cs.learner
            cmotion = cs.motion
            held = cs.held
            if active[b]:
                for i in range(n):
                    if learner[i]:
                        if at_decision(i, until_decision, mode, pause_left, turn_left, run_left, seen_cnt, carried,
                                       cap, cmotion, held):  # else its motion goes on (or is ignored)
                            cmotion[i] = motion[b, i]
                            held[i] = 0
                        cs.signal[i] = signal[b, i]
                    picked[b, i] = 0
                    delivered[b, i] = 0
                k = 0
                while True:
                    for i in range(n):
                        before[b, i] = carried[i]
                    sensed = act_sense(st, pr, cs, cp)
                    k += 1
                    for i in range(n):
                        held[i] += 1
                        change = carried[i] - before[b, i]
                        if change > 0:
                            picked[b, i] += change
                        elif change < 0:
                            delivered[b, i] -= change
                    if not sensed or not until_decision:
                        break
                    decides = False
                    for i in range(n):
                        if learner[i] and at_decision(i, True, mode, pause_left, turn_left, run_left, seen_cnt,
                                                      carried, cap, cmotion, held):
                            decides = True
                            break
                    if decides:
                        break
                steps[b] = k
            else:
                steps[b] = 0
            observe_world(st, pr, cs, until_decision, only_learners, obs[b], scaled, sigma_r, sigma_a, found_scale)
            mask_world(st, pr, cs, until_decision, only_learners, mask[b], n_signals)
            counters = st.tallies.counters  # status: 0 running, 1 stop_count picked, 2 time limit (engine.stopping)
            status[b] = stop_reason(counters[_STEP], counters[_PICKED], pr.world.max_steps, pr.world.stop_count)

    step_worlds.__qualname__ = f"envs_{engine_tag(engine)}.step_worlds"  # numba names its cache index after it
    return stable_dispatcher(njit(cache=True)(step_worlds), f"envs.step_worlds[{engine_tag(engine)}]")


def engine_tag(engine) -> str:
    """A short identity of ``engine`` (its ``act_sense`` dispatcher's stable uuid)."""
    from ..core.jit import digest

    return digest(str(getattr(engine.act_sense, "_uuid")))
