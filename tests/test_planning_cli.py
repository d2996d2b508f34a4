"""``swarmforage plan``: --json, --evaluate, --out, and exit code 2 on bad input."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from swarmforage.cli import main
from swarmforage.planning import read_routes_csv
from .test_planning_reference import assert_feasible
from .shared_data import need_data

DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "original"


@pytest.fixture(autouse=True)
def private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("SWARMFORAGE_CACHE", str(tmp_path / "cache"))


def test_plan_json_and_out(tmp_path, capsys):
    out = tmp_path / "routes.csv"
    code = main(["plan", "--world", "Uniform50m", "--robots", "4", "--targets", "30", "--iterations", "60",
                 "--seed", "2", "--speed", "0.605", "--out", str(out), "--json"])
    assert code == 0
    captured = capsys.readouterr()
    result = json.loads(captured.out)
    assert {"makespan_s", "total_distance_m", "routes", "lower_bound_s"} <= set(result)
    assert_feasible(result["routes"], 4, 200, 30, 5)
    assert result["lower_bound_s"] <= result["makespan_s"]
    assert read_routes_csv(out) == result["routes"]
    assert "iterations" in captured.err  # progress went to stderr


def test_evaluate_our_csv_reproduces_the_figures(tmp_path, capsys):
    out = tmp_path / "routes.csv"
    assert main(["plan", "--world", "Two50m", "--robots", "3", "--targets", "20", "--iterations", "20",
                 "--out", str(out), "--json", "--quiet"]) == 0
    planned = json.loads(capsys.readouterr().out)
    assert main(["plan", "--evaluate", str(out), "--world", "Two50m", "--targets", "20", "--json"]) == 0
    evaluated = json.loads(capsys.readouterr().out)
    assert evaluated["makespan_s"] == pytest.approx(planned["makespan_s"])
    assert evaluated["routes"] == planned["routes"] and evaluated["exactly_k"]


def test_evaluate_the_studys_xy(capsys, tmp_path):
    need_data(DATA)
    layout = DATA / "worlds" / "litter_positions_Four.csv"
    starts = DATA / "robots" / "robot_start_positions_r36.csv"
    xy = DATA / "alns_routes" / "20180209_w_swarm1_circular_four_clusters-180.xy"
    assert main(["plan", "--evaluate", str(xy), "--world", "Four50m", "--layout", str(layout), "--starts",
                 str(starts), "--speed", "0.605", "--targets", "180", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["makespan_s"] == pytest.approx(89.51, abs=0.01)
    assert result["n_robots"] == 36 and result["k"] == 180


def test_human_summary(capsys):
    assert main(["plan", "--world", "One50m", "--robots", "2", "--targets", "6", "--iterations", "5", "--quiet"]) == 0
    assert "makespan (k-th pickup)" in capsys.readouterr().out


@pytest.mark.parametrize("argv", [
    ["plan", "--world", "Nowhere", "--iterations", "1"],
    ["plan", "--world", "One50m", "--targets", "500", "--iterations", "1"],
    ["plan", "--world", "One50m", "--robots", "0", "--iterations", "1"],
    ["plan", "--world", "One50m", "--speed", "-1", "--iterations", "1"],
    ["plan", "--world", "One50m", "--iterations", "-5"],
    ["plan", "--evaluate", "missing.xy", "--world", "One50m"],
    ["plan", "--evaluate", "routes.txt", "--world", "One50m"],
])
def test_bad_input_exits_2_with_one_line(argv, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("swarmforage plan: error:")


def test_evaluate_too_few_pickups_exits_2(tmp_path, capsys):
    out = tmp_path / "routes.csv"
    assert main(["plan", "--world", "One50m", "--robots", "2", "--targets", "6", "--iterations", "5", "--quiet",
                 "--out", str(out)]) == 0
    assert main(["plan", "--evaluate", str(out), "--world", "One50m", "--targets", "7"]) == 2
    assert "fewer than k" in capsys.readouterr().err


def test_argparse_type_errors_exit_2():
    with pytest.raises(SystemExit) as exc:
        main(["plan", "--robots", "many"])
    assert exc.value.code == 2
