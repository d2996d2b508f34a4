"""The planning instance and its kinematic evaluation (swarmforage.planning.problem)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from swarmforage.config import ConfigError
from swarmforage.planning import Problem, check_plan, lower_bound_s, makespan_s, pickup_times, total_distance_m
from .test_planning_reference import kth_pickup, route_length


def small_problem(k=3, capacity=2, speed=1.0, service=5.0):
    targets = np.array([(3.0, 4.0), (3.0, 0.0), (0.0, -2.0)])
    starts = np.array([(0.0, 0.0, 0.0), (1.0, 0.0, 0.0)])
    return Problem(targets, starts, k=k, capacity=capacity, speed=speed, service=service)


def test_golden_makespan_and_distance():
    # Robot 0 from (0, 0): A (3, 4) at 5 s, stop to 10 s, B (3, 0) at 14 s, home; robot 1 from
    # (1, 0): C (0, -2) at sqrt(5) s.  Third pickup = 14 s.  Distance 5 + 4 + 3 + sqrt5 + 2.
    p = small_problem()
    routes = [[0, 1, -1], [2, -1]]
    check_plan(p, routes)
    assert makespan_s(p, routes) == pytest.approx(14.0)
    assert makespan_s(p, routes, k=1) == pytest.approx(math.sqrt(5))
    assert total_distance_m(p, routes) == pytest.approx(14.0 + math.sqrt(5))
    np.testing.assert_allclose(pickup_times(p, routes), [5.0, 14.0, math.sqrt(5)])


def test_returns_after_the_last_pickup_are_free_but_count_as_distance():
    p = small_problem(k=1)
    near, far = [[2, -1], []], [[2, -1, -1], []]  # a second return adds no time at all
    assert makespan_s(p, near) == makespan_s(p, far) == pytest.approx(2.0)
    assert total_distance_m(p, near) == pytest.approx(4.0)


def test_too_few_pickups_raise():
    p = small_problem()
    with pytest.raises(ValueError, match="fewer than k"):
        makespan_s(p, [[0, -1], []])


@pytest.mark.parametrize("routes, message", [
    ([[0, 1, 2, -1], []], "capacity"),
    ([[0, 1], [2, -1]], "does not end at the nest"),
    ([[0, 1, -1], [1, -1]], "twice"),
    ([[0, -1], [2, -1]], "not k"),
    ([[0, 7, -1], [2, -1]], "neither a target"),
    ([[0, 1, -1]], "routes for"),
])
def test_check_plan_rejects(routes, message):
    with pytest.raises(ValueError, match=message):
        check_plan(small_problem(), routes)


@pytest.mark.parametrize("field, kwargs", [
    ("plan.k", {"k": 0}), ("plan.k", {"k": 4}), ("plan.capacity", {"capacity": 0}),
    ("plan.speed", {"speed": 0.0}), ("plan.service", {"service": -1.0}),
])
def test_problem_validation_names_the_field(field, kwargs):
    with pytest.raises(ConfigError, match=field):
        small_problem(**kwargs)


def test_key_depends_on_every_ingredient():
    base = small_problem()
    keys = {base.key(), small_problem(k=2).key(), small_problem(capacity=3).key(), small_problem(speed=2.0).key(),
            small_problem(service=1.0).key()}
    assert len(keys) == 5
    assert base.key() == small_problem().key()
    moved = Problem(base.targets + 1e-9, base.starts, k=3, capacity=2, speed=1.0, service=5.0)
    assert moved.key() != base.key()


def test_lower_bound_is_tight_for_a_single_pick():
    p = Problem(np.array([(6.0, 8.0)]), np.array([(0.0, 0.0, 1.0)]), k=1, speed=2.0)
    assert lower_bound_s(p) == pytest.approx(5.0)
    assert makespan_s(p, [[0, -1]]) == pytest.approx(5.0)


def test_lower_bound_counts_the_service_stops():
    # Four targets on one spot 10 m away, one robot, 5 s stops: the 4th pick is at 10 s + 3 x 5 s.
    p = Problem(np.full((4, 2), (10.0, 0.0)), np.zeros((1, 3)), k=4, capacity=4, speed=1.0, service=5.0)
    assert lower_bound_s(p) == pytest.approx(25.0)
    assert makespan_s(p, [[0, 1, 2, 3, -1]]) == pytest.approx(25.0)


def test_lower_bound_counts_the_returns_to_the_nest():
    # Capacity 1, two targets on one spot 10 m out, one robot at 1 m/s: pick at 10 s, stop to 15 s,
    # home at 25 s, out again: second pick at 35 s.
    p = Problem(np.full((2, 2), (10.0, 0.0)), np.zeros((1, 3)), k=2, capacity=1, speed=1.0, service=5.0)
    assert lower_bound_s(p) == pytest.approx(35.0)
    assert makespan_s(p, [[0, -1, 1, -1]]) == pytest.approx(35.0)


@st.composite
def instances_and_plans(draw):
    """A random instance and a random feasible plan for it (several trips per robot allowed)."""
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    T = draw(st.integers(1, 12))
    n = draw(st.integers(1, 4))
    k = draw(st.integers(1, T))
    cap = draw(st.integers(1, 4))
    problem = Problem(rng.uniform(-20, 20, (T, 2)), np.column_stack([rng.uniform(-2, 2, (n, 2)), np.zeros(n)]),
                      k=k, capacity=cap, speed=float(rng.uniform(0.2, 2.0)), service=float(rng.uniform(0, 6)))
    chosen = rng.permutation(T)[:k]
    routes = [[] for _ in range(n)]
    for j in chosen:
        r = int(rng.integers(n))
        route = routes[r]
        load = 0
        for w in reversed(route[:-1] if route else []):
            if w == -1:
                break
            load += 1
        if route and load < cap and rng.random() < 0.7:
            route.insert(len(route) - 1, int(j))  # join the last trip
        else:
            route.extend([int(j), -1])  # a new trip
    return problem, routes


@settings(max_examples=300, deadline=None)
@given(instances_and_plans())
def test_evaluation_matches_the_reference_and_respects_the_bound(case):
    problem, routes = case
    check_plan(problem, routes)
    m = makespan_s(problem, routes)
    ref = kth_pickup(problem.targets, problem.starts, routes, problem.speed, problem.service, problem.k)
    assert m == pytest.approx(ref, rel=1e-12, abs=1e-9)
    assert total_distance_m(problem, routes) == pytest.approx(route_length(problem.targets, problem.starts, routes))
    assert lower_bound_s(problem) <= m + 1e-9
