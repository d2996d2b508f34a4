"""The compiled step matches the slow reference (tests/reference.py) step by step on random states."""

from __future__ import annotations

import math

import numpy as np
import pytest

from swarmforage import SimConfig
from swarmforage.core import rng as krng
from swarmforage.worlds import WORLDS

from .engine_helpers import prepared, step
from .reference import RefRng, mix, reference_params, reference_step

FLOAT_FIELDS_TOL = 1e-9  # kernel factors vs np.exp: < 1.2e-13 relative (exp_neg, carried rows); sums of ~36 terms <= 350


def random_state(cfg: SimConfig, seed: int, routes=None):
    """A valid but random state: poses without overlap, modes, timers, seen sets and filters drawn at random."""
    g = np.random.default_rng(seed)
    run, st, pr = prepared(cfg, seed, routes)
    n, T = pr.n, pr.T
    half = pr.half - pr.radius
    # positions: cluster some robots near targets so vision, picks and collisions all occur
    placed = []
    while len(placed) < n:
        if g.random() < 0.5:
            t = pr.targets[g.integers(T)]
            p = t + g.normal(0, 1.0, 2)
        elif g.random() < 0.3:  # touching a wall
            p = np.array([g.choice([-1, 1]) * (half - g.uniform(0, 0.01)), g.uniform(-half, half)])
        else:
            p = g.uniform(-half, half, 2)
        if abs(p[0]) > half or abs(p[1]) > half or math.hypot(*p) < pr.nest_radius + pr.radius:
            continue
        if all(math.hypot(*(p - q)) >= 2 * pr.radius for q in placed):
            placed.append(p)
    st.xy[:] = np.array(placed).T
    st.heading[:] = g.uniform(-math.pi, math.pi, n)
    st.picked[:] = g.random(T) < 0.3
    st.pick_time[st.picked == 1] = 1.0
    st.counters[1] = int(st.picked.sum())
    st.counters[0] = int(g.integers(0, 10_000))
    for i in range(n):
        st.mode[i] = g.choice([0, 0, 1, 2, 3, 4])
        st.carried[i] = g.integers(0, pr.capacity + 1)
        if st.mode[i] == 4:
            st.pick_left[i] = g.integers(1, 5)
        if st.mode[i] == 3:
            st.avoid_from[i] = g.choice([0, 1, 2])
            st.run_left[i] = g.choice([0.0, g.uniform(0, 1)])
        r = g.random()
        if r < 0.1:
            st.turn_left[i] = g.uniform(-3, 3)
        elif r < 0.15:
            st.pause_left[i] = g.integers(1, 5)
        st.aiming[i] = g.random() < 0.3
        # a seen set: some targets near the robot (as a past vision update would have left)
        d = np.hypot(pr.targets[:, 0] - st.xy[0, i], pr.targets[:, 1] - st.xy[1, i])
        near = [t for t in np.flatnonzero(d < 3.5) if g.random() < 0.7]
        st.seen[i, near] = 1
        st.seen_list[i, :len(near)] = near
        st.seen_cnt[i] = len(near)
        st.blk_cnt[i] = g.integers(0, pr.queue)
        st.nblocks[i] = g.integers(0, 3)
    st.blk_sum[:] = g.uniform(0, 5000, st.blk_sum.shape)
    st.blk_var[:] = g.uniform(0, 100, st.blk_var.shape)
    st.curr[:] = g.uniform(0, 5000, st.curr.shape)
    st.prev[:] = g.uniform(0, 5000, st.prev.shape)
    st.dI[:] = g.normal(0, 10, st.dI.shape)
    return run, st, pr


def as_dicts(run, st, cfg, seed, routes=None):
    """The reference's own state (copies of the kernel's arrays) and its parameters, derived from the config."""
    s = {k: np.array(v, copy=True) for k, v in st._asdict().items()}
    return s, reference_params(cfg, seed, routes)


def compare(st, s, step_no, what):
    for name, ref in s.items():
        got = getattr(st, name)
        if name in ("V", "W", "scratch", "seen_list", "cos_h", "sin_h", "trig_h", "cand", "cand_cnt", "cand_at",
                    "nbr", "nbr_cnt", "nbr_at", "pair_d", "pair_e", "pair_at", "override", "override_heading",
                    "unused"):
            continue  # work space of the kernel; the seen set itself is compared below as a set
        if name in ("S", "blk_sum", "blk_var", "prev", "curr", "dI", "p_t"):
            np.testing.assert_allclose(got, ref, rtol=1e-9, atol=FLOAT_FIELDS_TOL,
                                       err_msg=f"{what}, step {step_no}: field {name}")
        else:
            np.testing.assert_array_equal(got, ref, err_msg=f"{what}, step {step_no}: field {name}")
    for i in range(st.seen_cnt.shape[0]):
        assert sorted(st.seen_list[i, :st.seen_cnt[i]]) == sorted(s["seen_list"][i, :s["seen_cnt"][i]])


CASES = [
    ("paper N100-Q40", "paper", {}),
    ("paper N0-Q1", "paper", {"comm": {"noise": 0.0, "queue": 1}}),
    ("paper rw", "paper", {"controller": {"kind": "rw"}}),
    ("paper imperfect vision 4 Hz fov 120", "paper",
     {"vision": {"p_s2s": 0.7, "p_u2s": 0.3, "rate_hz": 4.0, "fov_deg": 120.0}}),
    ("original N100-Q40", "original", {}),
    ("original N0-Q1 imperfect", "original", {"comm": {"noise": 0.0, "queue": 1}, "vision": {"p_s2s": 0.6, "p_u2s": 0.2}}),
]


@pytest.mark.parametrize("what, profile, overrides", CASES, ids=[c[0] for c in CASES])
@pytest.mark.parametrize("world", ["One50m", "Uniform100m"])
def test_kernel_matches_reference(what, profile, overrides, world):
    cfg = SimConfig.from_profile(profile, world={"name": world}, swarm={"n_robots": 24}, **overrides)
    for trial in range(3):
        seed = 1000 * trial + len(what)
        run, st, pr = random_state(cfg, seed=seed)
        s, p = as_dicts(run, st, cfg, seed)
        for k in range(40):  # many steps from each random state: the paths diverge if anything differs
            step(run)
            reference_step(s, p)
            compare(st, s, k, f"{what} on {world}, trial {trial}")


def test_route_following_matches_reference():
    cfg = SimConfig.from_profile("paper", controller={"kind": "alns"}, swarm={"n_robots": 6})
    g = np.random.default_rng(3)
    routes = np.full((6, 12), -2, dtype=np.int64)
    targets = g.permutation(200)
    for i in range(6):
        routes[i, :5] = targets[5 * i:5 * i + 5]
        routes[i, 5] = -1
    run, st, pr = random_state(cfg, 5, routes)
    st.route_pos[:] = g.integers(0, 6, 6)
    st.mode[:] = 0
    st.carried[:] = 0
    st.seen_cnt[:] = 0
    st.seen[:] = 0
    s, p = as_dicts(run, st, cfg, 5, routes)
    for k in range(200):
        step(run)
        reference_step(s, p)
        compare(st, s, k, "alns")


def test_counter_rng_matches_python_integers():
    """The numba hash and the reference's Python-integer hash give the same draws."""
    for seed, step, robot, purpose, index in [(0, 0, 0, 1, 0), (7, 123456, 35, 2, 1), (2**63 + 5, 99, 3, 5, 17)]:
        # keys are uint64 inside the kernel; from Python they must be passed back as uint64 too
        ks = np.uint64(krng.step_key(np.uint64(seed), step))
        kr = np.uint64(krng.robot_key(ks, robot))
        ref = RefRng(seed, step, robot)
        assert krng.uniform(kr, purpose, index) == ref.uniform(purpose, index)
        assert krng.normal(kr, purpose, index) == pytest.approx(ref.normal(purpose, index), rel=1e-15)
    assert mix(0) == int(krng.mix64(np.uint64(0)))


def test_every_world_builds():
    for name in WORLDS:
        _, _, pr = prepared(SimConfig.from_profile("paper", world={"name": name}), 0)
        assert pr.T == 200 and pr.half == WORLDS[name].arena_side / 2
