"""Plug-ins reach every command (issue 22, item 5): ``--plugin`` wherever a configuration is read,
a missing plug-in named in the error, registered names as algorithm labels, and the code running
uncompiled under ``NUMBA_DISABLE_JIT=1``.

Each command runs in a fresh process (``swarmforage ...``, as a user types it): a plug-in
registered in this test process would hide the error a new process gives.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from swarmforage import SimConfig, simulate
from swarmforage.cli import build_parser
from swarmforage.cli.common import PLUGIN_COMMANDS

ROOT = Path(__file__).resolve().parents[1]
LEVY = ROOT / "examples" / "controllers" / "levy.py"


def _cli(*args: str, cwd: Path, env: dict | None = None) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src"), **(env or {})}
    env.pop("SWARMFORAGE_CONTROLLERS", None)
    return subprocess.run([sys.executable, "-m", "swarmforage", *args], cwd=str(cwd), env=env, capture_output=True,
                          text=True, timeout=600)


def test_every_command_that_reads_a_configuration_takes_plugin():
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    for name in PLUGIN_COMMANDS:
        parser = sub.choices[name]
        nested = [a for a in parser._actions if a.dest == "ledger_command"]
        for action, p in [(None, parser)] if not nested else list(nested[0].choices.items()):
            assert any("--plugin" in a.option_strings for a in p._actions), name
            positionals = [a for a in p._actions if not a.option_strings and a.nargs in (None, "+")]
            required = _required(name) if not nested else [f"file{k}" for k in range(len(positionals))] + {
                "digest": ["--experiment", "gains", "--out", "d.csv.gz"], "restore": ["--into", "l.sqlite"]}.get(
                    str(action), [])
            args = p.parse_args([*required, "--plugin", "x.py", "--plugin", "y"])
            assert args.plugin == ["x.py", "y"]


def _required(name: str) -> list[str]:
    """Positional and required arguments of command ``name`` (values need not exist: only parsed)."""
    return {"table": ["e.toml"], "plot": ["e.toml", "--out", "f.png"], "export": ["--out", "x.csv"],
            "view": ["r.npz", "--out", "p.html"], "animate": ["r.npz", "--out", "v.gif"], "serve": ["--store", "s"],
            "experiment": ["e.toml"]}.get(name, [])


@pytest.mark.slow
def test_a_recording_made_with_a_plugin_names_it_when_missing_and_plays_with_plugin(tmp_path):
    made = _cli("run", "--plugin", str(LEVY), "--set", 'controller.kind="levy"', "--max-time", "10",
                "--record", "run.npz", cwd=tmp_path)
    assert made.returncode == 0, made.stderr[-2000:]
    for command in (["view", "run.npz", "--out", "p.html"], ["animate", "run.npz", "--out", "v.gif", "--quiet"]):
        missing = _cli(*command, cwd=tmp_path)
        assert missing.returncode == 2
        (line,) = missing.stderr.strip().splitlines()  # one line, no traceback
        assert "controller.kind = 'levy'" in line and "is not registered" in line and "--plugin" in line
        assert not (tmp_path / command[3]).exists()
        played = _cli(*command, "--plugin", str(LEVY), cwd=tmp_path)
        assert played.returncode == 0, played.stderr[-2000:]
        assert (tmp_path / command[3]).stat().st_size > 0


@pytest.mark.slow
def test_a_registered_controller_is_an_algorithm_label_in_a_toml_experiment(tmp_path):
    """``algorithm = ["rw", "levy"]`` with ``plugins = [levy.py]`` (a file that only defines its
    Controller): runs, tables and exports; each stored levy run equals the run done here."""
    from swarmforage.controllers import load_controller
    from swarmforage.store import open_store

    toml = tmp_path / "levy_vs_rw.toml"
    toml.write_text(f'[experiment]\nname = "levy-vs-rw"\nreps = 1\nplugins = ["{LEVY}"]\n'
                    '[base]\nswarm = { n_robots = 8 }\nrun = { max_time = 30.0 }\n'
                    '[axes]\nalgorithm = ["rw", "levy"]\n')
    ran = _cli("experiment", str(toml), "--store", "s.sqlite", "--workers", "1", cwd=tmp_path)
    assert ran.returncode == 0, ran.stderr[-2000:]
    table = _cli("table", str(toml), "--store", "s.sqlite", cwd=tmp_path)
    assert table.returncode == 0, table.stderr[-2000:]
    assert "levy" in table.stdout and "RW" in table.stdout
    load_controller(f"{LEVY}:LEVY")
    with open_store(tmp_path / "s.sqlite", readonly=True) as s:
        runs = list(s.rows())
    kinds = sorted(json.loads(r["config_json"])["controller"]["kind"] for r in runs)
    assert kinds == ["levy", "rw"]
    for run in runs:
        config = SimConfig.from_dict(json.loads(run["config_json"]))
        assert json.loads(run["result_json"]) == json.loads(simulate(config, run["seed"]).to_json())


def test_the_simulator_runs_uncompiled_under_numba_disable_jit(tmp_path):
    """``NUMBA_DISABLE_JIT=1`` (for a Python debugger) used to fail at import ('function' object
    has no attribute 'py_func'); it runs, and gives the compiled run's result bit for bit."""
    code = ("import swarmforage as sf\n"
            "c = sf.SimConfig.from_dict({'swarm': {'n_robots': 6}, 'run': {'max_time': 20.0},"
            " 'world': {'name': 'Uniform50m'}})\n"
            "print(sf.simulate(c, 3).to_json())\n")
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src"), "NUMBA_DISABLE_JIT": "1"}
    out = subprocess.run([sys.executable, "-W", "ignore::RuntimeWarning", "-c", code], cwd=str(tmp_path), env=env,
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    config = SimConfig.from_dict({"swarm": {"n_robots": 6}, "run": {"max_time": 20.0}, "world": {"name": "Uniform50m"}})
    compiled = simulate(config, 3)
    assert compiled.picked > 0  # a run in which something happens
    assert json.loads(out.stdout) == json.loads(compiled.to_json())
