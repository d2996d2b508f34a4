"""Invariants over random rollouts of every world and both profiles (SPEC §1–2, §6)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from swarmforage import SimConfig
from swarmforage.modes import PARKED
from swarmforage.worlds import WORLDS

from .engine_helpers import prepared, run_until

OVERLAP_TOL = 1e-9  # m


def check_invariants(st, pr, prev_picked, prev_times, t_now):
    live = st.mode != PARKED
    x, y = st.xy[0, live], st.xy[1, live]
    r = pr.radius
    # inside the arena and outside the nest
    assert np.all(np.abs(x) <= pr.half - r + OVERLAP_TOL) and np.all(np.abs(y) <= pr.half - r + OVERLAP_TOL)
    assert np.all(np.hypot(x, y) >= pr.nest_radius + r - OVERLAP_TOL)
    # no two bodies overlap
    d = np.hypot(x[:, None] - x[None, :], y[:, None] - y[None, :])
    np.fill_diagonal(d, np.inf)
    assert d.min() >= 2 * r - OVERLAP_TOL, f"overlap {2 * r - d.min():.3g} m"
    # targets conserved (each one picked by one robot or by none); picked never reverts; pick
    # times fixed once set and not in the future
    assert st.picked.shape == (pr.T,) and pr.T == 200 and np.all((st.picked == 0) | (st.picked == 1))
    picked = st.picked.astype(bool)
    assert np.all((st.picked_by[picked] >= 0) & (st.picked_by[picked] < pr.n)) and np.all(st.picked_by[~picked] == -1)
    assert st.counters[1] == picked.sum()
    assert np.all(picked[prev_picked])
    np.testing.assert_array_equal(st.pick_time[prev_picked], prev_times[prev_picked])
    assert np.all(np.isfinite(st.pick_time[picked])) and np.all(np.isnan(st.pick_time[~picked]))
    assert np.all(st.pick_time[picked] <= t_now + 1e-9)
    # carried and delivered targets add up to the picked ones
    assert st.carried.sum() + st.counters[2] == picked.sum()
    assert np.all(st.carried >= 0) and np.all(st.carried <= pr.capacity)
    for a in (st.xy, st.heading, st.dist, st.curr, st.prev, st.dI, st.blk_sum, st.turn_left):
        assert np.all(np.isfinite(a))
    assert np.all(st.heading >= -math.pi) and np.all(st.heading < math.pi)
    # the seen list and the chain states agree
    for i in range(pr.n):
        lst = st.seen_list[i, :st.seen_cnt[i]]
        assert len(set(lst)) == len(lst) and np.all(st.seen[i, lst] == 1) and st.seen[i].sum() == len(lst)


@pytest.mark.parametrize("profile", ["paper", "original"])
@pytest.mark.parametrize("world", list(WORLDS))
def test_random_rollout_invariants(world, profile):
    seed = sum(map(ord, world + profile))
    g = np.random.default_rng(seed)
    cfg = SimConfig.from_profile(profile, world={"name": world},
                                 comm={"noise": float(g.choice([0.0, 1.0])), "queue": int(g.choice([1, 40]))},
                                 vision={"p_s2s": float(g.uniform(0.5, 1)), "p_u2s": float(g.uniform(0.2, 1))})
    run, st, pr = prepared(cfg, seed)
    prev_picked = np.zeros(pr.T, dtype=bool)
    prev_times = st.pick_time.copy()
    for chunk in range(30):  # 30 x 5 s of simulated time
        run_until(run, st.counters[0] + 200)
        check_invariants(st, pr, prev_picked, prev_times, st.counters[0] * pr.dt)
        prev_picked = st.picked.astype(bool).copy()
        prev_times = st.pick_time.copy()


def test_crowded_swarm_invariants():
    """100 robots start packed around the nest: the hardest case for the collision rule."""
    cfg = SimConfig.from_profile("paper", swarm={"n_robots": 100}, controller={"kind": "rw"})
    run, st, pr = prepared(cfg, 11)
    prev = np.zeros(pr.T, dtype=bool)
    for chunk in range(20):
        run_until(run, st.counters[0] + 100)
        check_invariants(st, pr, prev, st.pick_time.copy(), st.counters[0] * pr.dt)
        prev = st.picked.astype(bool).copy()
