"""Route files: the study's .xy plans and our CSV."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from swarmforage.config import ConfigError
from swarmforage.planning import (Problem, check_plan, lower_bound_s, makespan_s, read_routes, read_routes_csv,
                                  read_xy, write_routes_csv)
from swarmforage.worlds import load_layout_csv, load_starts_csv, ring_formation
from .shared_data import need_data

DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "original"
LAYOUTS = {  # layout -> the study's file stem
    "One": "20180208_w_swarm1_circular_one_region_cluster",
    "Two": "20180208_w_swarm1_circular_two_region_cluster",
    "Four": "20180209_w_swarm1_circular_four_clusters",
    "Half": "20180209_w_swarm1_circular_half_cluster_half_uniform",
    "Uniform": "20180209_w_swarm1_circular_uniform_litter",
}
# The study's -180 plans by our rule at 0.605 m/s (pick on arrival, then 5 s stop): the time of
# the 180th pickup. They reproduce the figures of the issue (One 78.4 s ... Uniform 88.2 s).
STUDY_MAKESPAN_S = {"One": 78.39, "Two": 78.47, "Four": 89.51, "Half": 109.45, "Uniform": 88.22}


@pytest.fixture(scope="module")
def data():
    need_data(DATA)
    return DATA


@pytest.mark.parametrize("layout", list(LAYOUTS))
def test_xy_reader_on_the_authors_files(data, layout):
    targets = load_layout_csv(data / "worlds" / f"litter_positions_{layout}.csv")
    starts = load_starts_csv(data / "robots" / "robot_start_positions_r36.csv")
    problem = Problem(targets, starts, k=180, capacity=5, speed=0.605, service=5.0)
    # coordinates are checked against the layout, which confirms m_litterN <-> row N-1
    short = read_xy(data / "alns_routes" / f"{LAYOUTS[layout]}-180.xy", targets)
    check_plan(problem, short.routes)  # 36 single trips of 5 targets
    assert all(r.count(-1) == 1 and len(r) == 6 for r in short.routes)
    np.testing.assert_allclose(short.starts, starts[:, :2], atol=1e-5)
    assert makespan_s(problem, short.routes) == pytest.approx(STUDY_MAKESPAN_S[layout], abs=0.01)
    full = read_xy(data / "alns_routes" / f"{LAYOUTS[layout]}-200.xy", targets)
    assert sorted(j for r in full.routes for j in r if j >= 0) == list(range(200))
    assert sum(r.count(-1) for r in full.routes) == 40  # 40 trips, 4 robots make two
    assert lower_bound_s(problem) <= min(makespan_s(problem, short.routes), makespan_s(problem, full.routes))


def test_xy_reader_rejects_a_wrong_layout(data):
    wrong = load_layout_csv(data / "worlds" / "litter_positions_Uniform.csv")
    with pytest.raises(ConfigError, match="is not where target"):
        read_xy(data / "alns_routes" / f"{LAYOUTS['One']}-180.xy", wrong)


def test_our_ring_formation_is_the_authors_start_file(data):
    starts = load_starts_csv(data / "robots" / "robot_start_positions_r36.csv")
    np.testing.assert_allclose(ring_formation(36)[:, :2], starts[:, :2], atol=1e-9)


def test_xy_reader_small_file(tmp_path):
    path = tmp_path / "plan.xy"
    path.write_text("# m_4wrobot1\n0.8 0 # (Start)\n1 2 # m_litter2\n0 0 # REUSE-3\n3 4 # m_litter1\n0 0 # (End)\n\n"
                    "# m_4wrobot2\n0 0.8 # (Start)\n0 0 # (End)\n")
    xy = read_xy(path, np.array([(3.0, 4.0), (1.0, 2.0)]))
    assert xy.routes == [[1, -1, 0, -1], [-1]]
    np.testing.assert_allclose(xy.starts, [(0.8, 0.0), (0.0, 0.8)])


@pytest.mark.parametrize("text, message", [
    ("0 0 # (Start)\n", "inside a robot block"),
    ("# m_4wrobot1\n1 2 # m_litter1\n", "begin with its"),
    ("# m_4wrobot1\n0 0 # (Start)\n1 2 # m_litter1\n", "must end"),
    ("# m_4wrobot2\n0 0 # (Start)\n0 0 # (End)\n", "m_4wrobot1"),
    ("# m_4wrobot1\n0 0 # (Start)\n1 2 # bottle\n", "label"),
])
def test_xy_reader_errors(tmp_path, text, message):
    path = tmp_path / "bad.xy"
    path.write_text(text)
    with pytest.raises(ConfigError, match=message):
        read_xy(path)


def test_csv_round_trip(tmp_path):
    rng = np.random.default_rng(0)
    targets = rng.uniform(-20, 20, (8, 2))
    starts = np.column_stack([rng.uniform(-1, 1, (3, 2)), np.zeros(3)])
    routes = [[4, 1, -1, 6, -1], [], [0, -1]]
    path = tmp_path / "routes.csv"
    write_routes_csv(path, routes, targets, starts)
    assert path.read_text().splitlines()[:3] == [
        "robot,order,kind,target,x,y", f"0,0,start,,{float(starts[0, 0])!r},{float(starts[0, 1])!r}",
        f"0,1,target,4,{float(targets[4, 0])!r},{float(targets[4, 1])!r}"]
    assert read_routes_csv(path, targets) == routes
    assert read_routes(path) == routes
    assert not list(tmp_path.glob(".*tmp"))  # the temporary file was renamed away


@pytest.mark.parametrize("body, message", [
    ("robot,order,kind,target,x,y\n0,1,target,0,1,2\n", "follow their robot"),
    ("robot,order,kind,target,x,y\n0,0,start,,0,0\n0,1,drop,0,1,2\n", "kind"),
    ("robot,order,kind,target,x,y\n0,0,start,,0,0\n0,1,target,0,9,9\n", "is not where target"),
    ("robot,order,kind,target,x,y\n0,0,start,,0,0\n0,1,target,5,1,2\n", "index"),
    ("x,y\n1,2\n", "header"),
])
def test_csv_reader_errors(tmp_path, body, message):
    path = tmp_path / "bad.csv"
    path.write_text(body)
    with pytest.raises(ConfigError, match=message):
        read_routes_csv(path, np.array([(1.0, 2.0)]))


def test_unknown_suffix_and_missing_file(tmp_path):
    with pytest.raises(ConfigError, match=r"\.xy"):
        read_routes(tmp_path / "plan.txt")
    with pytest.raises(ConfigError, match="readable"):
        read_routes(tmp_path / "missing.csv")
