"""Controllers behind one interface: the registry, the engine names none, the two worked examples,
and a controller defined in this file that runs through a sweep, the ledger, a recording and an animation."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pytest
from scipy import stats

from swarmforage import ConfigError, SimConfig, simulate
from swarmforage.controllers import CONTROLLERS, get_controller, load_controller, register_controller
from swarmforage.controllers.base import Controller, home_or_acquire, tumble
from swarmforage.core.jit import kernel_jit
from swarmforage.modes import DRIVE, SEARCH

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src" / "swarmforage"
EXAMPLES = ROOT / "examples" / "controllers"


# --------------------------------------------------------------------------- a controller of this test file
@dataclass(frozen=True)
class SteadyConfig:
    """A random walk whose tumble probability is its one parameter."""

    kind: str = "steady"
    p_turn: float = 0.0025

    def __post_init__(self):
        if not isinstance(self.p_turn, (int, float)) or not 0.0 <= self.p_turn <= 1.0:
            raise ConfigError("controller.p_turn", self.p_turn, "must be a probability in [0, 1]")


class SteadyParams(NamedTuple):
    p_turn: float


@kernel_jit(inline="always")
def steady_decide(i, k_step, st, pr, cs, cp):
    goal = home_or_acquire(i, st, pr, False)
    if goal != DRIVE:
        return goal
    st.swarm.mode[i] = SEARCH
    return tumble(i, k_step, cp.p_turn, 3.141592653589793, 1.5707963267948966, st, pr)


STEADY = Controller(name="steady", config=SteadyConfig, params=lambda config, prepared: SteadyParams(
    config.controller.p_turn), decide=steady_decide)


# --------------------------------------------------------------------------- the registry and the engine
def test_builtins_are_registered_modules():
    assert set(CONTROLLERS) >= {"repatt", "rw", "alns"}
    for name in ("repatt", "rw", "alns"):
        c = get_controller(name)
        assert c.name == name and c.__class__ is Controller
    with pytest.raises(ConfigError, match="controller.kind"):
        get_controller("nope")


def test_nothing_under_engine_names_a_controller():
    pattern = re.compile(r"repatt|random.walk|\balns\b|\brw\b|route|\.kind\b|levy|beacon", re.IGNORECASE)
    for path in sorted((SRC / "engine").glob("*.py")):
        for k, line in enumerate(path.read_text().splitlines(), 1):
            assert not pattern.search(line), f"{path.name}:{k}: {line.strip()}"


def test_file_controller_errors_are_one_line_config_errors(tmp_path):
    with pytest.raises(ConfigError, match="no such file"):
        load_controller(str(tmp_path / "none.py") + ":X")
    (tmp_path / "empty.py").write_text("X = 1\n")
    with pytest.raises(ConfigError, match="no Controller named X"):
        load_controller(str(tmp_path / "empty.py") + ":X")
    (tmp_path / "broken.py").write_text("import math\n\nX = math.sqrt(-1)\n")
    with pytest.raises(ConfigError, match=r"broken.py:X'?: importing it failed at .*broken.py:3: ValueError: math domain"):
        load_controller(str(tmp_path / "broken.py") + ":X")
    (tmp_path / "typo.py").write_text("X = (\n")
    with pytest.raises(ConfigError, match=r"importing it failed at .*typo.py:1: SyntaxError"):
        load_controller(str(tmp_path / "typo.py") + ":X")


# --------------------------------------------------------------------------- the two examples
def distances(kind, seeds=(0, 1, 2), **controller):
    """Per-robot distance driven in 300 s (36 robots), pooled over seeds."""
    cfg = SimConfig.from_dict({"controller": {"kind": kind, **controller}, "run": {"max_time": 300.0}})
    runs = [simulate(cfg, s) for s in seeds]
    return np.concatenate([r.robot_distance for r in runs]), runs


@pytest.mark.parametrize("example", ["levy.py:LEVY", "beacon.py:BEACON"])
def test_example_runs_is_deterministic_and_differs_from_random_walk(example):
    """Both examples spend measurably less of their time driving than RW.

    RW tumbles with P_b = 0.0025 per step (a run of 10 s between tumbles); the Lévy walk with
    mu = 2, min 0.5 m turns after runs of mean 0.5·ln(100)/0.99 = 2.3 m (3.9 s); the beacon
    controller's searchers tumble with p = 0.05 while the attraction they hear falls. Each
    in-place turn costs ~1 s of not driving, so the mean distance in 300 s drops by ~10 %
    (Lévy) and more (beacon): 135 vs 150 m measured, against a standard error of the mean of
    ~1.5 m over 36 robots; a Welch t-test over 108 robots gives p < 1e-6, tested at 1e-3.
    """
    c = load_controller(str(EXAMPLES / example))
    cfg = SimConfig.from_dict({"controller": {"kind": c.name}, "run": {"max_time": 300.0}})
    assert simulate(cfg, 4).to_json() == simulate(cfg, 4).to_json()
    d_new, runs = distances(c.name)
    d_rw, rw_runs = distances("rw")
    assert stats.ttest_ind(d_new, d_rw, equal_var=False).pvalue < 1e-3
    assert d_new.mean() < d_rw.mean()
    if c.name == "beacon":  # only robots that see targets broadcast, and only attraction
        assert all(r.broadcast_time[:, 1].sum() > 0 and r.broadcast_time[:, 0].sum() == 0 for r in runs)
    assert all(r.broadcast_time.sum() == 0 for r in rw_runs)


def test_example_parameters_are_validated():
    load_controller(str(EXAMPLES / "levy.py:LEVY"))
    with pytest.raises(ConfigError, match="controller.mu"):
        SimConfig.from_dict({"controller": {"kind": "levy", "mu": 0.5}})
    with pytest.raises(ConfigError, match="controller.bogus"):
        SimConfig.from_dict({"controller": {"kind": "levy", "bogus": 1}})
    cfg = SimConfig.from_profile("original", controller={"kind": "levy"})  # profile switches it lacks are skipped
    assert cfg.controller.kind == "levy"


# --------------------------------------------------------------------------- the test-file controller everywhere
def test_controller_of_this_file_through_sweep_ledger_recording_and_animation(tmp_path):
    from swarmforage.executors import InlineExecutor
    from swarmforage.experiments.base import GridOptions
    from swarmforage.experiments.sweep import run_sweep
    from swarmforage.experiments.user import user_experiment
    from swarmforage.store import open_store
    from swarmforage.viz import animate

    register_controller(STEADY)
    assert "tests.test_controllers:STEADY" in os.environ["SWARMFORAGE_CONTROLLERS"]
    exp = user_experiment({
        "experiment": {"name": "steady-sweep", "reps": 2},
        "base": {"controller": {"kind": "steady"}, "swarm": {"n_robots": 6}, "run": {"max_time": 30.0}},
        "axes": {"controller.p_turn": [0.001, 0.01]},
    })
    specs = exp.specs(GridOptions())
    assert len(specs) == 4 and len({s.seed for s in specs}) == 4  # the parameter enters key and seed
    with open_store(tmp_path / "ledger.sqlite") as store:
        report = run_sweep(exp, store, InlineExecutor())
        assert (report.total, report.added, report.failed) == (4, 4, 0)
        assert store.count("steady-sweep") == 4
        again = run_sweep(exp, store, InlineExecutor())
        assert (again.reused, again.added) == (4, 0)
    cfg = SimConfig.from_dict(json.loads(specs[0].config_json))
    assert cfg.controller == SteadyConfig(p_turn=0.001)
    result = simulate(cfg, specs[0].seed, record_every=1.0)
    rec = result.recording
    assert rec.pos.shape[0] == 31 and rec.config.controller.kind == "steady"
    info = animate(rec, tmp_path / "steady.gif", fps=5, speed=10.0, size=200, progress=False)
    assert (tmp_path / "steady.gif").stat().st_size > 0 and info is not None


def test_a_worker_process_finds_the_registered_controller():
    """Workers (spawned later) load the controllers named in $SWARMFORAGE_CONTROLLERS."""
    register_controller(STEADY)
    code = ("from swarmforage import SimConfig, simulate; "
            "c = SimConfig.from_dict({'controller': {'kind': 'steady', 'p_turn': 0.01}, 'run': {'max_time': 5.0}}); "
            "print(simulate(c, 1).steps)")
    env = {**os.environ, "PYTHONPATH": f"{ROOT}{os.pathsep}{ROOT / 'src'}"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, cwd=str(ROOT))
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "200"


def test_a_registered_controller_is_an_algorithm_label():
    from swarmforage.experiments.algorithms import algorithm_overrides, apply_algorithm
    from swarmforage.experiments.user import user_experiment

    register_controller(STEADY)
    assert algorithm_overrides("steady") == {"controller": {"kind": "steady"}}
    cfg = apply_algorithm(SimConfig.from_profile("original"), "steady")
    assert cfg.controller == SteadyConfig() and cfg.comm.noise_form == "original"
    exp = user_experiment({"experiment": {"name": "rw-vs-steady", "reps": 1}, "axes": {"algorithm": ["rw", "steady"]}})
    kinds = [json.loads(s.config_json)["controller"]["kind"] for s in exp.specs()]
    assert kinds == ["rw", "steady"]
    with pytest.raises(ConfigError, match="algorithm"):
        algorithm_overrides("nope")
