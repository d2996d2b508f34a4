"""One simulation step and the run loop, compiled with numba around one controller and one noise form.

Per step (SPEC §3–5), in this order — the phases are the engine's:

0. **sense (vision)**: every robot's seen set, if the step is a vision step (every
   ``vis_every`` steps) and the controller uses vision;
1. **broadcast and hear**: every robot's signal (the controller's ``broadcast``), the sound
   sums, the noise form's per-source ``heard`` pass (only a form that has one), its variance
   and one filter sample each — if the controller uses sound;
2. robots act one after another in index order (Algorithm 1):

   a. **finish committed motion**: the pick stop, the pause before a turn, a committed
      in-place turn, an escape run after a bump;
   b. **decide** (the controller's ``decide``, or the step API's override): head for a target,
      the nest or a point (``GOAL_POINT``), drive straight, or nothing more this step; if the
      delivered counter rose during ``decide``, the controller's ``delivered`` event;
   c. **steer**: toward the goal point, grabbing a target in reach (then the controller's
      ``picked``);
   d. **drive and collide**: one step ahead unless the move would overlap; a bump on the
      front half begins an avoidance (turn, then an escape run), then the ``bumped`` event.

Plug-in output is checked where it is cheap — integer compares after ``decide``, and each
float where it is used, inside branches the step takes anyway: the decision (a target index
below ``T`` or a named decision) and the robot's mode right after ``decide``; after a ``HOLD``,
the heading and committed turn (finite); a committed turn before it is turned (finite, else it
would never end); a heading before the robot drives on it (finite; a changed heading is
where the drive recomputes its cos/sin, and NaN always compares changed); for ``GOAL_POINT``
the point (finite); after the rare events ``picked``, ``delivered`` and ``bumped`` all of it;
each broadcast signal (0..2) before it is tallied; each robot's mode before its time is
booked (which also catches a mode written by ``broadcast`` or another robot's hook). The
first failure is written to ``st.fault`` (code, robot, step, hook, value), the robot loop
returns at once and the run loop stops after that step; the Python caller turns it into a
one-line :class:`~swarmforage.core.errors.PluginError`
(:meth:`swarmforage.simulation.NumbaRun.check`). Nothing of another robot is written with a
bad value: no index out of bounds, no NaN position. A controller record with
``checked=False`` (the built-ins, whose outputs are valid by construction) compiles without
these checks (``checked`` is a compile-time constant of the closure).

The engine names no controller: :func:`compile_engine` builds ``step`` and ``run_until``
as closures over a controller's compiled functions and flags
(:class:`~swarmforage.controllers.base.Controller`), a noise form's ``variance`` (Gaussian:
one draw per filter block) or ``reading`` (any other form: drawn per sample)
(:mod:`swarmforage.models.noise`) and a detector model's ``detect``
(:mod:`swarmforage.models.vision`), so each run compiles and executes only its own
controller's, noise form's and detector's code. numba's disk cache keys such a closure by its cells; the dispatchers in
them have stable identities (:func:`swarmforage.core.jit.stable_dispatcher`), so a new
process loads the compiled kernel instead of compiling it again.

Every random draw is a counter-based function of (seed, step, robot, purpose, index)
(:mod:`swarmforage.core.rng`), so the result depends on the seed alone.

Performance note: every function here is compiled without numba's reference counting
(:mod:`swarmforage.core.jit`). The phases that take whole records (``step``, ``act_all``,
``communicate``, the controller's functions) are inlined into ``run_until`` and bind the
arrays they use to locals once; the phases run once per step with explicit arrays (vision,
sound sums, filter) and rare events (a bump, a grab) are ordinary calls, which keeps
compilation short (docs/performance.md).
"""

from __future__ import annotations

import math
from typing import Callable, NamedTuple

from .avoidance import avoidance_turn
from ..core import rng
from ..core.jit import kernel_jit
from ..models.comm import filter_sample, make_heard_pass, sound_sums
from ..modes import (ACQUIRE, ATTRACTION, AVOID, DRIVE, GOAL_NEST, GOAL_POINT, HOLD, HOME, NO_OVERRIDE, PARKED, PICK,
                     SEARCH)
from .motion import blocking_obstacle, clamp_turn, refresh_neighbours, wrap
from .perception import make_update_vision
from .stopping import run_stopped, stop_reason
from .state import (DELIVERED, FAULT_DECISION, FAULT_HEADING, FAULT_MODE, FAULT_POINT, FAULT_SIGNAL, FAULT_TURN,
                    HOOK_ANY, HOOK_BROADCAST, HOOK_BUMPED, HOOK_DECIDE, HOOK_DELIVERED, HOOK_PICKED, PICKED, STEP)

__all__ = ["Engine", "compile_engine", "stopped", "stop_reason_kernel", "begin_avoidance", "grab", "robot_output_ok", "report_fault"]

ESCAPE = -4  # internal goal: the escape run after a bump, straight ahead, counting down

#: the stopping rule (:func:`swarmforage.engine.stopping.run_stopped`) compiled for the run loops
stopped = kernel_jit(run_stopped, inline="always")
#: why a run stops (:func:`swarmforage.engine.stopping.stop_reason`) compiled, for the environments' status
stop_reason_kernel = kernel_jit(stop_reason, inline="always")


@kernel_jit
def begin_avoidance(i, rel, kr, mode, avoid_from, aiming, turn_left, pause_left, run_left, every_bump, may_abandon,
                    abandon_p, pause_steps, escape_min, escape_max):
    """An obstacle touched robot ``i``'s front half at relative bearing ``rel`` (SPEC §5.1).

    Paper (``escape_every_bump``): turn (:func:`avoidance_turn`), then a straight run of
    U[escape_min, escape_max] m. Original: the run only when homing or when an acquiring
    robot abandons its target (probability ``abandon_p``; only if the controller
    ``may_abandon``, else the run always follows); otherwise an acquiring robot ignores the
    bump and a searching one only turns. (Arrays and scalars are passed one by one: a
    function taking whole records costs seconds of compilation.)
    """
    m = mode[i]
    origin = avoid_from[i] if m == AVOID else m
    full = True
    if not every_bump:
        if origin == ACQUIRE and may_abandon:
            if rng.uniform(kr, rng.AVOID, 3) >= abandon_p:
                return
        elif origin == SEARCH:
            full = False
    turn = avoidance_turn(rel, rng.uniform(kr, rng.AVOID, 0), rng.uniform(kr, rng.AVOID, 1))
    mode[i] = AVOID
    avoid_from[i] = origin
    aiming[i] = False
    turn_left[i] = turn
    if pause_steps > 0:
        pause_left[i] = pause_steps
    run_left[i] = escape_min + (escape_max - escape_min) * rng.uniform(kr, rng.AVOID, 2) if full else 0.0


@kernel_jit
def grab(i, t, k, picked, pick_time, picked_by, counters, carried, picks, seen, seen_list, seen_cnt, mode,
         pick_left, aiming, dt, pick_steps):
    """Robot ``i`` picks target ``t`` in step ``k``: the target leaves the arena and counts at ``(k+1)·dt``."""
    picked[t] = 1
    pick_time[t] = (k + 1) * dt
    picked_by[t] = i
    counters[PICKED] += 1
    carried[i] += 1
    picks[i] += 1
    if seen[i, t] != 0:  # it knows it took it
        seen[i, t] = 0
        c = seen_cnt[i]
        for q in range(c):
            if seen_list[i, q] == t:
                seen_list[i, q] = seen_list[i, c - 1]
                break
        seen_cnt[i] = c - 1
    mode[i] = PICK
    pick_left[i] = pick_steps
    aiming[i] = False


@kernel_jit(inline="always")
def robot_output_ok(i, goal, T, mode, heading, turn_left, goal_xy):
    """Whether what a controller hook left for robot ``i`` is usable (the cheap checks, after every hook call).

    ``goal`` is a decision (``0 <= goal < T``, ``GOAL_NEST``, ``GOAL_POINT`` with a finite
    point, ``DRIVE`` or ``HOLD``), ``mode[i]`` a mode code (0..``PARKED``), ``heading[i]`` and
    ``turn_left[i]`` finite (``x − x == 0`` is false for NaN and ±inf).
    """
    if not (goal < T and (goal >= GOAL_POINT or goal == DRIVE or goal == HOLD)):
        return False
    m = mode[i]
    if m < 0 or m > PARKED:
        return False
    h = heading[i]
    a = turn_left[i]
    if not (h - h == 0.0 and a - a == 0.0):
        return False
    if goal == GOAL_POINT:
        x = goal_xy[0, i]
        y = goal_xy[1, i]
        return x - x == 0.0 and y - y == 0.0
    return True


@kernel_jit
def report_fault(i, k, hook, goal, T, mode, heading, turn_left, goal_xy, fault_info, fault_value):
    """Record (once: the first fault stays) why :func:`robot_output_ok` failed for robot ``i`` in step ``k``."""
    if fault_info[0] != 0:
        return
    code = 0
    iv = 0
    fv = 0.0
    if not (goal < T and (goal >= GOAL_POINT or goal == DRIVE or goal == HOLD)):
        code = FAULT_DECISION
        iv = goal
        fv = float(goal)
    elif mode[i] < 0 or mode[i] > PARKED:
        code = FAULT_MODE
        iv = mode[i]
        fv = float(mode[i])
    elif not heading[i] - heading[i] == 0.0:
        code = FAULT_HEADING
        fv = heading[i]
    elif not turn_left[i] - turn_left[i] == 0.0:
        code = FAULT_TURN
        fv = turn_left[i]
    else:
        code = FAULT_POINT
        fv = goal_xy[0, i] if not goal_xy[0, i] - goal_xy[0, i] == 0.0 else goal_xy[1, i]
    fault_info[0] = code
    fault_info[1] = i
    fault_info[2] = k
    fault_info[3] = hook
    fault_info[4] = iv
    fault_value[0] = fv


@kernel_jit
def report_signal_fault(i, k, signal, fault_info, fault_value):
    """Record (once) that ``broadcast`` returned ``signal`` (not 0..2) for robot ``i`` in step ``k``."""
    if fault_info[0] != 0:
        return
    fault_info[0] = FAULT_SIGNAL
    fault_info[1] = i
    fault_info[2] = k
    fault_info[3] = HOOK_BROADCAST
    fault_info[4] = signal
    fault_value[0] = float(signal)


class Engine(NamedTuple):
    """The compiled kernel of one (controller, noise form): ``step(st, pr, cs, cp)`` and ``run_until(st, pr, cs, cp, limit)``.

    ``sense`` then ``act`` (same arguments) make one ``step`` in two halves: phases 0–1, then phase 2;
    ``act_sense`` is ``act`` and the next step's ``sense`` in one call (the environments' step).
    """

    step: Callable[..., None]  # numba dispatchers
    run_until: Callable[..., int]
    sense: Callable[..., None]
    act: Callable[..., None]
    act_sense: Callable[..., bool]


_ENGINES: dict[tuple, Engine] = {}


def compile_engine(controller, noise, detector) -> Engine:
    """The engine specialised to ``controller`` (a :class:`~swarmforage.controllers.base.Controller`),
    ``noise`` (a :class:`~swarmforage.models.noise.NoiseForm`) and ``detector`` (a
    :class:`~swarmforage.models.vision.DetectorModel`).

    Built once per process and triple; numba compiles it on first call (or loads it from its
    disk cache).
    """
    key = (controller.name, controller.identity, noise.name, noise.identity, detector.name, detector.identity)
    if key not in _ENGINES:
        _ENGINES[key] = _build(controller, noise, detector, f"{controller.name}:{controller.identity}|"
                               f"{noise.name}:{noise.identity}|{detector.name}:{detector.identity}")
    return _ENGINES[key]


def _build(controller, noise, detector, label: str) -> Engine:
    decide = controller.decide
    broadcast = controller.broadcast
    picked_hook = controller.picked
    delivered_hook = controller.delivered
    bumped_hook = controller.bumped
    # compile-time constants: a controller without the event pays nothing for it
    has_delivered = not controller.default_hook("delivered")
    has_bumped = not controller.default_hook("bumped")
    uses_sound = bool(controller.uses_sound)
    uses_vision = bool(controller.uses_vision)
    may_abandon = bool(controller.may_abandon)
    checked = bool(controller.checked)  # the output checks compiled in (plug-ins) or out (the built-ins)
    noise_variance = noise.variance
    noise_reading = noise.reading
    gaussian = bool(noise.gaussian)
    # a form with a per-source hook gets its pass after the sums; the other forms' path is unchanged
    heard_pass = None if noise.heard is None else make_heard_pass(noise.heard, f"{noise.name}_{noise.identity}")
    update_vision = make_update_vision(detector)

    def act_all(k, k_step, st, pr, cs, cp):
        """Decision and motion of every robot for step ``k`` (Algorithm 1), in index order."""
        sw = st.swarm
        # Record fields are bound once: each attribute access in the loop would cost a lookup.
        xy = sw.xy
        heading = sw.heading
        mode = sw.mode
        aiming = sw.aiming
        carried = sw.carried
        pause_left = sw.pause_left
        pick_left = sw.pick_left
        run_left = sw.run_left
        turn_left = sw.turn_left
        override = sw.override
        override_heading = sw.override_heading
        goal_xy = sw.goal_xy
        fault_info = st.fault.fault_info
        fault_value = st.fault.fault_value
        counters = st.tallies.counters
        dist = st.tallies.dist
        tis = st.tallies.tis
        picked = st.targets.picked
        seen_list = st.senses.seen_list
        seen_cnt = st.senses.seen_cnt
        wk = st.work
        cos_h = wk.cos_h
        sin_h = wk.sin_h
        trig_h = wk.trig_h
        nbr = wk.nbr
        nbr_cnt = wk.nbr_cnt
        pw = pr.world
        targets = pw.targets
        n = pw.n
        T = pw.T
        has_override = counters[STEP] == override_at_step(override)
        refresh_neighbours(xy, nbr, nbr_cnt, wk.nbr_at, pw.nbr_reach2, pw.nbr_move2)
        for i in range(n):
            m = mode[i]
            # a mode a hook wrote after this robot's last check (broadcast, another robot's hook): refused before use
            if checked and (m < 0 or m > PARKED):
                report_fault(i, k, HOOK_ANY, HOLD, T, mode, heading, turn_left, goal_xy, fault_info, fault_value)
                return
            tis[i, m] += 1
            if m == PARKED:
                continue
            # a. finish committed motion
            if m == PICK:  # standing still for the pick time
                pick_left[i] -= 1
                if pick_left[i] <= 0:
                    mode[i] = SEARCH  # resumes from the next step
                continue
            if pause_left[i] > 0:  # original profile: stop before an in-place turn
                pause_left[i] -= 1
                continue
            if turn_left[i] != 0.0:  # committed in-place turn (tumble, avoidance, after delivery)
                if checked and not turn_left[i] - turn_left[i] == 0.0:  # NaN or ±inf: the turn would never end
                    report_fault(i, k, HOOK_ANY, HOLD, T, mode, heading, turn_left, goal_xy, fault_info, fault_value)
                    return
                r = clamp_turn(turn_left[i], pw.turn_step)
                heading[i] = wrap(heading[i] + r)
                turn_left[i] -= r
                if abs(turn_left[i]) < 1e-12:
                    turn_left[i] = 0.0
                continue
            if m == AVOID and run_left[i] > 0.0:
                goal = ESCAPE
            else:
                if m == AVOID:
                    mode[i] = SEARCH
                # b. decide
                if has_override and override[i] != NO_OVERRIDE:
                    goal = apply_override(i, override[i], override_heading[i], mode, aiming, heading)
                else:
                    d0 = 0
                    if has_delivered:
                        d0 = counters[DELIVERED]
                    goal = decide(i, k_step, st, pr, cs, cp)
                    # the decision and mode here (integer compares); a heading and turn are checked
                    # where they are used (HOLD below, the committed turn, the drive)
                    m = mode[i]
                    if checked and (goal >= T or m < 0 or m > PARKED or (goal < GOAL_POINT and goal != DRIVE and (
                            goal != HOLD or not robot_output_ok(i, goal, T, mode, heading, turn_left, goal_xy)))):
                        report_fault(i, k, HOOK_DECIDE, goal, T, mode, heading, turn_left, goal_xy, fault_info,
                                     fault_value)
                        return
                    if has_delivered:
                        if counters[DELIVERED] != d0:
                            delivered_hook(i, counters[DELIVERED] - d0, st, pr, cs, cp)
                            if checked and not robot_output_ok(i, goal, T, mode, heading, turn_left, goal_xy):
                                report_fault(i, k, HOOK_DELIVERED, goal, T, mode, heading, turn_left, goal_xy,
                                             fault_info, fault_value)
                                return
                if goal == HOLD:
                    continue
            if goal >= GOAL_POINT:
                # c. steer: head for a target, the nest or a point
                gx = 0.0
                gy = 0.0
                if goal >= 0:
                    gx = targets[goal, 0]
                    gy = targets[goal, 1]
                elif goal == GOAL_POINT:
                    gx = goal_xy[0, i]
                    gy = goal_xy[1, i]
                    if checked and not (gx - gx == 0.0 and gy - gy == 0.0):
                        report_fault(i, k, HOOK_DECIDE, goal, T, mode, heading, turn_left, goal_xy, fault_info,
                                     fault_value)
                        return
                dx = gx - xy[0, i]
                dy = gy - xy[1, i]
                err = wrap(math.atan2(dy, dx) - heading[i])
                if goal >= 0 and dx * dx + dy * dy <= pw.pick_radius * pw.pick_radius and abs(err) < pw.pick_half_angle:
                    if picked[goal] == 0:
                        grab(i, goal, k, picked, st.targets.pick_time, st.targets.picked_by, counters, carried,
                             st.tallies.picks, st.senses.seen, seen_list, seen_cnt, mode, pick_left, aiming, pw.dt,
                             pw.pick_steps)
                        picked_hook(i, goal, st, pr, cs, cp)
                        if checked and not robot_output_ok(i, HOLD, T, mode, heading, turn_left, goal_xy):
                            report_fault(i, k, HOOK_PICKED, HOLD, T, mode, heading, turn_left, goal_xy, fault_info,
                                         fault_value)
                            return
                    # else: taken by another robot; wait here for the next vision update
                    continue
                if abs(err) > pw.turn_threshold:  # turn in place toward the goal
                    if not aiming[i]:
                        aiming[i] = True
                        if pw.pause_steps > 0:
                            pause_left[i] = pw.pause_steps
                            continue
                    heading[i] = wrap(heading[i] + clamp_turn(err, pw.turn_step))
                    continue
                aiming[i] = False
                heading[i] = wrap(heading[i] + clamp_turn(err, pw.turn_step))  # corrected while driving
            # d. drive one step straight ahead; a move that would overlap is not made
            h = heading[i]
            if h != trig_h[i]:  # most robots drive straight for many steps: reuse cos/sin of an unchanged heading
                if checked and not h - h == 0.0:  # NaN or ±inf (NaN != anything, so a NaN heading always lands here)
                    # the robot decided this step unless it is on an escape run: then decide wrote it
                    report_fault(i, k, HOOK_ANY if goal == ESCAPE else HOOK_DECIDE, HOLD, T, mode, heading, turn_left,
                                 goal_xy, fault_info, fault_value)
                    return
                cos_h[i] = math.cos(h)
                sin_h[i] = math.sin(h)
                trig_h[i] = h
            nx = xy[0, i] + pw.step_len * cos_h[i]
            ny = xy[1, i] + pw.step_len * sin_h[i]
            blocked, bearing = blocking_obstacle(i, nx, ny, xy, mode, pw.radius, pw.half, pw.nest_radius, nbr, nbr_cnt)
            if not blocked:
                xy[0, i] = nx
                xy[1, i] = ny
                dist[i] += pw.step_len
                if goal == ESCAPE:
                    run_left[i] -= pw.step_len
                    if run_left[i] <= 0.0:
                        run_left[i] = 0.0
            else:
                rel = wrap(bearing - h)
                if abs(rel) <= 0.5 * math.pi:  # bumped: obstacle on the front half
                    begin_avoidance(i, rel, rng.robot_key(k_step, i), mode, sw.avoid_from, aiming, turn_left,
                                    pause_left, run_left, pw.escape_every_bump, may_abandon, pw.abandon_p,
                                    pw.pause_steps, pw.escape_min, pw.escape_max)
                    if has_bumped:
                        bumped_hook(i, rel, st, pr, cs, cp)
                        if checked and not robot_output_ok(i, HOLD, T, mode, heading, turn_left, goal_xy):
                            report_fault(i, k, HOOK_BUMPED, HOLD, T, mode, heading, turn_left, goal_xy, fault_info,
                                         fault_value)
                            return

    if heard_pass is not None and gaussian:
        def hear(k_step, xy, bcast, se, wk, pc):
            """The form's per-source hook on the sums, then its variance, aggregated into one draw per filter block."""
            heard_pass(k_step, bcast, pc.A0, pc.Ae, wk.pair_e, pc.noise, se.S, se.V, se.cnt)
            noise_variance(k_step, xy, bcast, se.V, pc, se.W)  # the one place noise enters
            filter_sample(se.S, se.W, pc.queue, k_step, se.blk_sum, se.blk_var, se.blk_cnt, se.prev, se.curr,
                          se.dI, se.nblocks)
    elif heard_pass is not None:
        def hear(k_step, xy, bcast, se, wk, pc):
            """The form's per-source hook on the sums, then its reading of each sum, drawn per sample."""
            heard_pass(k_step, bcast, pc.A0, pc.Ae, wk.pair_e, pc.noise, se.S, se.V, se.cnt)
            noise_reading(k_step, xy, bcast, se.S, se.V, pc, se.R)  # the one place noise enters
            filter_sample(se.R, se.W, pc.queue, k_step, se.blk_sum, se.blk_var, se.blk_cnt, se.prev, se.curr,
                          se.dI, se.nblocks)
    elif gaussian:
        def hear(k_step, xy, bcast, se, wk, pc):
            """The noise form's variance of this step's sums, aggregated into one draw per filter block."""
            noise_variance(k_step, xy, bcast, se.V, pc, se.W)  # the one place noise enters
            filter_sample(se.S, se.W, pc.queue, k_step, se.blk_sum, se.blk_var, se.blk_cnt, se.prev, se.curr,
                          se.dI, se.nblocks)
    else:
        def hear(k_step, xy, bcast, se, wk, pc):
            """A non-Gaussian form: its noisy reading of each sum, drawn per sample, averaged by the filter.

            ``W`` is never written on this path and stays 0, so the filter adds no draw of its own.
            """
            noise_reading(k_step, xy, bcast, se.S, se.V, pc, se.R)  # the one place noise enters
            filter_sample(se.R, se.W, pc.queue, k_step, se.blk_sum, se.blk_var, se.blk_cnt, se.prev, se.curr,
                          se.dI, se.nblocks)

    def communicate(k_step, st, pr, cs, cp):
        """Phase 1: who broadcasts what, what each robot hears, its noise, one filter sample each (SPEC §4)."""
        n = pr.world.n
        se = st.senses
        bcast = se.bcast
        bct = st.tallies.bct
        for i in range(n):
            b = broadcast(i, st, pr, cs, cp)
            if b != 0:
                if checked and (b < 0 or b > ATTRACTION):  # would be booked into another robot's tallies
                    report_signal_fault(i, st.tallies.counters[STEP], b, st.fault.fault_info, st.fault.fault_value)
                    b = 0
                else:
                    bct[i, b - 1] += 1
            bcast[i] = b
        pc = pr.comm
        wk = st.work
        xy = st.swarm.xy
        sound_sums(st.tallies.counters[STEP], xy, bcast, pc.A0, pc.Ae, pc.alpha, pc.exact_exp, pc.pair_refresh,
                   wk.pair_d, wk.pair_e, wk.pair_at, se.S, se.V, se.cnt)
        hear(k_step, xy, bcast, se, wk, pc)

    def sense_at(k, ks, st, pr, cs, cp):
        """Phases 0 and 1 of step ``k`` (random key ``ks``): what the robots will decide on."""
        pv = pr.vision
        if uses_vision and k % pv.vis_every == 0:
            sw = st.swarm
            se = st.senses
            wk = st.work
            update_vision(ks, sw.xy, sw.heading, sw.mode, pr.world.targets, st.targets.picked, pv.grid_nx, pv.cell,
                          pr.world.half, pv.cell_start, pv.cell_items, pv.range2, pv.skin, pv.fov_full, pv.fov_half,
                          pv.fov_bug, pv.detector, pv.draws, se.seen, se.seen_list, se.seen_cnt, wk.scratch, wk.cand,
                          wk.cand_cnt, wk.cand_at)
        if uses_sound:
            communicate(ks, st, pr, cs, cp)

    def act_at(k, ks, st, pr, cs, cp):
        """Phase 2 of step ``k`` (random key ``ks``), then the step count."""
        act_all(k, ks, st, pr, cs, cp)
        st.tallies.counters[STEP] = k + 1

    def sense(st, pr, cs, cp):
        """The first half of the next step: phases 0 and 1 (what the robots will decide on)."""
        k = st.tallies.counters[STEP]
        sense_at(k, rng.step_key(pr.world.seed, k), st, pr, cs, cp)

    def act(st, pr, cs, cp):
        """The second half of a step begun by :func:`sense`: phase 2, then the step count."""
        k = st.tallies.counters[STEP]
        act_at(k, rng.step_key(pr.world.seed, k), st, pr, cs, cp)

    def step(st, pr, cs, cp):
        """Advance the whole swarm by one time step ``dt``: the two halves :func:`sense` and :func:`act` run.

        Built from the same two functions (not a copy of their code), so that ``step`` and the
        step API's ``sense`` + ``act`` are the same computation by construction; here the
        step's number and random key are computed once for both.
        """
        k = st.tallies.counters[STEP]
        ks = rng.step_key(pr.world.seed, k)
        sense_at(k, ks, st, pr, cs, cp)
        act_at(k, ks, st, pr, cs, cp)

    def act_sense(st, pr, cs, cp):
        """:func:`act`, then :func:`sense` of the next step unless the run stops; returns whether it sensed."""
        act(st, pr, cs, cp)
        counters = st.tallies.counters
        if not stopped(counters[STEP], counters[PICKED], pr.world.max_steps, pr.world.stop_count) \
                and st.fault.fault_info[0] == 0:
            sense(st, pr, cs, cp)
            return True
        return False

    def run_until(st, pr, cs, cp, step_limit):
        """Step until the stopping rule holds (:func:`stopped`) or ``step_limit`` steps are done; returns the step count.

        A plug-in fault (``st.fault``) ends the loop after its step; it then returns
        ``step_limit``, so that a loop around this one ends too (the caller reads the fault).
        Only a checked controller can fault (the checks write it), so only its loop reads it.
        """
        counters = st.tallies.counters
        limit = min(step_limit, pr.world.max_steps)  # the rule's time limit, or the caller's if sooner
        stop_count = pr.world.stop_count
        fault_info = st.fault.fault_info
        if checked and fault_info[0] != 0:  # a faulted run is not stepped again
            return step_limit
        k = counters[STEP]
        while not stopped(k, counters[PICKED], limit, stop_count):
            step(st, pr, cs, cp)
            k = counters[STEP]
            if checked and fault_info[0] != 0:
                return step_limit
        return k

    # One cache index file per (controller, noise form, detector), each with the identity of its
    # code: numba names it after the qualified name, and an index that mentions a controller's
    # records can only be read where that controller is loaded.
    prefix = (f"engine_{controller.name}_{controller.identity}_{noise.name}_{noise.identity}_"
              f"{detector.name}_{detector.identity}")
    for fn in (act_all, hear, communicate, step, run_until, sense, act, act_sense):
        fn.__qualname__ = f"{prefix}.{fn.__name__}"
    act_all = kernel_jit(act_all, inline="always", label=f"act_all[{label}]")
    hear = kernel_jit(hear, inline="always", label=f"hear[{label}]")
    communicate = kernel_jit(communicate, inline="always", label=f"communicate[{label}]")
    # the step's two halves, for a caller that acts between sensing and acting (swarmforage.envs,
    # the step API); ``step`` is built from them
    sense_at = kernel_jit(sense_at, inline="always", label=f"sense_at[{label}]")
    act_at = kernel_jit(act_at, inline="always", label=f"act_at[{label}]")
    sense = kernel_jit(sense, inline="always", label=f"sense[{label}]")
    act = kernel_jit(act, inline="always", label=f"act[{label}]")
    step = kernel_jit(step, inline="always", label=f"step[{label}]")
    run_until = kernel_jit(run_until, label=f"run_until[{label}]")
    act_sense = kernel_jit(act_sense, label=f"act_sense[{label}]")
    return Engine(step, run_until, sense, act, act_sense)


@kernel_jit(inline="always")
def override_at_step(override):
    """The step the overrides in ``override`` are for: its extra last entry (never a step at first)."""
    return override[override.shape[0] - 1]


@kernel_jit
def apply_override(i, decision, new_heading, mode, aiming, heading):
    """The step API's decision for robot ``i``: optional new heading, then the decision's mode; returns the decision."""
    if not math.isnan(new_heading):
        heading[i] = wrap(new_heading)
    if decision >= 0:
        mode[i] = ACQUIRE
    elif decision == GOAL_NEST:
        mode[i] = HOME
    elif decision == DRIVE:
        mode[i] = SEARCH
        aiming[i] = False
    return decision

