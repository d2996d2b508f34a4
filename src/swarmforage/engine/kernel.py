"""One simulation step and the run loop, compiled with numba around one controller and one noise form.

Per step (SPEC §3–5), in this order — the phases are the engine's:

0. **sense (vision)**: every robot's seen set, if the step is a vision step (every
   ``vis_every`` steps) and the controller uses vision;
1. **broadcast and hear**: every robot's signal (the controller's ``broadcast``), the sound
   sums, the noise form's variance and one filter sample each — if the controller uses sound;
2. robots act one after another in index order (Algorithm 1):

   a. **finish committed motion**: the pick stop, the pause before a turn, a committed
      in-place turn, an escape run after a bump;
   b. **decide** (the controller's ``decide``, or the step API's override): head for a target
      or the nest, drive straight, or nothing more this step;
   c. **steer**: toward the goal point, grabbing a target in reach (then the controller's
      ``picked``);
   d. **drive and collide**: one step ahead unless the move would overlap; a bump on the
      front half begins an avoidance (turn, then an escape run).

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
from ..models.comm import filter_sample, sound_sums
from ..modes import ACQUIRE, AVOID, DRIVE, GOAL_NEST, HOLD, HOME, NO_OVERRIDE, PARKED, PICK, SEARCH
from .motion import blocking_obstacle, clamp_turn, refresh_neighbours, wrap
from .perception import make_update_vision
from .state import PICKED, STEP

__all__ = ["Engine", "compile_engine", "begin_avoidance", "grab"]

ESCAPE = -4  # internal goal: the escape run after a bump, straight ahead, counting down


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
    uses_sound = bool(controller.uses_sound)
    uses_vision = bool(controller.uses_vision)
    may_abandon = bool(controller.may_abandon)
    noise_variance = noise.variance
    noise_reading = noise.reading
    gaussian = bool(noise.gaussian)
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
        has_override = counters[STEP] == override_at_step(override)
        refresh_neighbours(xy, nbr, nbr_cnt, wk.nbr_at, pw.nbr_reach2, pw.nbr_move2)
        for i in range(n):
            m = mode[i]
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
                    goal = decide(i, k_step, st, pr, cs, cp)
                if goal == HOLD:
                    continue
            if goal >= GOAL_NEST:
                # c. steer: head for a point, the nest or a target
                gx = 0.0
                gy = 0.0
                if goal >= 0:
                    gx = targets[goal, 0]
                    gy = targets[goal, 1]
                dx = gx - xy[0, i]
                dy = gy - xy[1, i]
                err = wrap(math.atan2(dy, dx) - heading[i])
                if goal >= 0 and dx * dx + dy * dy <= pw.pick_radius * pw.pick_radius and abs(err) < pw.pick_half_angle:
                    if picked[goal] == 0:
                        grab(i, goal, k, picked, st.targets.pick_time, st.targets.picked_by, counters, carried,
                             st.tallies.picks, st.senses.seen, seen_list, seen_cnt, mode, pick_left, aiming, pw.dt,
                             pw.pick_steps)
                        picked_hook(i, goal, st, pr, cs, cp)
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

    if gaussian:
        def hear(k_step, xy, bcast, se, pc):
            """The noise form's variance of this step's sums, aggregated into one draw per filter block."""
            noise_variance(k_step, xy, bcast, se.V, pc, se.W)  # the one place noise enters
            filter_sample(se.S, se.W, pc.queue, k_step, se.blk_sum, se.blk_var, se.blk_cnt, se.prev, se.curr,
                          se.dI, se.nblocks)
    else:
        def hear(k_step, xy, bcast, se, pc):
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
            bcast[i] = b
            if b > 0:
                bct[i, b - 1] += 1
        pc = pr.comm
        wk = st.work
        xy = st.swarm.xy
        sound_sums(st.tallies.counters[STEP], xy, bcast, pc.A0, pc.Ae, pc.alpha, pc.exact_exp, pc.pair_refresh,
                   wk.pair_d, wk.pair_e, wk.pair_at, se.S, se.V, se.cnt)
        hear(k_step, xy, bcast, se, pc)

    def step(st, pr, cs, cp):
        """Advance the whole swarm by one time step ``dt``."""
        counters = st.tallies.counters
        k = counters[STEP]
        ks = rng.step_key(pr.world.seed, k)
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
        act_all(k, ks, st, pr, cs, cp)
        counters[STEP] = k + 1

    def sense(st, pr, cs, cp):
        """The first half of the next step: phases 0 and 1 (what the robots will decide on)."""
        k = st.tallies.counters[STEP]
        ks = rng.step_key(pr.world.seed, k)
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

    def act(st, pr, cs, cp):
        """The second half of a step begun by :func:`sense`: phase 2, then the step count."""
        counters = st.tallies.counters
        k = counters[STEP]
        act_all(k, rng.step_key(pr.world.seed, k), st, pr, cs, cp)
        counters[STEP] = k + 1

    def act_sense(st, pr, cs, cp):
        """:func:`act`, then :func:`sense` of the next step unless the run stops; returns whether it sensed."""
        act(st, pr, cs, cp)
        counters = st.tallies.counters
        if counters[STEP] < pr.world.max_steps and counters[PICKED] < pr.world.stop_count:
            sense(st, pr, cs, cp)
            return True
        return False

    def run_until(st, pr, cs, cp, step_limit):
        """Step until ``stop_count`` targets are picked or ``step_limit`` steps are done; returns the step count."""
        counters = st.tallies.counters
        stop_count = pr.world.stop_count
        while counters[STEP] < step_limit and counters[PICKED] < stop_count:
            step(st, pr, cs, cp)
        return counters[STEP]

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
    step = kernel_jit(step, inline="always", label=f"step[{label}]")
    run_until = kernel_jit(run_until, label=f"run_until[{label}]")
    # the step split in two halves, for a caller that acts between sensing and acting
    # (swarmforage.envs); compiled on first use only, run_until does not call them
    sense = kernel_jit(sense, inline="always", label=f"sense[{label}]")
    act = kernel_jit(act, inline="always", label=f"act[{label}]")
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

