"""A slow, obvious reference of one simulation step, in plain Python (and NumPy's exp).

It follows SPEC §3–5 line by line on a dict of NumPy arrays copied from the kernel's
records (engine and controller state) and a plain dict of parameters derived here from the
configuration (:func:`reference_params`, not from the engine's builder); random draws are recomputed here
from the counter-based scheme with Python integers (``RefRng``), independently of the
kernel's numba implementation. ``tests/test_engine_reference.py`` steps both from the same
random states and compares every array.
"""

from __future__ import annotations

import math

import numpy as np

MASK = (1 << 64) - 1
GOLDEN = 0x9E3779B97F4A7C15
GOLDEN2 = 0xD1B54A32D192ED03

SEARCH, ACQUIRE, HOME, AVOID, PICK, PARKED = range(6)
KINDS = {"rw": 0, "repatt": 1, "alns": 2}


def reference_params(cfg, seed: int, routes=None) -> dict:
    """Every number the reference step needs, from the config and SPEC's constants."""
    from swarmforage.worlds import resolve_targets

    from types import SimpleNamespace

    from swarmforage.config import LEGACY_CONTROLLER_FIELDS

    w, sw, cm, v, run = cfg.world, cfg.swarm, cfg.comm, cfg.vision, cfg.run
    # the controller section as serialised (each built-in writes the legacy field set; config.py)
    c = SimpleNamespace(**{**LEGACY_CONTROLLER_FIELDS, **cfg.to_dict()["controller"]})
    targets = np.asarray(resolve_targets(w), dtype=float)
    T = len(targets)
    return {
        "n": sw.n_robots, "T": T, "seed": seed, "kind": KINDS[c.kind], "targets": targets, "dt": run.dt,
        "use_vision": c.kind != "alns", "use_sound": c.kind == "repatt",
        "vis_every": int(round(1 / (v.rate_hz * run.dt))), "range2": v.range_m ** 2, "fov_bug": v.fov_wrap_bug,
        "fov_full": v.fov_deg >= 360.0, "fov_half": math.radians(v.fov_deg) / 2, "p_s2s": v.p_s2s, "p_u2s": v.p_u2s,
        "A0": cm.A0, "Ae": cm.Ae, "alpha": cm.alpha, "noise_original": cm.noise_form == "original",
        "noise_x": cm.noise, "orig_mu": cm.orig_noise_mean, "orig_sd": cm.orig_noise_std,
        "noise_var_coef": (cm.noise_rel_std * cm.noise) ** 2, "queue": cm.queue, "capacity": sw.capacity,
        "bcast_rule": 0 if c.broadcast_rule == "paper" else 1, "a_m": c.a_m, "a_d": c.a_d, "r_m": c.r_m,
        "r_d": c.r_d, "p_b": c.base_tumble, "tumble_mu": math.radians(c.tumble_mean_deg),
        "tumble_sigma": math.radians(c.tumble_std_deg), "home_none_left": c.home_when_none_left,
        "home_radius": 1.0, "pick_radius": 0.25, "pick_half_angle": math.radians(30.0), "nest_radius": 0.45,
        "turn_step": sw.turn_rate * run.dt, "turn_threshold": sw.turn_threshold,
        "pause_steps": int(round(sw.pause_before_turn / run.dt)), "pick_steps": int(round(c.pick_time / run.dt)),
        "radius": sw.radius, "half": w.arena_side / 2, "step_len": sw.speed * run.dt,
        "escape_every_bump": c.escape_run == "every_bump", "abandon_p": c.abandon_prob,
        "escape_min": c.escape_min, "escape_max": c.escape_max,
        "routes": np.full((sw.n_robots, 1), -2) if routes is None else np.asarray(routes),
    }
VISION, TUMBLE, NOISE, AVOID_P, NOISE_TERM = 1, 2, 3, 4, 5


# --------------------------------------------------------------------------- random draws
def mix(z: int) -> int:
    z &= MASK
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK
    return z ^ (z >> 31)


class RefRng:
    """Draws of robot ``robot`` in step ``step`` of the run with ``seed``."""

    def __init__(self, seed: int, step: int, robot: int):
        k_step = mix(mix((seed + GOLDEN) & MASK) ^ step)
        self.key = mix(k_step ^ (((robot + 1) * GOLDEN) & MASK))

    def uniform(self, purpose: int, index: int) -> float:
        h = mix(self.key ^ ((((purpose << 40) + index) * GOLDEN2) & MASK))
        return (h >> 11) * 2.0 ** -53

    def normal(self, purpose: int, index: int) -> float:
        u1 = self.uniform(purpose, 2 * index)
        u2 = self.uniform(purpose, 2 * index + 1)
        return math.sqrt(-2.0 * math.log(1.0 - u1)) * math.cos(2.0 * math.pi * u2)


def wrap(a: float) -> float:
    while a >= math.pi:
        a -= 2 * math.pi
    while a < -math.pi:
        a += 2 * math.pi
    return a


def limit(a: float, m: float) -> float:
    return max(-m, min(m, a))


# --------------------------------------------------------------------------- the step
def reference_step(s: dict, p: dict) -> None:
    """Advance state ``s`` (dict of arrays, modified in place) by one step under params ``p``."""
    reference_sense(s, p)
    reference_act(s, p)


def reference_sense(s: dict, p: dict) -> None:
    """The first half of a step: vision, then broadcast and hear (the step count does not change)."""
    n, T = p["n"], p["T"]
    k = int(s["counters"][0])
    seed = int(p["seed"])
    robots = [RefRng(seed, k, i) for i in range(n)]

    # 0. vision
    if p["use_vision"] and k % p["vis_every"] == 0:
        for i in range(n):
            if s["mode"][i] == PARKED:
                continue
            x, y, h = s["xy"][0, i], s["xy"][1, i], s["heading"][i]
            new = []
            for t in range(T):  # every target, no grid: the grid must not change the answer
                if s["picked"][t]:
                    continue
                dx, dy = p["targets"][t, 0] - x, p["targets"][t, 1] - y
                if dx * dx + dy * dy > p["range2"]:
                    continue
                if p["fov_bug"] or not p["fov_full"]:
                    b = math.atan2(dy, dx)
                    rel = b - h if p["fov_bug"] else wrap(b - h)
                    if abs(rel) > p["fov_half"]:
                        continue
                prob = p["p_s2s"] if s["seen"][i, t] else p["p_u2s"]
                seen_now = prob >= 1.0 or (prob > 0.0 and robots[i].uniform(VISION, t) < prob)
                if seen_now:
                    new.append(t)
            s["seen"][i, :] = 0
            s["seen"][i, new] = 1
            s["seen_cnt"][i] = len(new)
            s["seen_list"][i, :len(new)] = new

    # 1-2. broadcast and hear
    if p["use_sound"]:
        for i in range(n):
            s["bcast"][i] = broadcast(p, s, i)
            if s["bcast"][i]:
                s["bct"][i, s["bcast"][i] - 1] += 1
        for i in range(n):
            for sig in (0, 1):
                terms = []
                for j in range(n):
                    if j != i and s["bcast"][j] == sig + 1:
                        d = math.hypot(s["xy"][0, i] - s["xy"][0, j], s["xy"][1, i] - s["xy"][1, j])
                        terms.append((j, p["A0"] * np.exp(-p["alpha"] * d) + p["Ae"]))
                s["S"][sig, i] = sum(a for _, a in terms)
                s["cnt"][sig, i] = len(terms)
                if p["noise_original"]:
                    var = 0.0
                    for j, a in terms:
                        rel = p["noise_x"] * (p["orig_mu"] + p["orig_sd"] * robots[i].normal(NOISE_TERM, j))
                        var += (rel * a) ** 2
                else:
                    var = p["noise_var_coef"] * sum(a * a for _, a in terms)
                s["blk_sum"][sig, i] += s["S"][sig, i]
                s["blk_var"][sig, i] += var
            s["blk_cnt"][i] += 1
            if s["blk_cnt"][i] == p["queue"]:
                for sig in (0, 1):
                    mean = s["blk_sum"][sig, i] / p["queue"]
                    if s["blk_var"][sig, i] > 0:
                        mean += math.sqrt(s["blk_var"][sig, i]) / p["queue"] * robots[i].normal(NOISE, sig)
                    mean = max(mean, 0.0)
                    s["prev"][sig, i] = s["curr"][sig, i]
                    s["curr"][sig, i] = mean
                    s["dI"][sig, i] = mean - s["prev"][sig, i] if s["nblocks"][i] >= 1 else 0.0
                    s["blk_sum"][sig, i] = 0.0
                    s["blk_var"][sig, i] = 0.0
                s["blk_cnt"][i] = 0
                s["nblocks"][i] += 1


def reference_act(s: dict, p: dict) -> None:
    """The second half of the step :func:`reference_sense` began: every robot acts, the step count rises."""
    n = p["n"]
    k = int(s["counters"][0])
    seed = int(p["seed"])
    robots = [RefRng(seed, k, i) for i in range(n)]
    # 3. act
    for i in range(n):
        s["tis"][i, s["mode"][i]] += 1
        act(s, p, i, k, robots[i])
    s["counters"][0] = k + 1


def broadcast(p, s, i) -> int:
    mode, found = s["mode"][i], s["seen_cnt"][i]
    spare = p["capacity"] - s["carried"][i]
    if mode == PARKED:
        return 0
    if p["bcast_rule"] == 0:
        if mode in (HOME, AVOID):
            return 0
        if mode == SEARCH and found == 0:
            return 1
        return 2 if found > spare else 0
    searching = mode in (SEARCH, PICK) or (mode == AVOID and s["avoid_from"][i] == SEARCH)
    if found == 0 and searching:
        return 1
    return 2 if found > spare else 0


def tumble_p(p, s, i) -> float:
    g_r = g_a = 1.0
    if s["cnt"][0, i] > 0:
        if s["dI"][0, i] > 0:
            g_r = p["r_m"]
        elif s["dI"][0, i] < 0:
            g_r = 1.0 / p["r_d"]
    if s["cnt"][1, i] > 0:
        if s["dI"][1, i] > 0:
            g_a = 1.0 / p["a_d"]
        elif s["dI"][1, i] < 0:
            g_a = p["a_m"]
    return min(1.0, p["p_b"] * g_r * g_a)


def commit_turn(s, p, i, angle):
    s["turn_left"][i] = angle
    if p["pause_steps"] > 0:
        s["pause_left"][i] = p["pause_steps"]


def act(s, p, i, k, r: RefRng) -> None:
    mode = s["mode"][i]
    if mode == PARKED:
        return
    if mode == PICK:
        s["pick_left"][i] -= 1
        if s["pick_left"][i] <= 0:
            s["mode"][i] = SEARCH
        return
    if s["pause_left"][i] > 0:
        s["pause_left"][i] -= 1
        return
    if s["turn_left"][i] != 0.0:
        turn = limit(s["turn_left"][i], p["turn_step"])
        s["heading"][i] = wrap(s["heading"][i] + turn)
        s["turn_left"][i] -= turn
        if abs(s["turn_left"][i]) < 1e-12:
            s["turn_left"][i] = 0.0
        return
    escaping = mode == AVOID and s["run_left"][i] > 0.0
    goal = None
    if not escaping:
        if mode == AVOID:
            mode = s["mode"][i] = SEARCH
        if p["kind"] == 2:
            goal = next_waypoint(s, p, i)
            if s["mode"][i] == PARKED:
                return
        else:
            full = s["carried"][i] >= p["capacity"]
            none_left = p["home_none_left"] and s["carried"][i] > 0 and s["counters"][1] == p["T"]
            if mode == HOME or full or none_left:
                if s["xy"][0, i] ** 2 + s["xy"][1, i] ** 2 <= p["home_radius"] ** 2:
                    s["counters"][2] += s["carried"][i]
                    s["carried"][i] = 0
                    s["mode"][i] = SEARCH
                    s["aiming"][i] = False
                    commit_turn(s, p, i, math.pi)
                    return
                s["mode"][i] = HOME
                goal = "nest"
            elif s["seen_cnt"][i] > 0:
                s["mode"][i] = ACQUIRE
                seen = [int(t) for t in s["seen_list"][i, :s["seen_cnt"][i]]]
                dists = [(p["targets"][t, 0] - s["xy"][0, i]) ** 2 + (p["targets"][t, 1] - s["xy"][1, i]) ** 2
                         for t in seen]
                goal = seen[int(np.argmin(dists))]
            else:
                s["mode"][i] = SEARCH
                s["aiming"][i] = False
                pt = tumble_p(p, s, i) if p["use_sound"] else p["p_b"]
                s["p_t"][i] = pt
                if r.uniform(TUMBLE, 0) < pt:
                    delta = wrap(p["tumble_mu"] + p["tumble_sigma"] * r.normal(TUMBLE, 1))
                    if abs(delta) > p["turn_threshold"]:
                        commit_turn(s, p, i, delta)
                        return
                    s["heading"][i] = wrap(s["heading"][i] + delta)
    if goal is not None:
        gx, gy = (0.0, 0.0) if goal == "nest" else (p["targets"][goal, 0], p["targets"][goal, 1])
        dx, dy = gx - s["xy"][0, i], gy - s["xy"][1, i]
        err = wrap(math.atan2(dy, dx) - s["heading"][i])
        if goal != "nest" and math.hypot(dx, dy) <= p["pick_radius"] and abs(err) < p["pick_half_angle"]:
            if not s["picked"][goal]:
                grab(s, p, i, goal, k)
                if p["kind"] == 2:
                    s["route_pos"][i] += 1
            return
        if abs(err) > p["turn_threshold"]:
            if not s["aiming"][i]:
                s["aiming"][i] = True
                if p["pause_steps"] > 0:
                    s["pause_left"][i] = p["pause_steps"]
                    return
            s["heading"][i] = wrap(s["heading"][i] + limit(err, p["turn_step"]))
            return
        s["aiming"][i] = False
        s["heading"][i] = wrap(s["heading"][i] + limit(err, p["turn_step"]))
    drive(s, p, i, r, escaping)


def next_waypoint(s, p, i):
    routes = p["routes"]
    while True:
        w = routes[i, s["route_pos"][i]] if s["route_pos"][i] < routes.shape[1] else -2
        if w == -2:
            s["mode"][i] = PARKED
            return None
        if w == -1:
            if s["xy"][0, i] ** 2 + s["xy"][1, i] ** 2 <= p["home_radius"] ** 2:
                s["counters"][2] += s["carried"][i]
                s["carried"][i] = 0
                s["route_pos"][i] += 1
                continue
            s["mode"][i] = HOME
            return "nest"
        if s["picked"][w]:
            s["route_pos"][i] += 1
            continue
        s["mode"][i] = ACQUIRE
        return int(w)


def grab(s, p, i, t, k):
    s["picked"][t] = 1
    s["pick_time"][t] = (k + 1) * p["dt"]
    s["picked_by"][t] = i
    s["counters"][1] += 1
    s["carried"][i] += 1
    s["picks"][i] += 1
    if s["seen"][i, t]:
        s["seen"][i, t] = 0
        lst = [int(x) for x in s["seen_list"][i, :s["seen_cnt"][i]]]
        q = lst.index(t)
        lst[q] = lst[-1]
        lst.pop()
        s["seen_list"][i, :len(lst)] = lst
        s["seen_cnt"][i] = len(lst)
    s["mode"][i] = PICK
    s["pick_left"][i] = p["pick_steps"]
    s["aiming"][i] = False


def obstacle(s, p, i, nx, ny):
    """(penetration, world bearing) of the deepest overlap at the proposed centre, or None."""
    x, y = s["xy"][0, i], s["xy"][1, i]
    r, lim = p["radius"], p["half"] - p["radius"]
    cands = [(nx - lim, 0.0), (-lim - nx, math.pi), (ny - lim, math.pi / 2), (-lim - ny, -math.pi / 2)]
    clear = p["nest_radius"] + r
    if math.hypot(nx, ny) < clear:
        cands.append((clear - math.hypot(nx, ny), math.atan2(-y, -x)))
    best_j, best_d = None, None
    for j in range(p["n"]):
        if j == i or s["mode"][j] == PARKED:
            continue
        d = math.hypot(s["xy"][0, j] - nx, s["xy"][1, j] - ny)
        if best_d is None or d < best_d:
            best_j, best_d = j, d
    if best_j is not None and best_d < 2 * r:
        cands.append((2 * r - best_d, math.atan2(s["xy"][1, best_j] - y, s["xy"][0, best_j] - x)))
    pen, bearing = 0.0, 0.0
    for c_pen, c_bearing in cands:  # first of equal penetrations wins, as in the kernel
        if c_pen > pen:
            pen, bearing = c_pen, c_bearing
    return (pen, bearing) if pen > 0 else None


def drive(s, p, i, r: RefRng, escaping: bool) -> None:
    h = s["heading"][i]
    nx = s["xy"][0, i] + p["step_len"] * math.cos(h)
    ny = s["xy"][1, i] + p["step_len"] * math.sin(h)
    hit = obstacle(s, p, i, nx, ny)
    if hit is None:
        s["xy"][0, i], s["xy"][1, i] = nx, ny
        s["dist"][i] += p["step_len"]
        if escaping:
            s["run_left"][i] = max(0.0, s["run_left"][i] - p["step_len"])
        return
    rel = wrap(hit[1] - h)
    if abs(rel) > math.pi / 2:
        return
    origin = s["avoid_from"][i] if s["mode"][i] == AVOID else s["mode"][i]
    full = True
    if not p["escape_every_bump"]:
        if origin == ACQUIRE and p["kind"] != 2:
            if r.uniform(AVOID_P, 3) >= p["abandon_p"]:
                return
        elif origin == SEARCH:
            full = False
    if rel < -math.radians(30):
        turn = math.radians(45)
    elif rel > math.radians(30):
        turn = -math.radians(45)
    else:
        turn = math.radians(90 + 90 * r.uniform(AVOID_P, 1))
        turn = turn if r.uniform(AVOID_P, 0) < 0.5 else -turn
    s["mode"][i] = AVOID
    s["avoid_from"][i] = origin
    s["aiming"][i] = False
    commit_turn(s, p, i, turn)
    length = p["escape_min"] + (p["escape_max"] - p["escape_min"]) * r.uniform(AVOID_P, 2)
    s["run_left"][i] = length if full else 0.0
