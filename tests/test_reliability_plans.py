"""Promise 3 (docs/reliability.md): plans are checked. ``plan --evaluate`` of a plan that breaks
its rules names the first violation (exit 2); ``simulate(..., routes=...)`` checks route
indices before the compiled kernel (out of range, it would read outside its arrays)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from swarmforage import SimConfig, simulate
from swarmforage.config import ConfigError
from swarmforage.planning import routes_array
from swarmforage.planning.problem import check_routes_array

from .reliability_cli import assert_failed_cleanly, assert_unchanged, run_cli, snapshot
from .shared_data import need_data

DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "original"


def _routes_csv(path: Path, rows: list[tuple]) -> None:
    """rows: (robot, order, kind, target) with the layout's coordinates filled in."""
    from swarmforage.worlds import generate_targets, ring_formation

    targets, starts = generate_targets("One", 2018), ring_formation(2)
    lines = ["robot,order,kind,target,x,y"]
    for robot, order, kind, target in rows:
        if kind == "start":
            lines.append(f"{robot},0,start,,{float(starts[robot, 0])!r},{float(starts[robot, 1])!r}")
        elif kind == "nest":
            lines.append(f"{robot},{order},nest,-1,0.0,0.0")
        else:
            lines.append(f"{robot},{order},target,{target},{float(targets[target, 0])!r},{float(targets[target, 1])!r}")
    path.write_text("\n".join(lines) + "\n")


GOOD = [(0, 0, "start", None), (0, 1, "target", 0), (0, 2, "target", 1), (0, 3, "nest", None),
        (1, 0, "start", None), (1, 1, "target", 2), (1, 2, "nest", None)]


def test_a_plan_that_keeps_its_rules_is_scored(tmp_path):
    _routes_csv(tmp_path / "r.csv", GOOD)
    proc = run_cli(["plan", "--evaluate", "r.csv", "--targets", "3", "--json"], tmp_path)
    assert proc.returncode == 0, proc.stderr


BROKEN = [
    # (rows, extra flags, what the message names)
    (GOOD, ["--targets", "3", "--capacity", "1"], "more than capacity = 1"),
    (GOOD[:3] + GOOD[4:], ["--targets", "3"], "does not end at the nest"),
    (GOOD, ["--targets", "2"], "not k = 2"),
    ([(0, 0, "start", None), (0, 1, "target", 0), (0, 2, "nest", None), (0, 3, "target", 0), (0, 4, "nest", None),
      (1, 0, "start", None)], ["--targets", "1"], "visited twice"),
    ([(0, 0, "start", None), (0, 1, "target", 250), (0, 2, "nest", None), (1, 0, "start", None)],
     ["--targets", "1"], "target must be an index"),
]


@pytest.mark.parametrize("rows, flags, says", BROKEN)
def test_plans_that_break_their_rules_are_errors(tmp_path, rows, flags, says):
    if says == "target must be an index":
        rows_text = "robot,order,kind,target,x,y\n0,0,start,,0.8,0.0\n0,1,target,250,1.0,1.0\n0,2,nest,-1,0.0,0.0\n1,0,start,,-0.8,0.0\n"
        (tmp_path / "r.csv").write_text(rows_text)
    else:
        _routes_csv(tmp_path / "r.csv", rows)
    before = snapshot(tmp_path)
    proc = run_cli(["plan", "--evaluate", "r.csv", "--robots", "2", *flags], tmp_path)
    assert_failed_cleanly(proc, 2, must_say=says)
    assert_unchanged(before, tmp_path)


def test_the_studys_200_plan_at_capacity_1_is_refused_not_scored_below_its_bound(tmp_path):
    xy = DATA / "alns_routes" / "20180208_w_swarm1_circular_one_region_cluster-200.xy"
    need_data(xy)
    common = ["--layout", DATA / "worlds" / "litter_positions_One.csv",
              "--starts", DATA / "robots" / "robot_start_positions_r36.csv"]
    proc = run_cli(["plan", "--evaluate", xy, *common, "--capacity", "1", "--targets", "200"], tmp_path)
    assert_failed_cleanly(proc, 2, must_say="capacity = 1")
    proc = run_cli(["plan", "--evaluate", xy, *common], tmp_path)  # 200 targets, k = 180
    assert_failed_cleanly(proc, 2, must_say="--targets 200")
    proc = run_cli(["plan", "--evaluate", xy, *common, "--targets", "200", "--json"], tmp_path)
    assert proc.returncode == 0, proc.stderr


@pytest.mark.parametrize("routes, says", [
    (np.array([[500, -1], [-1, -2]]), "routes[0, 0]"),
    (np.array([[-7, -1], [-1, -2]]), "routes[0, 0]"),
    (np.array([[0, -1]]), "shape"),
    (np.array([[0.5, -1], [-1, -2]]), "integer"),
    ([[0, -1], [-1]], "routes"),
])
def test_simulate_checks_route_indices_before_the_kernel(routes, says):
    config = SimConfig.from_dict({"controller": {"kind": "alns"}, "swarm": {"n_robots": 2}, "run": {"max_time": 5.0}})
    with pytest.raises(ConfigError) as exc:
        simulate(config, 0, routes=routes)
    assert says in str(exc.value)


def test_valid_route_arrays_pass_unchanged():
    arr = routes_array([[3, 4, -1], []])
    out = check_routes_array(arr, 2, 200)
    assert out.dtype == np.int64 and np.array_equal(out, arr)
    config = SimConfig.from_dict({"controller": {"kind": "alns"}, "swarm": {"n_robots": 2}, "run": {"max_time": 5.0}})
    assert simulate(config, 0, routes=arr).steps == 200
