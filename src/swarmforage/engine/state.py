"""Kernel inputs as records of flat arrays, one per component.

:class:`Params` (fixed for a run) groups :class:`WorldParams` (arena, bodies, motion, run
limits), :class:`CommParams` and :class:`VisionParams`; :class:`State` (mutated by each step)
groups :class:`Swarm` (poses, modes, committed motion, loads), :class:`Senses` (what each
robot sees and hears), :class:`TargetState`, :class:`Tallies` (named counters and per-robot
totals) and :class:`Work` — the kernel's speed-up structures (trig caches, Verlet lists,
carried pair factors), which hold no model state: dropping them changes no result.
A controller adds its own two records (its parameters and per-robot state, see
:mod:`swarmforage.controllers.base`). Shapes: ``n`` robots, ``T`` targets.
Built once from a :class:`~swarmforage.config.SimConfig` by :func:`build_params` and
:func:`initial_state`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..config import SimConfig
from ..models.comm import EXP_NEG_MIN, pair_refresh_steps
from ..modes import NO_OVERRIDE
from ..worlds import resolve_starts, resolve_targets
from .perception import build_grid

VISION_SKIN = 0.5  # m; candidate lists are rebuilt after a robot moves this far (~33 steps)
ROBOT_SKIN = 1.0  # m; robot neighbour lists reach 2r + this, rebuilt after a move of ~half of it (~32 steps)

# Named counters: indices of Tallies.counters.
STEP, PICKED, DELIVERED = 0, 1, 2

# Fault codes (Fault.fault_info[0]): what a plug-in returned or wrote that the engine refuses.
FAULT_NONE, FAULT_DECISION, FAULT_MODE, FAULT_HEADING, FAULT_TURN, FAULT_SIGNAL, FAULT_POINT = 0, 1, 2, 3, 4, 5, 6
# The controller function that was called last when it was found (Fault.fault_info[3]).
HOOK_DECIDE, HOOK_BROADCAST, HOOK_PICKED, HOOK_DELIVERED, HOOK_BUMPED, HOOK_ANY = 1, 2, 3, 4, 5, 6


class WorldParams(NamedTuple):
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
    pick_steps: int
    escape_min: float  # m
    escape_max: float  # m
    escape_every_bump: bool
    abandon_p: float
    stop_count: int
    max_steps: int
    targets: np.ndarray  # (T, 2) m
    nbr_reach2: float  # m^2, (2r + skin)^2: reach of the robot neighbour lists
    nbr_move2: float  # m^2, (skin/2 - v dt)^2: a move farther than this rebuilds them


class CommParams(NamedTuple):
    A0: float
    Ae: float
    alpha: float  # 1/m
    exact_exp: bool
    pair_refresh: int  # steps between exact recomputations of the pair factors (1: every step)
    queue: int
    noise: tuple  # the noise form's own parameters (models.noise), read only by its variance function


class VisionParams(NamedTuple):
    vis_every: int  # steps between vision updates
    detector: tuple  # the detector model's own parameters (models.vision), read only by its detect function
    draws: bool  # whether the detector makes random draws
    range2: float  # m^2
    skin: float  # m, margin of the vision candidate lists
    fov_full: bool
    fov_half: float  # rad
    fov_bug: bool
    grid_nx: int
    cell: float  # m
    cell_start: np.ndarray  # (nx*nx + 1,)
    cell_items: np.ndarray  # (T,)


class Params(NamedTuple):
    world: WorldParams
    comm: CommParams
    vision: VisionParams


class Swarm(NamedTuple):
    xy: np.ndarray  # (2, n) m: row 0 x, row 1 y (contiguous rows for the vectorised loops)
    heading: np.ndarray  # (n,) rad in [-pi, pi)
    mode: np.ndarray  # (n,) int64, codes of modes.STATE_NAMES
    avoid_from: np.ndarray  # (n,) int64, mode a robot was in when its avoidance began
    turn_left: np.ndarray  # (n,) rad of a committed in-place turn still to do
    aiming: np.ndarray  # (n,) bool, turning in place toward a goal point
    pause_left: np.ndarray  # (n,) int64 steps
    run_left: np.ndarray  # (n,) m of escape run still to drive
    pick_left: np.ndarray  # (n,) int64 steps of the pick stop
    carried: np.ndarray  # (n,) int64
    override: np.ndarray  # (n + 1,) int64 decision replacing the controller's (modes.NO_OVERRIDE: none); last entry: the step they are for
    override_heading: np.ndarray  # (n,) rad set with the override before acting (NaN: keep)
    goal_xy: np.ndarray  # (2, n) m, the point a robot steers to when its decision is modes.GOAL_POINT (NaN: none set)


class Senses(NamedTuple):
    seen: np.ndarray  # (n, T) uint8 chain state
    seen_list: np.ndarray  # (n, T) int64, first seen_cnt[i] entries are the seen targets
    seen_cnt: np.ndarray  # (n,) int64 = found
    bcast: np.ndarray  # (n,) int64: 0 silent, 1 repulsion, 2 attraction
    S: np.ndarray  # (2, n) this step's noise-free sums per signal
    V: np.ndarray  # (2, n) sums of squares
    W: np.ndarray  # (2, n) this step's noise variance of S (Gaussian noise forms, models.noise; else 0)
    R: np.ndarray  # (2, n) this step's noisy readings of S (non-Gaussian noise forms only)
    cnt: np.ndarray  # (2, n) int64 sources heard
    blk_sum: np.ndarray  # (2, n)
    blk_var: np.ndarray  # (2, n)
    blk_cnt: np.ndarray  # (n,) int64
    prev: np.ndarray  # (2, n)
    curr: np.ndarray  # (2, n) filtered intensity
    dI: np.ndarray  # (2, n) its change at the last block
    nblocks: np.ndarray  # (n,) int64


class TargetState(NamedTuple):
    picked: np.ndarray  # (T,) uint8
    pick_time: np.ndarray  # (T,) s, NaN
    picked_by: np.ndarray  # (T,) int64, -1


class Tallies(NamedTuple):
    counters: np.ndarray  # (3,) int64, indices STEP, PICKED, DELIVERED
    dist: np.ndarray  # (n,) m
    picks: np.ndarray  # (n,) int64
    tis: np.ndarray  # (n, 6) int64 steps per mode
    bct: np.ndarray  # (n, 2) int64 steps per broadcast signal


class Work(NamedTuple):
    cos_h: np.ndarray  # (n,) cos(trig_h), a cache
    sin_h: np.ndarray  # (n,) sin(trig_h)
    trig_h: np.ndarray  # (n,) heading the cache was computed for (NaN: none)
    scratch: np.ndarray  # (T,) int64 work space
    cand: np.ndarray  # (n, T) int64 vision candidates: targets within range + skin of cand_at
    cand_cnt: np.ndarray  # (n,) int64
    cand_at: np.ndarray  # (2, n) m, where each candidate list was built (NaN: not yet)
    pair_d: np.ndarray  # (n, n) m, d[j, i] from source j to listener i at step pair_at[j]
    pair_e: np.ndarray  # (n, n) exp(-alpha d[j, i]) at that step
    pair_at: np.ndarray  # (n,) int64 step row j was last computed (-2: never)
    nbr: np.ndarray  # (n, n) int64 robot neighbour lists: robots within 2r + skin of nbr_at
    nbr_cnt: np.ndarray  # (n,) int64
    nbr_at: np.ndarray  # (2, n) m, where each robot was at the last build (NaN: not yet)


class Fault(NamedTuple):
    """The first plug-in output the engine refused (engine.kernel's checks); all zero while there is none.

    ``fault_info``: ``[code, robot, step, hook, int value]`` — ``code`` one of the ``FAULT_*``
    codes (0: none), ``hook`` one of the ``HOOK_*`` codes; ``fault_value``: the offending
    number as a float (a heading, an angle, a coordinate; the int value again otherwise).
    A run with a fault stops at the end of that step; its state is not a valid run any more.
    """

    fault_info: np.ndarray  # (5,) int64
    fault_value: np.ndarray  # (1,) float64


class State(NamedTuple):
    swarm: Swarm
    senses: Senses
    targets: TargetState
    tallies: Tallies
    work: Work
    fault: Fault


def engine_behaviour(config: SimConfig, committed_motion: tuple[str, ...]) -> dict:
    """The committed-motion settings the engine's phases use (pick stop, escape run).

    ``committed_motion`` names the fields of the controller's section that set them (the
    controller record's ``committed_motion``: the built-ins, where the study puts them,
    declare all five); the others are the profile's defaults.
    """
    from ..config import MOTION_FIELDS, CommittedMotionConfig

    base = CommittedMotionConfig(escape_run="homing_or_abandon" if config.profile == "original" else "every_bump")
    section = config.controller
    return {k: getattr(section if k in committed_motion else base, k) for k in MOTION_FIELDS}


def build_params(config: SimConfig, seed: int, committed_motion: tuple[str, ...]) -> Params:
    """Flatten a validated config into the engine's parameter records (the controller's are its own)."""
    from ..models.noise import noise_form
    from ..models.vision import detector_model

    w, sw, cm, v, run = config.world, config.swarm, config.comm, config.vision, config.run
    b = engine_behaviour(config, committed_motion)
    targets = np.ascontiguousarray(resolve_targets(w), dtype=np.float64)
    T = targets.shape[0]
    side = w.arena_side
    assert side is not None  # WorldConfig fills it from the named world on construction
    nx, cell, cstart, citems = build_grid(targets, side, v.range_m + VISION_SKIN)
    diag = math.sqrt(2.0) * side
    step_len = sw.speed * run.dt
    robot_skin = max(ROBOT_SKIN, 4.0 * step_len)  # skin/2 - step >= step > 0
    world = WorldParams(
        seed=np.uint64(seed), n=sw.n_robots, T=T, dt=run.dt, half=side / 2.0, radius=sw.radius,
        nest_radius=w.nest_radius, home_radius=w.home_radius, pick_radius=w.pick_radius,
        pick_half_angle=math.radians(w.pick_half_angle_deg),
        step_len=step_len, turn_step=sw.turn_rate * run.dt, turn_threshold=sw.turn_threshold,
        pause_steps=int(round(sw.pause_before_turn / run.dt)), capacity=sw.capacity,
        pick_steps=int(round(b["pick_time"] / run.dt)), escape_min=b["escape_min"], escape_max=b["escape_max"],
        escape_every_bump=b["escape_run"] == "every_bump", abandon_p=b["abandon_prob"],
        stop_count=run.stop_count(T), max_steps=int(round(run.max_time / run.dt)), targets=targets,
        nbr_reach2=(2.0 * sw.radius + robot_skin) ** 2, nbr_move2=(robot_skin / 2.0 - step_len) ** 2,
    )
    comm = CommParams(A0=cm.A0, Ae=cm.Ae, alpha=cm.alpha, exact_exp=-cm.alpha * diag < EXP_NEG_MIN,
                      pair_refresh=pair_refresh_steps(cm.alpha, step_len), queue=cm.queue,
                      noise=noise_form(cm.noise_form).params(cm))
    detector = detector_model(v.detector)
    det = tuple(detector.params(v))
    vision = VisionParams(
        vis_every=int(round(1.0 / (v.rate_hz * run.dt))), detector=det, draws=bool(detector.draws(det)),
        range2=v.range_m ** 2,
        skin=VISION_SKIN, fov_full=v.fov_deg >= 360.0, fov_half=math.radians(v.fov_deg) / 2.0,
        fov_bug=v.fov_wrap_bug, grid_nx=nx, cell=cell, cell_start=cstart, cell_items=citems,
    )
    return Params(world, comm, vision)


def initial_state(config: SimConfig, params: Params) -> State:
    """All robots searching at their start poses, nothing seen, nothing picked."""
    n, T = params.world.n, params.world.T
    starts = resolve_starts(config.world, n)
    f = lambda *shape: np.zeros(shape, dtype=np.float64)  # noqa: E731
    i = lambda *shape: np.zeros(shape, dtype=np.int64)  # noqa: E731
    heading = (starts[:, 2] + math.pi) % (2 * math.pi) - math.pi
    swarm = Swarm(
        xy=np.ascontiguousarray(starts[:, :2].T, dtype=np.float64), heading=heading.astype(np.float64),
        mode=i(n), avoid_from=i(n), turn_left=f(n), aiming=np.zeros(n, dtype=np.bool_), pause_left=i(n),
        run_left=f(n), pick_left=i(n), carried=i(n), override=np.full(n + 1, NO_OVERRIDE, dtype=np.int64),
        override_heading=np.full(n, np.nan), goal_xy=np.full((2, n), np.nan))
    senses = Senses(
        seen=np.zeros((n, T), dtype=np.uint8), seen_list=i(n, T), seen_cnt=i(n), bcast=i(n), S=f(2, n),
        V=f(2, n), W=f(2, n), R=f(2, n), cnt=i(2, n), blk_sum=f(2, n), blk_var=f(2, n), blk_cnt=i(n), prev=f(2, n),
        curr=f(2, n), dI=f(2, n), nblocks=i(n))
    targets = TargetState(picked=np.zeros(T, dtype=np.uint8), pick_time=np.full(T, np.nan),
                          picked_by=np.full(T, -1, dtype=np.int64))
    tallies = Tallies(counters=i(3), dist=f(n), picks=i(n), tis=i(n, 6), bct=i(n, 2))
    work = Work(
        cos_h=f(n), sin_h=f(n), trig_h=np.full(n, np.nan), scratch=i(T), cand=i(n, T), cand_cnt=i(n),
        cand_at=np.full((2, n), np.nan), pair_d=f(n, n), pair_e=f(n, n), pair_at=np.full(n, -2, dtype=np.int64),
        nbr=i(n, n), nbr_cnt=i(n), nbr_at=np.full((2, n), np.nan))
    fault = Fault(fault_info=i(5), fault_value=f(1))
    return State(swarm, senses, targets, tallies, work, fault)
