"""The controller interface (issue 22 item 2): the random key and the step number, GOAL_POINT, the
``delivered`` and ``bumped`` events, draws in every hook, ``uses_sound(config)``, the read-only
``Simulation.controller_views``, and the two shipped examples (``goto.py``, ``sitefid.py``).

``probe`` below is Random Walk's decide, word for word, plus hooks that only count: its runs
must be Random Walk's bit for bit, so the events and accessors are checked without changing
what they watch. GOAL_POINT is checked against GOAL_NEST (the point (0, 0): the same steering,
bit for bit) and against the slow reference's steering rules (tests/reference.py).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pytest

from swarmforage import SimConfig, Simulation, simulate
from swarmforage.controllers import load_controller, register_controller
from swarmforage.controllers.base import (DRAWS_BROADCAST, Controller, home_or_acquire, hook_key, step_of, time_of,
                                          tumble)
from swarmforage.core import rng
from swarmforage.core.jit import kernel_jit
from swarmforage.modes import AVOID, DRIVE, GOAL_NEST, PARKED, REPULSION, SEARCH, SILENT
from tests.reference import limit as ref_limit
from tests.reference import wrap as ref_wrap

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "controllers"


# ------------------------------------------------------------------------------------ the probe
@dataclass(frozen=True)
class ProbeConfig:
    kind: str = "probe"
    base_tumble: float = 0.0025
    tumble_mean_deg: float = 180.0
    tumble_std_deg: float = 90.0
    loud: bool = False


class ProbeParams(NamedTuple):
    p_b: float
    mu: float
    sigma: float
    loud: bool


class ProbeState(NamedTuple):
    delivered: np.ndarray  # (n,) targets delivered, summed over delivered events
    deliveries: np.ndarray  # (n,) delivered events
    bumps: np.ndarray  # (n,) bumped events
    misses: np.ndarray  # (4,) [bump without avoidance, key != step_key(seed, step), hook_key != robot_key, time]
    draws: np.ndarray  # (n,) last broadcast-hook draw


def probe_params(config, prepared=None):
    c = config.controller
    return ProbeParams(c.base_tumble, math.radians(c.tumble_mean_deg), math.radians(c.tumble_std_deg), c.loud)


def probe_state(config, cp, n, T):
    z = lambda: np.zeros(n, dtype=np.int64)  # noqa: E731
    return ProbeState(z(), z(), z(), np.zeros(4, dtype=np.int64), np.zeros(n))


@kernel_jit(inline="always")
def probe_decide(i, key, st, pr, cs, cp):
    k = step_of(st)
    if key != rng.step_key(pr.world.seed, k):
        cs.misses[1] += 1
    if hook_key(i, st, pr) != rng.robot_key(key, i):
        cs.misses[2] += 1
    if time_of(st, pr) != k * pr.world.dt:
        cs.misses[3] += 1
    goal = home_or_acquire(i, st, pr, False)  # Random Walk's decide from here on
    if goal != -3:
        return goal
    st.swarm.mode[i] = SEARCH
    st.swarm.aiming[i] = False
    return tumble(i, key, cp.p_b, cp.mu, cp.sigma, st, pr)


@kernel_jit(inline="always")
def probe_broadcast(i, st, pr, cs, cp):
    cs.draws[i] = rng.uniform(hook_key(i, st, pr), rng.CONTROLLER, DRAWS_BROADCAST)
    return REPULSION if cp.loud else SILENT


@kernel_jit(inline="always")
def probe_delivered(i, count, st, pr, cs, cp):
    cs.delivered[i] += count
    cs.deliveries[i] += 1


@kernel_jit(inline="always")
def probe_bumped(i, rel, st, pr, cs, cp):
    cs.bumps[i] += 1
    if st.swarm.mode[i] != AVOID or abs(rel) > 0.5 * math.pi:  # paper profile: every front bump avoids
        cs.misses[0] += 1


def _loud(config) -> bool:
    return bool(config.controller.loud)


PROBE = register_controller(Controller(
    name="probe", config=ProbeConfig, params=probe_params, state=probe_state, decide=probe_decide,
    broadcast=probe_broadcast, delivered=probe_delivered, bumped=probe_bumped, uses_sound=_loud))

SMALL = {"swarm": {"n_robots": 12}, "run": {"max_time": 300.0}}


def _probe(**controller):
    return SimConfig.from_dict({"controller": {"kind": "probe", **controller}, **SMALL})


def _same_run(a, b):
    for field in ("t_90", "steps", "picked", "delivered"):
        assert getattr(a, field) == getattr(b, field), field
    for field in ("pick_times", "picked_by", "robot_distance", "robot_picks", "time_in_state"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=field)


def test_hooks_that_only_watch_change_nothing_and_events_add_up():
    rw = simulate(SimConfig.from_dict({"controller": {"kind": "rw"}, **SMALL}), 3)
    sim = Simulation(_probe(), 3)
    while not sim.done:
        sim.advance(500)
    res = sim.result()
    _same_run(res, rw)  # the probe is Random Walk plus hooks that write only their own state
    v = sim.controller_views
    assert res.delivered > 0 and int(v["delivered"].sum()) == res.delivered  # every delivery, counted once
    assert 0 < int(v["deliveries"].sum()) <= res.delivered
    assert int(v["bumps"].sum()) > 0
    assert v["misses"].tolist() == [0, 0, 0, 0]  # keys, step, time, and bumps as documented


def test_uses_sound_is_decided_per_configuration():
    quiet = simulate(_probe(loud=False), 3)
    loud = simulate(_probe(loud=True), 3)
    assert quiet.broadcast_time.sum() == 0.0  # no broadcast phase at all
    assert loud.broadcast_time[:, 0].sum() > 0.0  # repulsion from every robot, every step it is not parked
    np.testing.assert_array_equal(quiet.robot_distance, loud.robot_distance)  # hearing changes no decision here
    assert PROBE.for_config(_probe(loud=True)).uses_sound is True
    assert PROBE.for_config(_probe()).uses_sound is False
    assert PROBE.identity == dataclasses.replace(PROBE).identity  # the callable's identity is stable (no address)


def test_broadcast_hook_draws_are_its_own_and_reproducible():
    a, b = Simulation(_probe(loud=True), 4), Simulation(_probe(loud=True), 4)
    a.advance(20)
    b.advance(20)
    da, db = a.controller_views["draws"], b.controller_views["draws"]
    np.testing.assert_array_equal(da, db)
    assert len(set(da.tolist())) == len(da) and ((0 <= da) & (da < 1)).all()


def test_controller_views_are_read_only_copies_of_nothing():
    sim = Simulation(_probe(), 3)
    sim.advance(10)
    v = sim.controller_views
    assert set(v) == {"delivered", "deliveries", "bumps", "misses", "draws"}
    with pytest.raises(ValueError):
        v["bumps"][0] = 5
    sim.advance(2000)
    assert sim.controller_views["bumps"].sum() == v["bumps"].sum()  # a view, not a copy: it follows the run


# ----------------------------------------------------------------------------------- GOAL_POINT
@dataclass(frozen=True)
class NestyConfig:
    kind: str = "nesty"


@kernel_jit(inline="always")
def nesty_decide(i, key, st, pr, cs, cp):
    st.swarm.mode[i] = SEARCH
    return GOAL_NEST


register_controller(Controller(name="nesty", config=NestyConfig, params=lambda config, prepared=None: (0,),
                               decide=nesty_decide, uses_vision=False))
GOTO = load_controller(str(EXAMPLES / "goto.py:GOTO"))


def test_goal_point_at_the_origin_steers_exactly_as_goal_nest():
    base = {"swarm": {"n_robots": 12}, "run": {"max_time": 60.0}}
    a = Simulation(SimConfig.from_dict({"controller": {"kind": "goto", "x": 0.0, "y": 0.0, "radius": 0.0}, **base}), 2)
    b = Simulation(SimConfig.from_dict({"controller": {"kind": "nesty"}, **base}), 2)
    for _ in range(40):  # robots turn, drive to the nest disc, bump it and avoid
        a.advance(50)
        b.advance(50)
        np.testing.assert_array_equal(a.positions, b.positions)
        np.testing.assert_array_equal(a.headings, b.headings)
    assert (b.modes == AVOID).any() or b.result().time_in_state[:, AVOID].sum() > 0


def test_goal_point_follows_the_reference_steering_rules():
    # one robot, open space: SPEC §5 steering (tests/reference.py's wrap and limit), step by step
    for profile in ("paper", "original"):
        def config(gx=0.0, gy=0.0):
            return SimConfig.from_profile(profile, controller={"kind": "goto", "x": gx, "y": gy, "radius": 0.3},
                                          swarm={"n_robots": 1}, run={"max_time": 300.0})

        x, y = (float(v) for v in Simulation(config(), 1).positions[0])
        a = math.atan2(y, x) + math.radians(50.0)  # a point 12 m farther out, 50° around: clear of the nest
        r = math.hypot(x, y) + 12.0
        gx, gy = r * math.cos(a), r * math.sin(a)
        sim = Simulation(config(gx, gy), 1)
        pw = sim._run.pr.world
        h = float(sim.headings[0])
        aiming, pause = False, 0
        for _ in range(12000):
            if math.hypot(x - gx, y - gy) <= 0.3:
                break
            sim.advance(1)
            if pause > 0:
                pause -= 1
            else:
                err = ref_wrap(math.atan2(gy - y, gx - x) - h)
                if abs(err) > pw.turn_threshold:
                    if not aiming and pw.pause_steps > 0:
                        aiming, pause = True, pw.pause_steps
                    else:
                        aiming = True
                        h = ref_wrap(h + ref_limit(err, pw.turn_step))
                else:
                    aiming = False
                    h = ref_wrap(h + ref_limit(err, pw.turn_step))
                    x, y = x + pw.step_len * math.cos(h), y + pw.step_len * math.sin(h)
            assert sim.modes[0] != AVOID
            assert sim.headings[0] == pytest.approx(h, abs=1e-12)
            np.testing.assert_allclose(sim.positions[0], [x, y], atol=1e-9)
        assert math.hypot(x - gx, y - gy) <= 0.3, profile  # it got there


def test_goto_parks_every_robot_at_the_point():
    cfg = SimConfig.from_dict({"controller": {"kind": "goto", "x": 10.0, "y": -5.0, "radius": 0.3},
                               "swarm": {"n_robots": 8}, "run": {"max_time": 1000.0}})
    sim = Simulation(cfg, 1)
    while not sim.done and not (sim.modes == PARKED).all():
        sim.advance(400)
    assert (sim.modes == PARKED).all()
    d = np.hypot(sim.positions[:, 0] - 10.0, sim.positions[:, 1] + 5.0)
    assert (d <= 0.3).all(), d  # parked where it found itself within the radius: it moves no more


# ---------------------------------------------------------------------------------- site fidelity
load_controller(str(EXAMPLES / "sitefid.py:SITEFID"))
SITE = {"swarm": {"n_robots": 12}, "run": {"max_time": 600.0}}


def test_site_fidelity_goes_back_to_where_it_picked_after_delivering():
    """After each delivery, the robot's next pick is near its last one (within the vision range + 1 m).

    Measured (seed 5, 12 robots, 600 s): 15 of 16 such picks for sitefid, 0 of 3 for Random
    Walk (whose next pick lies 5–9 m away: a 50 m arena). The bound 0.75 is 2.8 standard errors
    (sqrt(0.93·0.07/16) = 0.064) below the measured 0.94, and far above what searching anew
    gives; the count bound (>= 10) is well below the 16 measured.
    """
    cfg = SimConfig.from_dict({"controller": {"kind": "sitefid"}, **SITE})
    sim = Simulation(cfg, 5)
    targets = np.array(sim.targets)
    n = cfg.swarm.n_robots
    step_len = sim._run.pr.world.step_len
    sites: set[tuple[int, float, float]] = set()
    last_pick = np.full((n, 2), np.nan)
    after_delivery = np.full((n, 2), np.nan)
    back: list[float] = []
    carried = np.array(sim.carried)
    going_before = np.zeros(n, dtype=bool)
    while not sim.done:
        sim.advance(1)
        v = sim.controller_views
        going = v["going"] != 0
        site = np.stack([v["site_x"], v["site_y"]], axis=1)
        sites |= {(int(i), float(site[i, 0]), float(site[i, 1])) for i in np.flatnonzero(going)}
        for i in np.flatnonzero(going_before & ~going):  # forget_prob 0: it stops going only on arrival
            assert np.hypot(*(sim.positions[i] - site[i])) <= cfg.controller.arrive_radius + step_len + 1e-9
        going_before = going
        now = np.array(sim.carried)
        for i in range(n):
            if now[i] > carried[i]:  # a pick
                if not np.isnan(after_delivery[i, 0]):
                    back.append(float(np.hypot(*(sim.positions[i] - after_delivery[i]))))
                    after_delivery[i] = np.nan
                last_pick[i] = sim.positions[i]
            elif now[i] == 0 < carried[i]:  # a delivery
                after_delivery[i] = last_pick[i]
                assert going[i]  # the delivered event set it out for its site
        carried = now
    picked_by = sim.result().picked_by
    for i, x, y in sites:  # each site a robot set out for is where a target it picked was
        t = np.flatnonzero((targets == (x, y)).all(axis=1))
        assert len(t) == 1 and picked_by[t[0]] == i
    near_site = np.array(back) < cfg.vision.range_m + 1.0
    assert len(back) >= 10 and near_site.mean() >= 0.75, back


def test_site_fidelity_forgets_with_its_bump_draw_and_step_is_sense_plus_act():
    cfg = SimConfig.from_dict({"controller": {"kind": "sitefid", "forget_prob": 1.0}, **SITE})
    a, b = Simulation(cfg, 6), Simulation(cfg, 6)
    while not a.done:
        a.advance(1)
        b.sense()  # the step in two halves
        b.advance(1)
    assert a.result().to_json() == b.result().to_json()
    fid = simulate(SimConfig.from_dict({"controller": {"kind": "sitefid"}, **SITE}), 6)
    assert a.result().to_json() != fid.to_json()  # forgetting at every bump changes the runs


def test_examples_refuse_bad_fields_by_name():
    from swarmforage import ConfigError

    with pytest.raises(ConfigError, match="controller.forget_prob"):
        SimConfig.from_dict({"controller": {"kind": "sitefid", "forget_prob": 2.0}})
    with pytest.raises(ConfigError, match="controller.x"):
        SimConfig.from_dict({"controller": {"kind": "goto", "x": math.nan}})
    assert DRIVE == -3  # the decisions' codes are stable (docs/extending.md)
