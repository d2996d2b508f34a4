"""Robot neighbour (Verlet) lists: built like a scan of all pairs, rebuilt exactly when needed.

The collision test looks only at a robot's neighbours, so the lists must hold every robot
within ``2r + skin`` in increasing index, and be rebuilt as soon as any robot is farther than
``skin/2 − v·dt`` from where it was at the build. (That a rollout never overlaps is checked
in test_engine_invariants.py; that the kernel's collisions equal a scan of all robots, in
test_engine_reference.py.)
"""

from __future__ import annotations

import numpy as np

from swarmforage import SimConfig
from swarmforage.engine.motion import refresh_neighbours

from .engine_helpers import prepared


def brute_lists(xy, reach2):
    n = xy.shape[1]
    out = []
    for i in range(n):
        d2 = (xy[0] - xy[0, i]) ** 2 + (xy[1] - xy[1, i]) ** 2
        out.append([j for j in range(n) if j != i and d2[j] <= reach2])
    return out


def lists(st):
    return [list(st.nbr[i, :st.nbr_cnt[i]]) for i in range(st.nbr_cnt.shape[0])]


def test_lists_equal_a_scan_of_all_pairs_and_are_rebuilt_only_after_a_long_move():
    cfg = SimConfig().replace(swarm={"n_robots": 60})
    _, st, pr = prepared(cfg, 1)
    g = np.random.default_rng(4)
    st.xy[:] = g.uniform(-4.0, 4.0, st.xy.shape)  # crowded: many robots within reach of each other
    refresh_neighbours(st.xy, st.nbr, st.nbr_cnt, st.nbr_at, pr.nbr_reach2, pr.nbr_move2)
    built = lists(st)
    assert built == brute_lists(st.xy, pr.nbr_reach2)
    assert sum(map(len, built)) > 60  # the case is not trivial

    move = np.sqrt(pr.nbr_move2)
    st.xy[0, 7] += 0.99 * move  # everybody within the allowed move: lists kept as built
    refresh_neighbours(st.xy, st.nbr, st.nbr_cnt, st.nbr_at, pr.nbr_reach2, pr.nbr_move2)
    assert lists(st) == built
    assert st.nbr_at[0, 7] != st.xy[0, 7]

    st.xy[1, 3] += 1.01 * move  # one robot beyond it: all lists rebuilt from the current positions
    refresh_neighbours(st.xy, st.nbr, st.nbr_cnt, st.nbr_at, pr.nbr_reach2, pr.nbr_move2)
    assert lists(st) == brute_lists(st.xy, pr.nbr_reach2)
    np.testing.assert_array_equal(st.nbr_at, st.xy)


def test_skin_leaves_room_for_one_step_of_every_robot():
    """``skin/2 − v·dt > 0`` for any speed and time step, so the guarantee holds."""
    for speed, dt, rate in [(0.605, 0.025, 40.0), (2.0, 0.2, 5.0), (10.0, 0.5, 2.0)]:
        cfg = SimConfig().replace(swarm={"speed": speed}, run={"dt": dt}, vision={"rate_hz": rate})
        _, _, pr = prepared(cfg, 0)
        reach = np.sqrt(pr.nbr_reach2) - 2 * pr.radius  # the skin
        assert np.sqrt(pr.nbr_move2) == np.float64(reach / 2 - pr.step_len)
        assert np.sqrt(pr.nbr_move2) >= pr.step_len
