"""The backend seam (swarmforage.backend): a second backend plugs into Simulation, simulate, sweep and the store.

tests/numpy_backend.py steps tests/reference.py's plain-Python step; NumbaRun's records are not
there, so anything in ``Simulation`` that bypassed the protocol would fail here. On a small
Random Walk world (no sound filter: the reference is exact, tests/test_engine_reference.py) its
results must equal the compiled engine's bit for bit.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from swarmforage import SimConfig, simulate
from swarmforage.backend import Backend, BackendRun
from swarmforage.engine.stopping import STOPPED_PICKED, STOPPED_TIME, RUNNING, run_stopped, stop_reason
from swarmforage.simulation import NumbaBackend, Simulation

from .numpy_backend import NumpyBackend

TARGETS = ((2.0, 1.0), (-2.5, 2.0), (1.0, -3.0), (-3.0, -2.5), (3.0, 3.0), (0.5, 2.5))


def small(max_time: float = 120.0, **over) -> SimConfig:
    """4 robots, 6 targets in an 8 m arena: a run of ~1000 steps the Python step makes in seconds."""
    return SimConfig.from_profile("paper", controller={"kind": "rw"}, swarm={"n_robots": 4},
                                  world={"name": "custom", "arena_side": 8.0, "targets": TARGETS},
                                  run={"max_time": max_time}, **over)


def test_both_backends_follow_the_protocol():
    for backend in (NumbaBackend(), NumpyBackend()):
        assert isinstance(backend, Backend)
        run = backend.prepare(small(), 1, Simulation(small(), 1).controller, None)
        assert isinstance(run, BackendRun) and run.step_count == 0


def test_stopping_rule():
    assert stop_reason(10, 5, 100, 5) == STOPPED_PICKED and run_stopped(10, 5, 100, 5)
    assert stop_reason(100, 4, 100, 5) == STOPPED_TIME and run_stopped(100, 4, 100, 5)
    assert stop_reason(100, 5, 100, 5) == STOPPED_PICKED  # both: the picks are named
    assert stop_reason(99, 4, 100, 5) == RUNNING and not run_stopped(99, 4, 100, 5)


@pytest.mark.parametrize("seed", [3, 11])
def test_simulate_equals_numba(seed):
    cfg = small()
    a = simulate(cfg, seed, backend=NumpyBackend())
    b = simulate(cfg, seed)
    assert a.picked > 0  # the run did something to compare
    assert a.to_json() == b.to_json()


def test_time_limit_equals_numba():
    cfg = small(max_time=10.0)  # stops on the time limit, nothing like all targets picked
    a = simulate(cfg, 5, backend=NumpyBackend())
    assert a.censored and a.steps == 400
    assert a.to_json() == simulate(cfg, 5).to_json()


def test_step_api_views_and_recording_equal_numba():
    cfg = small()
    sims = [Simulation(cfg, 3, backend=NumpyBackend()), Simulation(cfg, 3)]
    for _ in range(30):
        for sim in sims:
            sim.advance(7)
            sim.sense()
        x, y = sims
        for name in ("positions", "headings", "modes", "carried", "found", "picked", "deciding"):
            np.testing.assert_array_equal(getattr(x, name), getattr(y, name), err_msg=name)
        assert x.step_count == y.step_count and x.delivered_count == y.delivered_count
        assert x.seen_table.flags.writeable is False
        assert sorted(x.controller_views) == sorted(y.controller_views)
    a = simulate(cfg, 3, backend=NumpyBackend(), record_every=2.0)
    b = simulate(cfg, 3, record_every=2.0)
    for field in ("pos", "heading", "state", "carried", "picked", "times"):
        np.testing.assert_array_equal(getattr(a.recording, field), getattr(b.recording, field), err_msg=field)


def test_collect_equals_numba():
    """Python-side sampling (this backend has no sampling loop) equals the numba kernel's in-loop sampling."""
    cfg = small()
    a = simulate(cfg, 3, backend=NumpyBackend(), collect=40).collected
    b = simulate(cfg, 3, collect=40).collected
    assert len(a) > 0
    assert a.equals(b)


def test_sweep_and_store(tmp_path):
    from swarmforage import sweep
    from swarmforage.store import open_store

    axes = {"run.max_time": [60.0, 120.0]}
    kw = dict(reps=2, workers=1, progress=False)
    a = sweep(small(), axes, store=tmp_path / "numpy.sqlite", backend=NumpyBackend(), **kw)
    b = sweep(small(), axes, store=tmp_path / "numba.sqlite", **kw)
    assert len(a) == 4
    cols = ["run.max_time", "rep", "seed", "t_90", "picked", "steps"]
    assert a[cols].equals(b[cols])
    with open_store(tmp_path / "numpy.sqlite") as ledger, open_store(tmp_path / "numba.sqlite") as other:
        mine = {r.run_key: r.result for r in ledger.runs("sweep", with_results=True)}
        theirs = {r.run_key: r.result for r in other.runs("sweep", with_results=True)}
    assert len(mine) == 4 and mine == theirs


def test_sweep_runs_the_given_backend_in_its_workers(tmp_path):
    from swarmforage import sweep

    from .numpy_backend import RefusingBackend

    with pytest.raises(RuntimeError, match="RefusingBackend.prepare was called"):
        sweep(small(), {"run.max_time": [60.0]}, reps=1, workers=1, progress=False, store=tmp_path / "r.sqlite",
              backend=RefusingBackend())


def test_sweep_of_alns_plans_in_the_controllers_preparation_once_per_layout(tmp_path, monkeypatch):
    """Python ``sweep()`` of a route-following config: no pre-planning by a caller, the controller's
    ``prepare`` plans (through the plan cache) — one plan for the one layout of 4 runs."""
    from swarmforage import sweep

    monkeypatch.setenv("SWARMFORAGE_CACHE", str(tmp_path / "plans"))  # the workers inherit it
    cfg = small().replace(controller={"kind": "alns", "plan_iterations": 30})
    frame = sweep(cfg, {"run.max_time": [60.0, 120.0]}, reps=2, workers=1, progress=False,
                  store=tmp_path / "alns.sqlite")
    assert len(frame) == 4 and (frame["picked"] > 0).all()
    assert len(list((tmp_path / "plans").glob("*.json"))) == 1
    row = frame.iloc[0]
    again = simulate(cfg.replace(run={"max_time": float(row["run.max_time"])}), int(row["seed"]))
    assert again.t_90 == (None if np.isnan(row["t_90"]) else row["t_90"]) and again.picked == row["picked"]


def test_cli_run_alns_plans_through_the_controller(tmp_path, monkeypatch):
    """``swarmforage run`` of alns: the same preparation step (no "alns" special case), the same result as Python."""
    import os
    import subprocess
    import sys

    cfg = small().replace(controller={"kind": "alns", "plan_iterations": 30})
    path = tmp_path / "c.toml"
    path.write_text(cfg.to_toml())
    monkeypatch.setenv("SWARMFORAGE_CACHE", str(tmp_path / "plans"))  # this process's run and the CLI's
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    out = subprocess.run([sys.executable, "-m", "swarmforage", "run", "--config", str(path), "--seed", "4", "--json"],
                         capture_output=True, text=True, env=env, check=True)
    got = json.loads(out.stdout)
    want = json.loads(simulate(cfg, 4).to_json())
    assert got["t_90"] == want["t_90"] and got["picked"] == want["picked"]
    assert len(list((tmp_path / "plans").glob("*.json"))) == 1


def test_simulation_reaches_the_run_only_through_the_protocol():
    """No method of Simulation or simulate reads a backend's records (``.st``/``.pr``/``.cs``/``.cp``) or probes it."""
    import ast
    import inspect

    from swarmforage import simulation

    tree = ast.parse(inspect.getsource(simulation))
    users = [n for n in tree.body if isinstance(n, (ast.ClassDef, ast.FunctionDef))
             and n.name in ("Simulation", "simulate", "_recording")]
    assert len(users) == 3
    for node in users:
        for sub in ast.walk(node):
            if isinstance(sub, ast.Attribute):
                assert sub.attr not in ("st", "pr", "cs", "cp"), f"{node.name} reads .{sub.attr} (line {sub.lineno})"
            if isinstance(sub, ast.Call) and isinstance(sub.func, ast.Name) and sub.func.id == "hasattr":
                assert "backend" not in ast.unparse(sub), f"{node.name} probes the backend (line {sub.lineno})"


def test_every_step_api_call_runs_on_the_second_backend():
    from swarmforage.modes import DRIVE

    sim = Simulation(small(), 3, backend=NumpyBackend(), check_plugins=True)
    sim.advance(50, sense=True)
    sim.override([0, 2], DRIVE, heading=0.5)
    sim.advance(1)
    frame = sim.snapshot()
    assert frame[0] == 51 and frame[1].shape == (4, 2)
    assert sim.controller_views and all(not v.flags.writeable for v in sim.controller_views.values())
    assert len(sim.seen) == 4 and sim.intensities.shape == (4, 2) and sim.heard.shape == (4, 2)
    sim.check_state()
