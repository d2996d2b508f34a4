"""The route-following controller: robots follow an ALNS plan in the simulator (SPEC §7)."""

from __future__ import annotations

import numpy as np
import pytest

from swarmforage import SimConfig, simulate
from swarmforage.planning import plan_targets, problem_from_config, routes_for
from swarmforage.planning import makespan_s


@pytest.mark.parametrize("world", ["One50m", "Uniform100m"])
def test_alns_robots_collect_180_targets(world):
    cfg = SimConfig.from_profile("paper", world={"name": world},
                                 controller={"kind": "alns", "plan_iterations": 300, "plan_seed": 1})
    routes = routes_for(cfg)
    r = simulate(cfg, 0, routes=routes)
    assert not r.censored and r.picked == 180 and r.t_90 is not None
    # every robot picked exactly the targets its plan gave it, in the plan's order, while targets remained
    for i in range(cfg.swarm.n_robots):
        planned = [t for t in routes[i] if t >= 0]
        mine = np.flatnonzero(r.picked_by == i)
        order = mine[np.argsort(r.pick_times[mine])]
        assert list(order) == planned[:len(order)]
    # with collisions and turns, following the plan cannot beat its own kinematic makespan much,
    # and should not take more than a few times as long
    problem = problem_from_config(cfg)
    k = plan_targets(cfg, 200)
    assert k == 180
    kin = makespan_s(problem, [[int(t) for t in row if t != -2] for row in routes], k)
    assert 0.9 * kin < r.t_90 < 3.0 * kin
    # robots whose plan is done park out of the way
    assert r.time_in_state[:, 5].sum() > 0


def test_simulate_plans_when_no_routes_are_given():
    cfg = SimConfig.from_profile("paper", swarm={"n_robots": 9},
                                 controller={"kind": "alns", "plan_iterations": 50, "plan_targets": 20})
    r = simulate(cfg, 0, routes=None)
    assert r.picked >= 20
