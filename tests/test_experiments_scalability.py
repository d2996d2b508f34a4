"""Scalability: time limits that let every swarm size finish, so E_1 (the reference of every E_r) is not censored."""

from __future__ import annotations

import json

from swarmforage.experiments.base import GridOptions
from swarmforage.experiments.registry import get
from swarmforage.experiments.runners import run_simulation
from swarmforage.experiments.scalability import SIZES, size_limit

REPS = 6


def test_time_limit_scales_with_36_over_n():
    e = get("scalability")
    limits = {p.labels["n_robots"]: p.config["run"]["max_time"] for p in e.points(GridOptions(worlds=("One50m",)))}
    assert limits == {n: 36_000.0 * max(1.0, 36 / n) for n in SIZES}
    assert size_limit(1, 100.0) == 3600.0 and size_limit(100, 100.0) == 100.0
    # --max-time sets the 36-robot limit; smaller swarms get more
    quick = {p.labels["n_robots"]: p.config["run"]["max_time"] for p in e.points(GridOptions(quick=True, max_time=500.0))}
    assert quick[1] == 18_000.0 and quick[36] == 500.0


def test_full_mode_single_robot_runs_in_one50m_finish():
    """The full grid's n = 1 runs of One50m (where 11-20 of 30 used to hit 36,000 s), REPS repetitions each: none censored."""
    e = get("scalability")
    single = [s for s in e.specs(GridOptions(worlds=("One50m",), reps=REPS)) if json.loads(s.labels_json)["n_robots"] == 1]
    assert len(single) == 3 * REPS
    results = [json.loads(run_simulation(s.config_json, s.seed)) for s in single]
    assert [r["censored"] for r in results] == [False] * len(single)
    assert all(r["t_end"] < 36_000.0 * 36 for r in results)
