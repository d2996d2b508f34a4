"""Compiled kernels of the planner: route metrics, removal and insertion.

No Python objects here: plain arrays and scalars (the public wrappers live in
:mod:`.state` and :mod:`.operators`). Random numbers are drawn by the callers from the
planner's generator and passed in as arrays, so every draw comes from one explicit stream.

Layout shared by all kernels
----------------------------
``D : (T + 1 + n, T + 1 + n)`` distance matrix, m: rows ``0 … T−1`` the targets, row ``T``
the nest, row ``T + 1 + r`` the start of robot ``r``.

``seq : (n, Lmax) int32`` — robot ``r``'s waypoints are ``seq[r, :lens[r]]``: target
indices, or ``-1`` (nest) between two trips. The return after the last trip is implicit,
so a stored route never starts or ends with ``-1`` and never holds two ``-1`` in a row.

``path : (n,)`` length from the start to the robot's last target, m; ``cnt : (n,)`` its
number of pickups. Robot ``r``'s last pickup happens at
``T_r = path[r] / v + (cnt[r] − 1)·service`` (0 for an idle robot).
"""

from __future__ import annotations

import numpy as np
from numba import njit

#: Insertion kinds: one target at a position, or a new single-target trip there.
INSERT_ONE = 0  # ... a, j, b ...
INSERT_TRIP_AFTER = 1  # ... a, -1, j [, -1, b ...]: new trip after the one ending at the position
INSERT_TRIP_FIRST = 2  # j, -1, b ...: new first trip


@njit(cache=True)
def _pt(node, n_targets):
    """Row of ``D`` for a stored waypoint: the target itself, or the nest for ``-1``."""
    return node if node >= 0 else n_targets


@njit(cache=True)
def route_metrics(seq, lens, D, n_targets, r):
    """``(path, cnt)`` of robot ``r``: length to its last target (m) and number of pickups."""
    prev = n_targets + 1 + r
    path = 0.0
    cnt = 0
    for i in range(lens[r]):
        q = _pt(seq[r, i], n_targets)
        path += D[prev, q]
        prev = q
        if seq[r, i] >= 0:
            cnt += 1
    return path, cnt


@njit(cache=True)
def finish_time(path, cnt, speed, service):
    """Time of a robot's last pickup, s (0 for an idle robot)."""
    if cnt == 0:
        return 0.0
    return path / speed + (cnt - 1) * service


@njit(cache=True)
def finish_times(path, cnt, speed, service):
    """:func:`finish_time` of every robot, ``(n,)`` s."""
    out = np.empty(len(path))
    for r in range(len(path)):
        out[r] = finish_time(path[r], cnt[r], speed, service)
    return out


@njit(cache=True)
def evaluate(seq, lens, D, n_targets, speed, service, path, cnt):
    """Fill ``path``/``cnt`` for every robot; return ``(makespan s, total distance m)``."""
    makespan = 0.0
    dist = 0.0
    for r in range(seq.shape[0]):
        p, c = route_metrics(seq, lens, D, n_targets, r)
        path[r] = p
        cnt[r] = c
        if c > 0:
            makespan = max(makespan, finish_time(p, c, speed, service))
            dist += p + D[seq[r, lens[r] - 1], n_targets]
    return makespan, dist


# --------------------------------------------------------------------------- removal
@njit(cache=True)
def remove_targets(seq, lens, remove_mask):
    """Delete every target ``j`` with ``remove_mask[j]`` and drop the empty trips left behind."""
    for r in range(seq.shape[0]):
        out = 0
        for i in range(lens[r]):
            node = seq[r, i]
            if node >= 0 and remove_mask[node]:
                continue
            if node == -1 and (out == 0 or seq[r, out - 1] == -1):
                continue  # a separator at the start or after another one: empty trip
            seq[r, out] = node
            out += 1
        if out > 0 and seq[r, out - 1] == -1:
            out -= 1
        for i in range(out, lens[r]):
            seq[r, i] = -2
        lens[r] = out


@njit(cache=True)
def removal_savings(seq, lens, D, n_targets, savings):
    """``savings[j]``: distance saved by taking visited target ``j`` out of its route, m.

    The detour ``d(a, j) + d(j, b) − d(a, b)`` with ``a``, ``b`` its neighbours (the final
    return to the nest counts as the neighbour after the last target).
    """
    for r in range(seq.shape[0]):
        L = lens[r]
        for i in range(L):
            j = seq[r, i]
            if j < 0:
                continue
            a = n_targets + 1 + r if i == 0 else _pt(seq[r, i - 1], n_targets)
            b = n_targets if i == L - 1 else _pt(seq[r, i + 1], n_targets)
            savings[j] = D[a, j] + D[j, b] - D[a, b]


@njit(cache=True)
def pick_ranked(order, u, power, q):
    """Pick ``q`` items of ``order`` (best first), each at rank ``floor(u^power · remaining)``.

    The randomised selection of Ropke & Pisinger (2006): ``power = 1`` is uniform, a large
    ``power`` almost always takes the best remaining item.
    """
    pool = order.copy()
    m = len(pool)
    out = np.empty(q, dtype=np.int64)
    for t in range(q):
        idx = int(u[t] ** power * m)
        if idx >= m:
            idx = m - 1
        out[t] = pool[idx]
        for i in range(idx, m - 1):
            pool[i] = pool[i + 1]
        m -= 1
    return out


@njit(cache=True)
def shaw_pick(visited, D, seed_pos, u_from, u_rank, power, q):
    """Related (Shaw) removal: ``q`` visited targets close to each other.

    Starts from ``visited[seed_pos]``; then, ``q − 1`` times, takes a random target already
    chosen (``u_from``), ranks the rest by their distance to it and picks the rank
    ``floor(u_rank^power · remaining)``.
    """
    m = len(visited)
    pool = visited.copy()
    out = np.empty(q, dtype=np.int64)
    out[0] = pool[seed_pos]
    pool[seed_pos] = pool[m - 1]
    m -= 1
    key = np.empty(m)
    work = np.empty(m, dtype=np.int64)
    for t in range(1, q):
        ref = out[int(u_from[t] * t)]
        for i in range(m):
            key[i] = D[ref, pool[i]]
        pos = _kth_smallest(key, m, min(int(u_rank[t] ** power * m), m - 1), work)
        out[t] = pool[pos]
        pool[pos] = pool[m - 1]
        m -= 1
    return out


@njit(cache=True)
def _kth_smallest(key, m, kth, work):
    """Position in ``key[:m]`` of its ``kth`` smallest value (0-based; quickselect, middle pivot)."""
    for i in range(m):
        work[i] = i
    lo, hi = 0, m - 1
    while lo < hi:
        pivot = key[work[(lo + hi) // 2]]
        i, j = lo, hi
        while i <= j:
            while key[work[i]] < pivot:
                i += 1
            while key[work[j]] > pivot:
                j -= 1
            if i <= j:
                work[i], work[j] = work[j], work[i]
                i += 1
                j -= 1
        if kth <= j:
            hi = j
        elif kth >= i:
            lo = i
        else:
            break
    return work[kth]


# --------------------------------------------------------------------------- insertion
@njit(cache=True)
def route_options(seq, lens, D, n_targets, r, capacity, opt):
    """Tabulate the ways of adding one target to robot ``r``; return how many there are.

    Row ``o`` of ``opt`` (float64, shape ``(≥ 2·lens[r] + 2, 7)``) holds
    ``a, b, c_path, bd, c_dist, pos, kind`` such that adding target ``j`` by option ``o``
    lengthens the path to the last pickup by ``D[a, j] + D[j, b] + c_path`` (no second
    term when ``b < 0``) and the total distance by ``D[a, j] + D[j, bd] + c_dist``:

    ============================  =========================  ===========================
    option                        path to last pickup        total distance
    ============================  =========================  ===========================
    ``a, j, b`` inside a trip     ``a→j→b − a→b``            same
    ``…, a, j`` at the end        ``a→j``                    ``a→j→nest − a→nest``
    ``…, a, −1, j`` new last trip ``a→nest→j``               ``nest→j→nest``
    ``−1, j, −1`` between trips   ``nest→j→nest``            same
    ``j, −1, b, …`` new 1st trip  ``s→j→nest→b − s→b``       same
    ============================  =========================  ===========================

    A one-target option is listed only when its trip holds fewer than ``capacity`` targets.
    """
    L = lens[r]
    nest = n_targets
    start = n_targets + 1 + r
    m = 0
    if L == 0:
        opt[0, 0], opt[0, 1], opt[0, 2], opt[0, 3], opt[0, 4] = start, -1, 0.0, nest, 0.0
        opt[0, 5], opt[0, 6] = 0, INSERT_ONE
        return 1
    i = 0
    while i <= L:  # one trip, nodes [s, i), per pass; then its separator (or the end) at i
        s = i
        while i < L and seq[r, i] >= 0:
            i += 1
        if i - s < capacity:
            for p in range(s, i + 1):  # positions that join this trip
                a = start if p == 0 else _pt(seq[r, p - 1], n_targets)
                if p == L:
                    opt[m, 0], opt[m, 1], opt[m, 2], opt[m, 3], opt[m, 4] = a, -1, 0.0, nest, -D[a, nest]
                else:
                    b = _pt(seq[r, p], n_targets)
                    opt[m, 0], opt[m, 1], opt[m, 2], opt[m, 3], opt[m, 4] = a, b, -D[a, b], b, -D[a, b]
                opt[m, 5], opt[m, 6] = p, INSERT_ONE
                m += 1
        if i == L:
            last = _pt(seq[r, L - 1], n_targets)
            opt[m, 0], opt[m, 1], opt[m, 2], opt[m, 3], opt[m, 4] = nest, -1, D[last, nest], nest, 0.0
        else:
            opt[m, 0], opt[m, 1], opt[m, 2], opt[m, 3], opt[m, 4] = nest, nest, 0.0, nest, 0.0
        opt[m, 5], opt[m, 6] = i, INSERT_TRIP_AFTER
        m += 1
        i += 1
    b = _pt(seq[r, 0], n_targets)
    c = D[nest, b] - D[start, b]
    opt[m, 0], opt[m, 1], opt[m, 2], opt[m, 3], opt[m, 4] = start, nest, c, nest, c
    opt[m, 5], opt[m, 6] = 0, INSERT_TRIP_FIRST
    return m + 1


@njit(cache=True)
def best_option(opt, m, D, j, path_r, cnt_r, speed, service, makespan, dist_weight):
    """Cheapest of the ``m`` options of :func:`route_options` for target ``j``.

    Each option is scored ``max(T_r', M) + dist_weight · Δdist``, ``T_r'`` the robot's new
    last-pickup time and ``M`` a reference makespan (see :func:`repair`): an option that keeps
    the robot within ``M`` costs only its added distance; beyond, its new finish time counts,
    as in the objective (makespan first, distance as tie-break).

    Returns ``(cost, option index, Δpath m, T_r' s)``.
    """
    best = np.inf
    best_o = -1
    best_dp = 0.0
    best_t = 0.0
    base = path_r / speed + cnt_r * service
    for o in range(m):
        a = int(opt[o, 0])
        b = int(opt[o, 1])
        daj = D[a, j]
        dp = daj + opt[o, 2]
        if b >= 0:
            dp += D[j, b]
        t_new = base + dp / speed
        cost = max(t_new, makespan) + dist_weight * (daj + D[j, int(opt[o, 3])] + opt[o, 4])
        if cost < best:
            best, best_o, best_dp, best_t = cost, o, dp, t_new
    return best, best_o, best_dp, best_t


@njit(cache=True)
def apply_insertion(seq, lens, r, j, pos, kind):
    """Write an insertion (position and kind from :func:`route_options`) into ``seq``."""
    L = lens[r]
    width = 1 if kind == INSERT_ONE else 2
    for i in range(L - 1, pos - 1, -1):
        seq[r, i + width] = seq[r, i]
    if kind == INSERT_ONE:
        seq[r, pos] = j
    elif kind == INSERT_TRIP_AFTER:
        seq[r, pos] = -1
        seq[r, pos + 1] = j
    else:
        seq[r, pos] = j
        seq[r, pos + 1] = -1
    lens[r] = L + width


@njit(cache=True)
def _fill_column(seq, lens, D, n_targets, r, pool, alive, path, cnt, speed, service, capacity,
                 makespan, dist_weight, opt, cost, choice, d_path, t_new):
    """Best option of every live pool target for robot ``r``; ``choice[c, r] = (pos, kind)``."""
    if lens[r] + 2 > seq.shape[1]:
        for c in range(len(pool)):
            cost[c, r] = np.inf
        return
    m = route_options(seq, lens, D, n_targets, r, capacity, opt)
    for c in range(len(pool)):
        if not alive[c]:
            continue
        cst, o, dp, t = best_option(opt, m, D, pool[c], path[r], cnt[r], speed, service, makespan, dist_weight)
        cost[c, r] = cst
        d_path[c, r] = dp
        t_new[c, r] = t
        choice[c, r, 0] = int(opt[o, 5])
        choice[c, r, 1] = int(opt[o, 6])


@njit(cache=True)
def repair(seq, lens, path, cnt, D, n_targets, pool, need, regret, speed, service, capacity,
           dist_weight):
    """Insert ``need`` targets of ``pool`` one at a time (greedy or regret-``regret``).

    Greedy (``regret <= 1``) takes, each time, the (target, robot) pair of least insertion
    cost (see :func:`best_option`). Regret-``h`` considers only the ``need − done`` pool
    targets of least cost (the plan needs exactly that many more, so a far target with a
    large regret is not forced in) and takes among them the one with the largest
    ``Σ_{i=2..h} (c_i − c_1)``, ``c_i`` its ``i``-th cheapest robot.

    The reference makespan ``M`` of the costs is the makespan of the plan handed in (the
    destroyed plan) and stays fixed, so after an insertion into robot ``r`` only robot
    ``r``'s costs change. (Raising ``M`` whenever an insertion exceeds it would re-cost every
    robot; that took three times as long and gave no better plans in our trials.)

    ``path`` and ``cnt`` are updated in place; returns nothing.
    """
    n = seq.shape[0]
    P = len(pool)
    cost = np.full((P, n), np.inf)
    d_path = np.zeros((P, n))
    t_new = np.zeros((P, n))
    choice = np.zeros((P, n, 2), dtype=np.int64)
    alive = np.ones(P, dtype=np.bool_)
    opt = np.empty((2 * seq.shape[1] + 2, 7))
    makespan = 0.0
    for r in range(n):
        makespan = max(makespan, finish_time(path[r], cnt[r], speed, service))
    for r in range(n):
        _fill_column(seq, lens, D, n_targets, r, pool, alive, path, cnt, speed, service, capacity,
                     makespan, dist_weight, opt, cost, choice, d_path, t_new)
    best_c = np.empty(P)  # least cost of each pool target over robots (inf once inserted)
    best_r = np.empty(P, dtype=np.int64)
    for c in range(P):
        best_r[c] = np.argmin(cost[c])
        best_c[c] = cost[c, best_r[c]]
    for done in range(need):
        if regret <= 1:
            chosen = int(np.argmin(best_c))
        else:
            chosen = _regret_choice(cost, best_c, need - done, regret)
        r_star = best_r[chosen]
        if best_c[chosen] == np.inf:
            raise ValueError("no feasible insertion (route array too short)")
        apply_insertion(seq, lens, r_star, pool[chosen], choice[chosen, r_star, 0], choice[chosen, r_star, 1])
        path[r_star] += d_path[chosen, r_star]
        cnt[r_star] += 1
        alive[chosen] = False
        best_c[chosen] = np.inf
        _fill_column(seq, lens, D, n_targets, r_star, pool, alive, path, cnt, speed, service, capacity,
                     makespan, dist_weight, opt, cost, choice, d_path, t_new)
        for c in range(P):
            if not alive[c]:
                continue
            if cost[c, r_star] < best_c[c]:
                best_c[c] = cost[c, r_star]
                best_r[c] = r_star
            elif best_r[c] == r_star:  # its best robot got dearer: look again
                best_r[c] = np.argmin(cost[c])
                best_c[c] = cost[c, best_r[c]]


@njit(cache=True)
def _regret_choice(cost, best_c, still_needed, h):
    """Among the ``still_needed`` cheapest live targets, the one of largest regret-``h``."""
    order = np.argsort(best_c)
    n = cost.shape[1]
    top = np.empty(h)
    chosen = -1
    best_regret = -1.0
    best_first = np.inf
    for oi in range(min(still_needed, len(order))):
        c = order[oi]
        if best_c[c] == np.inf:
            break
        for i in range(h):
            top[i] = np.inf
        for r in range(n):  # the h smallest costs of c over robots
            x = cost[c, r]
            if x < top[h - 1]:
                i = h - 1
                while i > 0 and top[i - 1] > x:
                    top[i] = top[i - 1]
                    i -= 1
                top[i] = x
        reg = 0.0
        for i in range(1, h):
            reg += (top[i] - top[0]) if top[i] < np.inf else 1e12
        if reg > best_regret or (reg == best_regret and best_c[c] < best_first):
            best_regret = reg
            best_first = best_c[c]
            chosen = c
    return chosen
