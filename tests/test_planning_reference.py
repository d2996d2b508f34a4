"""Slow, obvious references for the planner tests (no code shared with swarmforage.planning)."""

from __future__ import annotations

import math


def event_times(targets, starts, routes, speed, service):
    """Walk every robot's route waypoint by waypoint; return the sorted pickup times (s).

    A robot leaves its start at t = 0, drives straight at ``speed``; on reaching a target it
    picks it (that instant is recorded) and stands still ``service`` seconds; -1 means
    drive to the nest at (0, 0).
    """
    times = []
    for r, route in enumerate(routes):
        here = (float(starts[r][0]), float(starts[r][1]))
        clock = 0.0
        for w in route:
            there = (0.0, 0.0) if w == -1 else (float(targets[w][0]), float(targets[w][1]))
            clock = clock + math.dist(here, there) / speed
            here = there
            if w != -1:
                times.append(clock)
                clock = clock + service
    return sorted(times)


def kth_pickup(targets, starts, routes, speed, service, k):
    return event_times(targets, starts, routes, speed, service)[k - 1]


def route_length(targets, starts, routes):
    total = 0.0
    for r, route in enumerate(routes):
        here = (float(starts[r][0]), float(starts[r][1]))
        for w in route:
            there = (0.0, 0.0) if w == -1 else (float(targets[w][0]), float(targets[w][1]))
            total += math.dist(here, there)
            here = there
    return total


def assert_feasible(routes, n_robots, n_targets, k, capacity):
    """Capacity never exceeded, every trip ends at the nest, exactly k distinct targets."""
    assert len(routes) == n_robots
    visited = []
    for route in routes:
        if not route:
            continue
        assert route[-1] == -1, "a route must end at the nest"
        trip = 0
        for w in route:
            if w == -1:
                assert trip > 0, "empty trip"
                trip = 0
            else:
                assert 0 <= w < n_targets
                trip += 1
                assert trip <= capacity, "capacity exceeded"
                visited.append(w)
    assert len(visited) == len(set(visited)) == k


# --------------------------------------------------------------------------- the reference itself
def test_reference_golden_values():
    # One robot at (0, 0), speed 1 m/s, 5 s per pick. Route: target A (3, 4), target B (3, 0), nest,
    # target C (0, -2), nest.  Legs: 5 m (pick A at 5 s, leave 10 s), 4 m (pick B at 14 s, leave
    # 19 s), 3 m home (22 s), 2 m (pick C at 24 s), 2 m home.  Distance 5 + 4 + 3 + 2 + 2 = 16 m.
    targets = [(3.0, 4.0), (3.0, 0.0), (0.0, -2.0)]
    routes = [[0, 1, -1, 2, -1]]
    assert event_times(targets, [(0.0, 0.0)], routes, 1.0, 5.0) == [5.0, 14.0, 24.0]
    assert kth_pickup(targets, [(0.0, 0.0)], routes, 1.0, 5.0, 2) == 14.0
    assert route_length(targets, [(0.0, 0.0)], routes) == 16.0
    assert_feasible(routes, 1, 3, 3, 2)
