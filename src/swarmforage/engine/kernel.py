"""One simulation step and the run loop, compiled with numba.

Per step (SPEC §3–5), in this order:

0. vision update of every robot, if the step is a vision step (every ``vis_every`` steps);
1. every robot decides what it broadcasts (from its mode and ``found``);
2. every robot hears the others and adds one sample to its average filter;
3. robots act one after another in index order (Algorithm 1: avoid, home, acquire,
   search), each move tested for collisions against the current positions of the others.

Every random draw is a counter-based function of (seed, step, robot, purpose, index)
(:mod:`.rng`), so the result depends on the seed alone.

Performance note: every function here is compiled without numba's reference counting
(:mod:`.jit`), which had cost a fifth of the run time. The phases that take the whole state
(:func:`step`, :func:`act_all`, :func:`communicate`) are inlined into :func:`run_until` and
bind the arrays they use to locals once; the phases run once per step with explicit arrays
(vision, sound sums, filter) and rare events (a bump, a grab) are ordinary calls, which
keeps compilation short (docs/performance.md).
"""

from __future__ import annotations

import math

from ..controllers import CONTROLLER_CODES
from ..controllers.avoidance import avoidance_turn
from ..controllers.repatt import (ACQUIRE, AVOID, HOME, PARKED, PICK, SEARCH, broadcast_signal,
                                  tumble_probability)
from ..models.comm import filter_sample, sound_sums, term_variance_original
from . import rng
from .jit import kernel_jit
from .motion import blocking_obstacle, clamp_turn, refresh_neighbours, wrap
from .perception import update_vision

ALNS = CONTROLLER_CODES["alns"]
NEST_STOP = -1  # route entry: go to the nest
ROUTE_END = -2  # route entry: plan finished


@kernel_jit
def begin_avoidance(i, rel, kr, mode, avoid_from, aiming, turn_left, pause_left, run_left, every_bump, route_following,
                    abandon_p, pause_steps, escape_min, escape_max):
    """An obstacle touched robot ``i``'s front half at relative bearing ``rel`` (SPEC §5.1).

    Paper (``escape_every_bump``): turn (:func:`avoidance_turn`), then a straight run of
    U[escape_min, escape_max] m. Original: the run only when homing or when an acquiring
    robot abandons its target (probability ``abandon_p``); otherwise an acquiring robot
    ignores the bump and a searching one only turns. (Arrays and scalars are passed one by
    one: a function taking the whole state or parameter tuple costs seconds of compilation.)
    """
    m = mode[i]
    origin = avoid_from[i] if m == AVOID else m
    full = True
    if not every_bump:
        if origin == ACQUIRE and not route_following:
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
    counters[1] += 1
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
def nearest_seen(i, xy, targets, seen_list, seen_cnt):
    """Index of the nearest target in robot ``i``'s seen set."""
    best = 1e300
    tb = -1
    x = xy[0, i]
    y = xy[1, i]
    for q in range(seen_cnt[i]):
        t = seen_list[i, q]
        dx = targets[t, 0] - x
        dy = targets[t, 1] - y
        d2 = dx * dx + dy * dy
        if d2 < best:
            best = d2
            tb = t
    return tb


@kernel_jit(inline="always")
def act_all(k, k_step, st, pr):
    """Decision and motion of every robot for step ``k`` (Algorithm 1), in index order."""
    xy = st.xy
    heading = st.heading
    mode = st.mode
    # Tuple fields are bound once: each attribute access in the loop would cost a reference count.
    aiming = st.aiming
    carried = st.carried
    cnt = st.cnt
    counters = st.counters
    dI = st.dI
    dist = st.dist
    ghost = st.ghost
    tumble_p = st.p_t
    pause_left = st.pause_left
    pick_left = st.pick_left
    picked = st.picked
    route_pos = st.route_pos
    run_left = st.run_left
    seen_cnt = st.seen_cnt
    seen_list = st.seen_list
    tis = st.tis
    turn_left = st.turn_left
    cos_h = st.cos_h
    sin_h = st.sin_h
    trig_h = st.trig_h
    targets = pr.targets
    routes = pr.routes
    n = pr.n
    L = routes.shape[1]
    nbr = st.nbr
    nbr_cnt = st.nbr_cnt
    refresh_neighbours(xy, nbr, nbr_cnt, st.nbr_at, pr.nbr_reach2, pr.nbr_move2)
    for i in range(n):
        m = mode[i]
        tis[i, m] += 1
        if m == PARKED:
            continue
        if m == PICK:  # standing still for the pick time
            pick_left[i] -= 1
            if pick_left[i] <= 0:
                mode[i] = SEARCH  # resumes from the next step
            continue
        if pause_left[i] > 0:  # original profile: stop before an in-place turn
            pause_left[i] -= 1
            continue
        if turn_left[i] != 0.0:  # committed in-place turn (tumble, avoidance, after delivery)
            r = clamp_turn(turn_left[i], pr.turn_step)
            heading[i] = wrap(heading[i] + r)
            turn_left[i] -= r
            if abs(turn_left[i]) < 1e-12:
                turn_left[i] = 0.0
            continue
        goal = -3  # -3: drive straight; -1: the nest; t >= 0: target t
        if m == AVOID and run_left[i] > 0.0:
            goal = -4  # escape run: straight, counts down
        else:
            if m == AVOID:
                m = SEARCH
                mode[i] = SEARCH
            if pr.kind == ALNS:
                # route following: the next waypoint of the plan, then park
                while True:
                    w = routes[i, route_pos[i]] if route_pos[i] < L else ROUTE_END
                    if w == ROUTE_END:
                        mode[i] = PARKED
                        ghost[i] = 1e30
                        break
                    if w == NEST_STOP:
                        x = xy[0, i]
                        y = xy[1, i]
                        if x * x + y * y <= pr.home_radius * pr.home_radius:
                            counters[2] += carried[i]
                            carried[i] = 0
                            route_pos[i] += 1
                            continue
                        mode[i] = HOME
                        goal = -1
                        break
                    if picked[w] != 0:  # taken already (never in a valid plan)
                        route_pos[i] += 1
                        continue
                    mode[i] = ACQUIRE
                    goal = w
                    break
                if mode[i] == PARKED:
                    continue
            else:
                # 2. homing when full (original: also when partly loaded and no target is left)
                if m != HOME and (carried[i] >= pr.capacity or (
                        pr.home_none_left and carried[i] > 0 and counters[1] == pr.T)):
                    m = HOME
                if m == HOME:
                    x = xy[0, i]
                    y = xy[1, i]
                    if x * x + y * y <= pr.home_radius * pr.home_radius:
                        counters[2] += carried[i]  # drop everything, turn 180°, search again
                        carried[i] = 0
                        mode[i] = SEARCH
                        aiming[i] = False
                        turn_left[i] = math.pi
                        if pr.pause_steps > 0:
                            pause_left[i] = pr.pause_steps
                        continue
                    mode[i] = HOME
                    goal = -1
                elif seen_cnt[i] > 0:  # 4. acquiring: the nearest seen target
                    mode[i] = ACQUIRE
                    goal = nearest_seen(i, xy, targets, seen_list, seen_cnt)
                else:  # 3 + 5. searching: tumble with P_t, else drive straight
                    mode[i] = SEARCH
                    aiming[i] = False
                    p_t = pr.p_b
                    if pr.use_sound:
                        p_t = tumble_probability(pr.p_b, dI[0, i], dI[1, i], cnt[0, i] > 0,
                                                 cnt[1, i] > 0, pr.a_m, pr.a_d, pr.r_m, pr.r_d)
                    tumble_p[i] = p_t
                    kr = rng.robot_key(k_step, i)
                    if rng.uniform(kr, rng.TUMBLE, 0) < p_t:
                        delta = wrap(pr.tumble_mu + pr.tumble_sigma * rng.normal(kr, rng.TUMBLE, 1))
                        if abs(delta) > pr.turn_threshold:
                            turn_left[i] = delta
                            if pr.pause_steps > 0:
                                pause_left[i] = pr.pause_steps
                            continue
                        heading[i] = wrap(heading[i] + delta)
        if goal >= -1:
            # head for a point: the nest or a target
            gx = 0.0
            gy = 0.0
            if goal >= 0:
                gx = targets[goal, 0]
                gy = targets[goal, 1]
            dx = gx - xy[0, i]
            dy = gy - xy[1, i]
            err = wrap(math.atan2(dy, dx) - heading[i])
            if goal >= 0 and dx * dx + dy * dy <= pr.pick_radius * pr.pick_radius and abs(err) < pr.pick_half_angle:
                if picked[goal] == 0:
                    grab(i, goal, k, picked, st.pick_time, st.picked_by, counters, carried, st.picks, st.seen,
                         seen_list, seen_cnt, mode, pick_left, aiming, pr.dt, pr.pick_steps)
                    if pr.kind == ALNS:
                        route_pos[i] += 1
                # else: taken by another robot; wait here for the next vision update
                continue
            if abs(err) > pr.turn_threshold:  # turn in place toward the goal
                if not aiming[i]:
                    aiming[i] = True
                    if pr.pause_steps > 0:
                        pause_left[i] = pr.pause_steps
                        continue
                heading[i] = wrap(heading[i] + clamp_turn(err, pr.turn_step))
                continue
            aiming[i] = False
            heading[i] = wrap(heading[i] + clamp_turn(err, pr.turn_step))  # corrected while driving
        # drive one step straight ahead; a move that would overlap is not made
        h = heading[i]
        if h != trig_h[i]:  # most robots drive straight for many steps: reuse cos/sin of an unchanged heading
            cos_h[i] = math.cos(h)
            sin_h[i] = math.sin(h)
            trig_h[i] = h
        nx = xy[0, i] + pr.step_len * cos_h[i]
        ny = xy[1, i] + pr.step_len * sin_h[i]
        blocked, bearing = blocking_obstacle(i, nx, ny, xy, ghost, pr.radius, pr.half, pr.nest_radius, nbr,
                                             nbr_cnt)
        if not blocked:
            xy[0, i] = nx
            xy[1, i] = ny
            dist[i] += pr.step_len
            if goal == -4:
                run_left[i] -= pr.step_len
                if run_left[i] <= 0.0:
                    run_left[i] = 0.0
        else:
            rel = wrap(bearing - h)
            if abs(rel) <= 0.5 * math.pi:  # bumped: obstacle on the front half
                begin_avoidance(i, rel, rng.robot_key(k_step, i), mode, st.avoid_from, aiming, turn_left, pause_left,
                                run_left, pr.escape_every_bump, pr.kind == ALNS, pr.abandon_p, pr.pause_steps,
                                pr.escape_min, pr.escape_max)


@kernel_jit(inline="always")
def communicate(k_step, st, pr):
    """Phases 1–2: who broadcasts what, what each robot hears, one filter sample each (SPEC §4)."""
    n = pr.n
    mode = st.mode
    avoid_from = st.avoid_from
    seen_cnt = st.seen_cnt
    carried = st.carried
    bcast = st.bcast
    bct = st.bct
    for i in range(n):
        b = broadcast_signal(pr.bcast_rule, mode[i], avoid_from[i], seen_cnt[i], pr.capacity - carried[i])
        bcast[i] = b
        if b > 0:
            bct[i, b - 1] += 1
    sound_sums(st.counters[0], st.xy, st.bcast, pr.A0, pr.Ae, pr.alpha, pr.exact_exp, pr.pair_refresh, st.pair_d,
               st.pair_e, st.pair_at, st.S, st.V, st.cnt)
    if pr.noise_original:
        if pr.noise_x > 0.0:
            term_variance_original(st.xy, st.bcast, pr.A0, pr.Ae, pr.alpha, pr.noise_x, pr.orig_mu, pr.orig_sd,
                                   k_step, st.W)
        else:
            st.W[:, :] = 0.0
    else:
        W = st.W
        V = st.V
        for i in range(n):
            W[0, i] = pr.noise_var_coef * V[0, i]
            W[1, i] = pr.noise_var_coef * V[1, i]
    filter_sample(st.S, st.W, pr.queue, k_step, st.blk_sum, st.blk_var, st.blk_cnt, st.prev, st.curr, st.dI,
                  st.nblocks)


@kernel_jit(inline="always")
def step(st, pr):
    """Advance the whole swarm by one time step ``dt``."""
    k = st.counters[0]
    ks = rng.step_key(pr.seed, k)
    if pr.use_vision and k % pr.vis_every == 0:
        update_vision(ks, st.xy, st.heading, st.ghost, pr.targets, st.picked, pr.grid_nx, pr.cell, pr.half,
                      pr.cell_start, pr.cell_items, pr.range2, pr.skin, pr.fov_full, pr.fov_half, pr.fov_bug,
                      pr.p_s2s, pr.p_u2s, st.seen, st.seen_list, st.seen_cnt, st.scratch, st.cand, st.cand_cnt,
                      st.cand_at)
    if pr.use_sound:
        communicate(ks, st, pr)
    act_all(k, ks, st, pr)
    st.counters[0] = k + 1


@kernel_jit
def run_until(st, pr, step_limit):
    """Step until ``stop_count`` targets are picked or ``step_limit`` steps are done; returns the step count."""
    while st.counters[0] < step_limit and st.counters[1] < pr.stop_count:
        step(st, pr)
    return st.counters[0]
