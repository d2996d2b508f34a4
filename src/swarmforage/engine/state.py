"""Kernel inputs as flat arrays: :class:`Params` (fixed for a run) and :class:`State` (mutated by each step).

Built once from a :class:`~swarmforage.config.SimConfig` by :func:`build_params` and
:func:`initial_state`; the kernel sees only these NamedTuples of scalars and arrays.
Shapes: ``n`` robots, ``T`` targets, ``L`` route length.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..config import SimConfig
from ..controllers import CONTROLLER_CODES
from ..models.comm import EXP_NEG_MIN, pair_refresh_steps
from ..worlds import resolve_starts, resolve_targets
from .perception import build_grid

NEST_RADIUS = 0.45  # m, solid disc at the origin (SPEC §1)
HOME_RADIUS = 1.0  # m, a robot is home when its centre is this close to the origin
PICK_RADIUS = 0.25  # m, target within this of the robot's centre (and in front) is grabbed
PICK_HALF_ANGLE = math.radians(30.0)  # rad, "in front": heading error below this
VISION_SKIN = 0.5  # m; candidate lists are rebuilt after a robot moves this far (~33 steps)
ROBOT_SKIN = 1.0  # m; robot neighbour lists reach 2r + this, rebuilt after a move of ~half of it (~32 steps)


class Params(NamedTuple):
    seed: np.uint64
    n: int
    T: int
    dt: float  # s
    half: float  # m, L/2
    radius: float  # m
    nest_radius: float  # m
    home_radius: float  # m
    pick_radius: float  # m
    pick_half_angle: float  # rad
    step_len: float  # m driven per step, v·dt
    turn_step: float  # rad turned per step in place, ω·dt
    turn_threshold: float  # rad
    pause_steps: int  # steps standing before each in-place turn
    capacity: int
    kind: int  # CONTROLLER_CODES
    a_m: float
    a_d: float
    r_m: float
    r_d: float
    p_b: float
    tumble_mu: float  # rad
    tumble_sigma: float  # rad
    pick_steps: int
    escape_min: float  # m
    escape_max: float  # m
    escape_every_bump: bool
    abandon_p: float
    bcast_rule: int  # 0 paper, 1 original
    home_none_left: bool
    use_sound: bool
    A0: float
    Ae: float
    alpha: float  # 1/m
    exact_exp: bool
    pair_refresh: int  # steps between exact recomputations of the pair factors (1: every step)
    noise_original: bool
    noise_var_coef: float  # (c·x)^2, paper form
    noise_x: float
    orig_mu: float
    orig_sd: float
    queue: int
    use_vision: bool
    vis_every: int  # steps between vision updates
    p_s2s: float
    p_u2s: float
    range2: float  # m^2
    skin: float  # m, margin of the vision candidate lists
    fov_full: bool
    fov_half: float  # rad
    fov_bug: bool
    stop_count: int
    max_steps: int
    targets: np.ndarray  # (T, 2) m
    grid_nx: int
    cell: float  # m
    cell_start: np.ndarray  # (nx*nx + 1,)
    cell_items: np.ndarray  # (T,)
    routes: np.ndarray  # (n, L) int64: target >= 0, -1 nest, -2 end
    nbr_reach2: float  # m^2, (2r + skin)^2: reach of the robot neighbour lists
    nbr_move2: float  # m^2, (skin/2 - v dt)^2: a move farther than this rebuilds them


class State(NamedTuple):
    xy: np.ndarray  # (2, n) m: row 0 x, row 1 y (contiguous rows for the vectorised loops)
    heading: np.ndarray  # (n,) rad in [-pi, pi)
    cos_h: np.ndarray  # (n,) cos(trig_h), a cache
    sin_h: np.ndarray  # (n,) sin(trig_h)
    trig_h: np.ndarray  # (n,) heading the cache was computed for (NaN: none)
    mode: np.ndarray  # (n,) int64, codes of result.STATE_NAMES
    avoid_from: np.ndarray  # (n,) int64, mode a robot was in when its avoidance began
    turn_left: np.ndarray  # (n,) rad of a committed in-place turn still to do
    aiming: np.ndarray  # (n,) bool, turning in place toward a goal point
    pause_left: np.ndarray  # (n,) int64 steps
    run_left: np.ndarray  # (n,) m of escape run still to drive
    pick_left: np.ndarray  # (n,) int64 steps of the pick stop
    carried: np.ndarray  # (n,) int64
    seen: np.ndarray  # (n, T) uint8 chain state
    seen_list: np.ndarray  # (n, T) int64, first seen_cnt[i] entries are the seen targets
    seen_cnt: np.ndarray  # (n,) int64 = found
    scratch: np.ndarray  # (T,) int64 work space
    cand: np.ndarray  # (n, T) int64 vision candidates: targets within range + skin of cand_at
    cand_cnt: np.ndarray  # (n,) int64
    cand_at: np.ndarray  # (2, n) m, where each candidate list was built (NaN: not yet)
    bcast: np.ndarray  # (n,) int64: 0 silent, 1 repulsion, 2 attraction
    S: np.ndarray  # (2, n) this step's noise-free sums per signal
    V: np.ndarray  # (2, n) sums of squares
    W: np.ndarray  # (2, n) original-form noise variance
    cnt: np.ndarray  # (2, n) int64 sources heard
    pair_d: np.ndarray  # (n, n) m, d[j, i] from source j to listener i at step pair_at[j]
    pair_e: np.ndarray  # (n, n) exp(-alpha d[j, i]) at that step
    pair_at: np.ndarray  # (n,) int64 step row j was last computed (-2: never)
    blk_sum: np.ndarray  # (2, n)
    blk_var: np.ndarray  # (2, n)
    blk_cnt: np.ndarray  # (n,) int64
    prev: np.ndarray  # (2, n)
    curr: np.ndarray  # (2, n)
    dI: np.ndarray  # (2, n)
    nblocks: np.ndarray  # (n,) int64
    p_t: np.ndarray  # (n,) last tumble probability
    route_pos: np.ndarray  # (n,) int64
    ghost: np.ndarray  # (n,) 0, or 1e30 for parked robots (out of collisions)
    nbr: np.ndarray  # (n, n) int64 robot neighbour lists: robots within 2r + skin of nbr_at
    nbr_cnt: np.ndarray  # (n,) int64
    nbr_at: np.ndarray  # (2, n) m, where each robot was at the last build (NaN: not yet)
    picked: np.ndarray  # (T,) uint8
    pick_time: np.ndarray  # (T,) s, NaN
    picked_by: np.ndarray  # (T,) int64, -1
    dist: np.ndarray  # (n,) m
    picks: np.ndarray  # (n,) int64
    tis: np.ndarray  # (n, 6) int64 steps per mode
    bct: np.ndarray  # (n, 2) int64 steps per broadcast signal
    counters: np.ndarray  # (3,) int64: step, picked, delivered


def build_params(config: SimConfig, seed: int, routes: np.ndarray | None = None) -> Params:
    """Flatten a validated config (and, for ``alns``, its routes) into kernel parameters."""
    w, sw, c, cm, v, run = config.world, config.swarm, config.controller, config.comm, config.vision, config.run
    targets = np.ascontiguousarray(resolve_targets(w), dtype=np.float64)
    T = targets.shape[0]
    nx, cell, cstart, citems = build_grid(targets, w.arena_side, v.range_m + VISION_SKIN)
    kind = CONTROLLER_CODES[c.kind]
    if routes is None:
        routes = np.full((sw.n_robots, 1), -2, dtype=np.int64)
    a_m, a_d, r_m, r_d = c.effective_gains
    diag = math.sqrt(2.0) * w.arena_side
    step_len = sw.speed * run.dt
    robot_skin = max(ROBOT_SKIN, 4.0 * step_len)  # skin/2 - step >= step > 0
    return Params(
        seed=np.uint64(seed), n=sw.n_robots, T=T, dt=run.dt, half=w.arena_side / 2.0, radius=sw.radius,
        nest_radius=NEST_RADIUS, home_radius=HOME_RADIUS, pick_radius=PICK_RADIUS, pick_half_angle=PICK_HALF_ANGLE,
        step_len=step_len, turn_step=sw.turn_rate * run.dt, turn_threshold=sw.turn_threshold,
        pause_steps=int(round(sw.pause_before_turn / run.dt)), capacity=sw.capacity, kind=kind,
        a_m=a_m, a_d=a_d, r_m=r_m, r_d=r_d, p_b=c.base_tumble,
        tumble_mu=math.radians(c.tumble_mean_deg), tumble_sigma=math.radians(c.tumble_std_deg),
        pick_steps=int(round(c.pick_time / run.dt)), escape_min=c.escape_min, escape_max=c.escape_max,
        escape_every_bump=c.escape_run == "every_bump", abandon_p=c.abandon_prob,
        bcast_rule=0 if c.broadcast_rule == "paper" else 1, home_none_left=c.home_when_none_left,
        use_sound=c.kind == "repatt", A0=cm.A0, Ae=cm.Ae, alpha=cm.alpha,
        exact_exp=-cm.alpha * diag < EXP_NEG_MIN, pair_refresh=pair_refresh_steps(cm.alpha, step_len),
        noise_original=cm.noise_form == "original",
        noise_var_coef=(cm.noise_rel_std * cm.noise) ** 2, noise_x=cm.noise,
        orig_mu=cm.orig_noise_mean, orig_sd=cm.orig_noise_std, queue=cm.queue,
        use_vision=c.kind != "alns", vis_every=int(round(1.0 / (v.rate_hz * run.dt))) or 1,
        p_s2s=v.p_s2s, p_u2s=v.p_u2s, range2=v.range_m ** 2, skin=VISION_SKIN, fov_full=v.fov_deg >= 360.0,
        fov_half=math.radians(v.fov_deg) / 2.0, fov_bug=v.fov_wrap_bug,
        stop_count=min(T, int(math.ceil(run.stop_fraction * T - 1e-9))),
        max_steps=int(round(run.max_time / run.dt)), targets=targets, grid_nx=nx, cell=cell,
        cell_start=cstart, cell_items=citems, routes=np.ascontiguousarray(routes, dtype=np.int64),
        nbr_reach2=(2.0 * sw.radius + robot_skin) ** 2, nbr_move2=(robot_skin / 2.0 - step_len) ** 2,
    )


def initial_state(config: SimConfig, params: Params) -> State:
    """All robots searching at their start poses, nothing seen, nothing picked."""
    n, T = params.n, params.T
    starts = resolve_starts(config.world, n)
    f = lambda *shape: np.zeros(shape, dtype=np.float64)  # noqa: E731
    i = lambda *shape: np.zeros(shape, dtype=np.int64)  # noqa: E731
    heading = (starts[:, 2] + math.pi) % (2 * math.pi) - math.pi
    return State(
        xy=np.ascontiguousarray(starts[:, :2].T, dtype=np.float64), heading=heading.astype(np.float64),
        cos_h=f(n), sin_h=f(n), trig_h=np.full(n, np.nan),
        mode=i(n), avoid_from=i(n), turn_left=f(n), aiming=np.zeros(n, dtype=np.bool_), pause_left=i(n),
        run_left=f(n), pick_left=i(n), carried=i(n), seen=np.zeros((n, T), dtype=np.uint8), seen_list=i(n, T),
        seen_cnt=i(n), scratch=i(T), cand=i(n, T), cand_cnt=i(n), cand_at=np.full((2, n), np.nan), bcast=i(n), S=f(2, n), V=f(2, n), W=f(2, n), cnt=i(2, n),
        pair_d=f(n, n), pair_e=f(n, n), pair_at=np.full(n, -2, dtype=np.int64),
        blk_sum=f(2, n), blk_var=f(2, n), blk_cnt=i(n), prev=f(2, n), curr=f(2, n), dI=f(2, n),
        nblocks=i(n), p_t=np.full(n, params.p_b), route_pos=i(n), ghost=f(n),
        nbr=i(n, n), nbr_cnt=i(n), nbr_at=np.full((2, n), np.nan),
        picked=np.zeros(T, dtype=np.uint8), pick_time=np.full(T, np.nan), picked_by=np.full(T, -1, dtype=np.int64),
        dist=f(n), picks=i(n), tis=i(n, 6), bct=i(n, 2), counters=i(3),
    )
