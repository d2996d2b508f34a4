"""The progress bars (swarmforage.progress): their text off a terminal, their rate, the compiling note,
and the ALNS plans a sweep makes in its coordinator."""

from __future__ import annotations

import importlib.util
import io
import os
import subprocess
import sys
import textwrap

import pytest

from swarmforage.cli import main
from swarmforage.experiments.sweep import Progress
from swarmforage.progress import COMPILING, SweepBar, advance, bar, needs_compiling


def test_off_a_terminal_a_bar_writes_whole_lines_start_and_end_only_when_fast():
    out = io.StringIO()  # not a terminal: whole lines, at most one per LOG_INTERVAL (10 s) between start and end
    b = bar(500, "work", unit="items", stream=out)
    for k in range(1, 501):
        advance(b, k, f"note {k}")
    b.close()
    text = out.getvalue()
    lines = text.splitlines()
    assert "\r" not in text and text.endswith("\n")
    assert len(lines) == 2  # 500 updates in far less than 10 s: the start and the final line
    assert lines[0].startswith("work: 0/500 items") and "ETA" in lines[0]
    assert lines[1].startswith("work: 500/500 items") and "items/s" in lines[1] and "ETA 00:00" in lines[1]
    assert lines[1].endswith("note 500")


def test_a_disabled_bar_writes_nothing():
    out = io.StringIO()
    b = bar(3, "quiet", stream=out, disable=True)
    advance(b, 3)
    b.close()
    assert out.getvalue() == ""


def test_sweep_bar_counts_stored_runs_apart_and_takes_its_rate_from_the_sweep_clock():
    out = io.StringIO()
    show = SweepBar(out)
    show(Progress("exp", total=10, reused=4, added=0, failed=0, elapsed=0.0))
    show(Progress("exp", total=10, reused=4, added=3, failed=0, elapsed=1.5))
    show(Progress("exp", total=10, reused=4, added=5, failed=1, elapsed=3.0))  # the last run: the bar closes
    lines = out.getvalue().splitlines()
    assert lines[0].startswith("exp: 4/10 runs")
    final = lines[-1]
    # (5 added + 1 failed) runs in the sweep's 3.0 s: 2.00 runs/s, whatever the wall time of this test
    assert final.startswith("exp: 10/10 runs") and " 2.00 runs/s" in final
    assert final.endswith("4 already stored, 1 failed")
    show.close()  # idempotent
    assert out.getvalue().splitlines()[-1] == final


def test_sweep_bar_starts_a_new_line_for_the_next_sweep_of_reproduce():
    out = io.StringIO()
    show = SweepBar(out)
    show(Progress("first", total=2, reused=0, added=1, failed=0, elapsed=1.0))
    show(Progress("second", total=3, reused=0, added=0, failed=0, elapsed=0.0))
    show.close()
    lines = out.getvalue().splitlines()
    assert any(line.startswith("first: 1/2 runs") for line in lines)
    assert lines[-1].startswith("second: 0/3 runs")


def test_needs_compiling_sees_this_process_and_the_disk_cache(tmp_path):
    source = tmp_path / "jitted_for_progress_test.py"
    source.write_text(textwrap.dedent("""
        from numba import njit

        @njit(cache=True)
        def twice(x):
            return 2 * x
    """))

    def load(name):
        spec = importlib.util.spec_from_file_location(name, source)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        return module

    first = load("progress_test_first")
    assert needs_compiling(first.twice)  # nothing compiled here, no cache index on disk
    assert first.twice(3) == 6
    assert not needs_compiling(first.twice)  # compiled in this process
    second = load("progress_test_second")  # a fresh dispatcher of the same source: numba's cache has it
    assert not second.twice.signatures
    assert not needs_compiling(second.twice)
    assert not needs_compiling(len)  # not a numba dispatcher: nothing to say


@pytest.fixture()
def alns_sweep(tmp_path, monkeypatch):
    monkeypatch.setenv("SWARMFORAGE_CACHE", str(tmp_path / "plans"))
    toml = tmp_path / "alns.toml"
    # 217 iterations and 3 robots: a plan key no other test makes, so no process memory has it
    toml.write_text(textwrap.dedent("""
        [experiment]
        name = "alnsprogress"
        reps = 2
        [base]
        run = {max_time = 60.0}
        swarm = {n_robots = 3}
        controller = {plan_iterations = 217}
        [axes]
        algorithm = ["alns", "rw"]
        world = ["Uniform50m"]
    """))
    return toml, tmp_path / "runs.sqlite"


def test_a_sweep_plans_missing_alns_routes_in_the_coordinator_with_progress(alns_sweep, capsys):
    from swarmforage.config import SimConfig
    from swarmforage.planning import PlanCache
    from swarmforage.planning.for_config import problem_from_config

    toml, store = alns_sweep
    assert main(["experiment", str(toml), "--store", str(store), "--workers", "1"]) == 0
    err = capsys.readouterr().err
    plan_lines = [line for line in err.splitlines() if line.startswith("alnsprogress: plan routes 1/1:")]
    assert plan_lines and plan_lines[-1].startswith("alnsprogress: plan routes 1/1: 217/217 iterations")
    assert "best makespan" in plan_lines[-1]
    assert "alnsprogress: 4/4 runs" in err
    config = SimConfig.from_dict({"world": {"name": "Uniform50m"}, "swarm": {"n_robots": 3},
                                  "controller": {"kind": "alns", "plan_iterations": 217}})
    assert PlanCache().has(problem_from_config(config), 217, config.controller.plan_seed)  # on disk for the workers


def test_run_of_the_alns_controller_shows_the_planner_and_then_the_run(tmp_path):
    env_cache = tmp_path / "plans"
    r = subprocess.run([sys.executable, "-m", "swarmforage.cli", "run", "--controller", "alns", "--robots", "3",
                        "--world", "Uniform50m", "--max-time", "120", "--set", "controller.plan_iterations=113"],
                       capture_output=True, text=True, env={**os.environ, "SWARMFORAGE_CACHE": str(env_cache)})
    assert r.returncode == 0, r.stderr
    lines = r.stderr.splitlines()
    assert any(line.startswith("plan: 113/113 iterations") for line in lines)
    picked = [line for line in lines if line.startswith("picked: ")]
    assert picked and "robot-steps/s" in picked[-1] and "ETA" in picked[-1]
    assert all(line == COMPILING or line.startswith(("plan: ", "picked: ")) for line in lines)
