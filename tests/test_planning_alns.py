"""The ALNS planner: feasibility, independent re-evaluation, bound, determinism, quality."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from swarmforage.config import ConfigError, ControllerConfig, RunLimits, SimConfig, SwarmConfig, WorldConfig
from swarmforage.planning import (ALNSParams, PlanCache, Problem, RemovalSize, greedy_plan, makespan_s,
                                  plan, plan_targets, read_xy, routes_array, routes_for)
from swarmforage.planning.operators import (CriticalRemoval, Insertion, RandomRemoval, RelatedRemoval,
                                            WorstRemoval)
from swarmforage.planning.state import RouteState, kernel_data
from swarmforage.worlds import load_layout_csv, load_starts_csv
from .test_planning_reference import assert_feasible, kth_pickup, route_length
from .shared_data import need_data

DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "original"


def random_problem(seed, T=30, n=3, k=25, capacity=5, speed=0.6):
    rng = np.random.default_rng(seed)
    starts = np.column_stack([rng.uniform(-1.5, 1.5, (n, 2)), np.zeros(n)])
    return Problem(rng.uniform(-25, 25, (T, 2)), starts, k=k, capacity=capacity, speed=speed, service=5.0)


def assert_plan_ok(problem, result):
    routes = [list(r) for r in result.routes]
    assert_feasible(routes, problem.n_robots, problem.n_targets, problem.k, problem.capacity)
    ref = kth_pickup(problem.targets, problem.starts, routes, problem.speed, problem.service, problem.k)
    assert result.makespan_s == pytest.approx(ref, rel=1e-12)
    assert result.total_distance_m == pytest.approx(route_length(problem.targets, problem.starts, routes), rel=1e-12)
    assert result.lower_bound_s <= result.makespan_s + 1e-9


@pytest.mark.parametrize("n, k, capacity", [(3, 25, 5), (1, 12, 5), (5, 30, 2), (8, 10, 5)])
def test_plans_are_feasible_and_re_evaluate_exactly(n, k, capacity):
    # n * capacity < k in the first three cases, so robots must make several trips
    problem = random_problem(n * 100 + k, T=30, n=n, k=k, capacity=capacity)
    result = plan(problem, iterations=150, seed=3)
    assert_plan_ok(problem, result)
    if n * capacity < k:
        assert max(r.count(-1) for r in result.routes) >= 2


def test_every_operator_pair_keeps_the_state_consistent():
    problem = random_problem(7)
    data = kernel_data(problem)
    state = greedy_plan(problem)
    rng = np.random.default_rng(0)
    size = RemovalSize(2, 10)
    destroys = [RandomRemoval(size), WorstRemoval(size), RelatedRemoval(size), CriticalRemoval(size)]
    for _ in range(10):
        for destroy in destroys:
            for repair in (Insertion(1), Insertion(2), Insertion(3)):
                cand = repair(destroy(state, rng), rng)
                routes = cand.routes()
                assert_feasible(routes, problem.n_robots, problem.n_targets, problem.k, problem.capacity)
                # the cached figures equal a fresh evaluation of the same routes
                fresh = RouteState.from_routes(data, routes)
                assert cand.makespan == pytest.approx(makespan_s(problem, routes), rel=1e-12)
                assert cand.objective() == pytest.approx(fresh.objective(), rel=1e-12)
                state = cand


def test_same_seed_same_plan_and_other_seed_searches_differently():
    problem = random_problem(11)
    a, b = plan(problem, iterations=200, seed=5), plan(problem, iterations=200, seed=5)
    assert a.routes == b.routes and a.makespan_s == b.makespan_s
    assert plan(problem, iterations=200, seed=6).routes != a.routes


def test_search_improves_on_the_greedy_start():
    problem = random_problem(13, T=60, n=6, k=50)
    start = greedy_plan(problem)
    result = plan(problem, iterations=300, seed=0)
    assert result.makespan_s < start.makespan - 1.0
    assert plan(problem, iterations=0, seed=0).makespan_s == pytest.approx(start.makespan)


def test_removal_size_is_a_parameter():
    rng = np.random.default_rng(0)
    size = RemovalSize(50, 100)
    draws = {size.draw(rng, 180) for _ in range(200)}
    assert min(draws) >= 50 and max(draws) <= 72  # capped at 0.4 x 180 visits
    assert {RemovalSize(3, 3).draw(rng, 180)} == {3}
    with pytest.raises(ConfigError, match="remove_max"):
        RemovalSize(10, 5)
    problem = random_problem(2)
    params = ALNSParams(iterations=50, removal=RemovalSize(1, 2))
    assert_plan_ok(problem, plan(problem, seed=0, params=params))


def _study_problem(layout):
    targets = load_layout_csv(DATA / "worlds" / f"litter_positions_{layout}.csv")
    starts = load_starts_csv(DATA / "robots" / "robot_start_positions_r36.csv")
    return Problem(targets, starts, k=180, capacity=5, speed=0.605, service=5.0)


def test_beats_the_studys_plan_with_few_iterations():
    """Half: the study's -180 plan reaches its 180th pickup at 109.5 s by our rule; 300
    iterations already do better (the full claim, all five layouts at 25,000 iterations, is
    ``benchmarks/bench_alns.py``)."""
    need_data(DATA)
    problem = _study_problem("Half")
    study = read_xy(DATA / "alns_routes" / "20180209_w_swarm1_circular_half_cluster_half_uniform-180.xy",
                    problem.targets)
    study_makespan = makespan_s(problem, study.routes)
    assert study_makespan == pytest.approx(109.45, abs=0.01)
    result = plan(problem, iterations=300, seed=0)
    assert_plan_ok(problem, result)
    assert result.makespan_s < study_makespan
    assert result.makespan_s < greedy_plan(problem).makespan


# --------------------------------------------------------------------------- routes_for
def _config(**controller):
    rng = np.random.default_rng(1)
    targets = tuple(map(tuple, rng.uniform(-20, 20, (20, 2))))
    world = WorldConfig(name="custom", arena_side=50.0, targets=targets)
    return SimConfig(world=world, swarm=SwarmConfig(n_robots=3, speed=0.605),
                     controller=ControllerConfig(kind="alns", plan_iterations=40, **controller),
                     run=RunLimits(stop_fraction=0.9))


def test_routes_for_contract(tmp_path):
    config = _config()
    cache = PlanCache(tmp_path)
    arr = routes_for(config, cache=cache)
    assert arr.dtype == np.int32 and arr.ndim == 2 and arr.shape[0] == 3
    assert plan_targets(config, 20) == 18
    visited = arr[arr >= 0]
    assert len(visited) == len(set(visited.tolist())) == 18
    for row in arr:
        body = row[row != -2]
        assert body[-1] == -1 and (row[len(body):] == -2).all()  # ends at the nest, then padding only
    again = routes_for(config, cache=PlanCache(tmp_path))  # a fresh process reads the disk copy
    np.testing.assert_array_equal(arr, again)
    explicit = routes_for(_config(plan_targets=5), cache=cache)
    assert (explicit >= 0).sum() == 5


def test_routes_array_pads_and_sends_idle_robots_home():
    arr = routes_array([(3, 4, -1, 5, -1), ()])
    np.testing.assert_array_equal(arr, [[3, 4, -1, 5, -1], [-1, -2, -2, -2, -2]])
    assert arr.dtype == np.int32
