"""Plug-ins reach a sweep's worker processes (swarmforage.plugins).

The notebook case: a controller, a noise form and a detector defined in ``__main__`` (a script
stands in for a notebook: the same module name, nothing a worker could import) are swept on
two spawned workers and on a Dask worker; every run equals the same run done in the caller. A file loaded by path
(a TOML experiment's ``plugins``) is checked the same way through the command line. Before plug-ins travelled with the run function, each of these runs failed in the
worker with "comm.noise_form = 'laplace': must be one of paper, original".
"""

from __future__ import annotations

import inspect
import json
import os
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from swarmforage import ConfigError, SimConfig, simulate, sweep
from swarmforage.core.imports import load_module
from swarmforage.core.jit import kernel_jit
from swarmforage.models.noise import NoiseForm, paper_variance, register_noise_form
from swarmforage.plugins import Plugins, in_use

from .test_controllers import SteadyConfig, SteadyParams, steady_decide
from .test_models_vision import MemorylessConfig, memoryless_detect

ROOT = Path(__file__).resolve().parents[1]

# plug-ins of this suite and of examples/, defined again in the script's __main__: the example's
# Laplace form, tests/test_models_vision.py's memoryless detector, tests/test_controllers.py's controller
_EXAMPLE_FORM = ROOT / "examples" / "plugins" / "laplace.py"
_LAPLACE = load_module(str(_EXAMPLE_FORM), "--plugin", "swarmforage_plugins")[0]
DEFINITIONS = "\n\n".join(inspect.getsource(o) for o in (
    _LAPLACE.unit_laplace.py_func, _LAPLACE.laplace_reading.py_func, MemorylessConfig, memoryless_detect.py_func,
    SteadyConfig, SteadyParams, steady_decide.py_func))

SCRIPT = '''
import json, math, sys
from swarmforage import ConfigError
from dataclasses import dataclass
from typing import NamedTuple
import swarmforage as sf
from swarmforage.controllers import register_controller
from swarmforage.controllers.base import Controller, home_or_acquire, tumble
from swarmforage.core import rng
from swarmforage.core.jit import kernel_jit
from swarmforage.experiments.algorithms import apply_algorithm
from swarmforage.models.noise import NoiseForm, register_noise_form
from swarmforage.models.vision import DetectorModel, register_detector
from swarmforage.modes import DRIVE, SEARCH


''' + DEFINITIONS + '''


if __name__ == "__main__":
    register_controller(Controller(name="steady", config=SteadyConfig, decide=steady_decide,
                                   params=lambda config, prepared: SteadyParams(config.controller.p_turn)))
    register_noise_form(NoiseForm("laplace", lambda c: ((c.noise_rel_std * c.noise) ** 2,), reading=laplace_reading))
    register_detector(DetectorModel("memoryless", params=lambda v: (float(v.detector_params.p_detect),),
                                    detect=memoryless_detect, config=MemorylessConfig))
    base = sf.SimConfig.from_dict({"world": {"name": "One50m"}, "swarm": {"n_robots": 12}, "run": {"max_time": 150.0},
                                   "comm": {"noise_form": "laplace", "queue": 5},
                                   "vision": {"detector": "memoryless", "detector_params": {"p_detect": 0.6}}})
    local = sf.sweep(base, {"algorithm": ["n100q5", "steady"]}, reps=2, workers=2, progress=False, metrics=[])
    dask = sf.sweep(base, {"algorithm": ["steady"]}, reps=2, workers=1, executor="dask", progress=False, metrics=[])
    out = []
    for executor, frame in (("local", local), ("dask", dask)):
        for row in frame.to_dict("records"):
            here = sf.simulate(apply_algorithm(base, row["algorithm"]), int(row["seed"])).to_row()
            out.append({"executor": executor, "algorithm": row["algorithm"], "seed": int(row["seed"]),
                        "worker": {k: row[k] for k in ("t_end", "picked", "delivered", "steps", "distance_m")},
                        "caller": {k: here[k] for k in ("t_end", "picked", "delivered", "steps", "distance_m")}})
    print(json.dumps(out))
'''


def test_plugins_defined_in_main_reach_the_workers(tmp_path):
    script = tmp_path / "notebook_like.py"
    script.write_text(SCRIPT)
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    env.pop("SWARMFORAGE_CONTROLLERS", None)
    out = subprocess.run([sys.executable, str(script)],
                         env=env, capture_output=True, text=True, cwd=str(tmp_path), timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    rows = json.loads(out.stdout.strip().splitlines()[-1])
    local = [r for r in rows if r["executor"] == "local"]
    assert sorted(r["algorithm"] for r in local) == ["n100q5", "n100q5", "steady", "steady"]
    for r in rows:  # spawned workers and a Dask worker alike
        assert r["worker"] == r["caller"], r
    # the runs really used the plug-ins: they moved, and the two controllers differ
    assert all(r["worker"]["distance_m"] > 0 for r in rows)
    assert len({json.dumps(r["worker"], sort_keys=True) for r in local}) == 4
    steady = {r["seed"]: r["worker"] for r in local if r["algorithm"] == "steady"}
    assert {r["seed"]: r["worker"] for r in rows if r["executor"] == "dask"} == steady


def test_in_use_finds_only_the_registered_plugins_the_runs_name():
    double = NoiseForm("double-test", lambda c: ((2.0 * c.noise_rel_std * c.noise) ** 2,), paper_variance)
    register_noise_form(double)
    plain = SimConfig().to_dict()
    assert not in_use([plain, SimConfig.from_profile("original").to_dict()])
    named = SimConfig.from_dict({"comm": {"noise_form": "double-test"}}).to_dict()
    found = in_use([plain, named, named])
    assert found == Plugins(noise_forms=(double,)) and found.names == ["noise form double-test"]


def test_a_plugin_that_cannot_travel_is_a_clear_error_before_any_run(tmp_path):
    lock = threading.Lock()  # cannot be pickled
    register_noise_form(NoiseForm("locked-test", lambda c: (lock.locked() + c.noise,), paper_variance))
    store = tmp_path / "runs.sqlite"
    with pytest.raises(ConfigError, match="noise form locked-test.*cannot be sent to the worker processes"):
        sweep(SimConfig.from_dict({"comm": {"noise_form": "locked-test"}}), {"comm.noise": [1.0]}, reps=1,
              workers=1, store=store, progress=False, metrics=[])
    assert not store.exists()  # nothing started, nothing written


def test_the_example_toml_experiment_imports_its_plugin_and_its_workers_get_it(tmp_path):
    """examples/plugins/noise_forms.toml (``plugins = ["laplace.py"]``, beside it) on two workers:
    every stored run equals the run done here, and the two forms differ."""
    from swarmforage.cli import main
    from swarmforage.store import open_store

    store = tmp_path / "s.sqlite"
    toml = ROOT / "examples" / "plugins" / "noise_forms.toml"
    assert main(["experiment", str(toml), "--quick", "--store", str(store), "--workers", "2"]) == 0
    with open_store(store, readonly=True) as s:
        runs = list(s.rows())
    assert sorted(json.loads(r["config_json"])["comm"]["noise_form"] for r in runs) == ["laplace"] * 4 + ["paper"] * 4
    for run in runs:
        config = SimConfig.from_dict(json.loads(run["config_json"]))
        assert json.loads(run["result_json"]) == json.loads(simulate(config, run["seed"]).to_json())
    by_form = {}
    for run in runs:
        by_form.setdefault(json.loads(run["config_json"])["comm"]["noise_form"], set()).add(run["result_json"])
    assert not by_form["paper"] & by_form["laplace"]


def test_a_bad_plugins_entry_is_a_config_error_naming_it(tmp_path):
    from swarmforage.experiments.user import load_user_experiment

    toml = tmp_path / "e.toml"
    toml.write_text('[experiment]\nname = "x"\nplugins = ["missing.py"]\n[axes]\n"comm.noise" = [1.0]\n')
    with pytest.raises(ConfigError, match="experiment.plugins.*missing.py.*no such file"):
        load_user_experiment(toml)
    toml.write_text('[experiment]\nname = "x"\nplugins = "laplace.py"\n[axes]\n"comm.noise" = [1.0]\n')
    with pytest.raises(ConfigError, match="experiment.plugins.*must be a list"):
        load_user_experiment(toml)


def test_run_plugin_imports_a_file_before_reading_the_flags():
    args = [sys.executable, "-m", "swarmforage.cli", "run", "--set", 'comm.noise_form="laplace"', "--robots", "8",
            "--max-time", "60", "--seed", "3", "--json"]
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    without = subprocess.run(args, env=env, capture_output=True, text=True, timeout=300)
    assert without.returncode == 2 and "comm.noise_form" in without.stderr
    with_it = subprocess.run(args + ["--plugin", str(_EXAMPLE_FORM)], env=env, capture_output=True, text=True,
                             timeout=300)
    assert with_it.returncode == 0, with_it.stderr[-2000:]
    config = SimConfig.from_dict({"comm": {"noise_form": "laplace"}, "swarm": {"n_robots": 8},
                                  "run": {"max_time": 60.0}})
    assert json.loads(with_it.stdout) == json.loads(simulate(config, 3).to_json())


@kernel_jit(inline="always")
def _exact_reading(k_step, xy, bcast, S, V, comm, R):
    for i in range(S.shape[1]):
        for k in range(S.shape[0]):
            R[k, i] = S[k, i]


@kernel_jit(inline="always")
def _inverted_reading(k_step, xy, bcast, S, V, comm, R):
    for i in range(S.shape[1]):
        for k in range(S.shape[0]):
            R[k, i] = -S[k, i]


def test_a_plugin_registered_again_with_other_code_gets_its_own_engine():
    """Editing a form or detector in a notebook and registering it again under the same name
    must not reuse the engine compiled around the old code (it did: engines were keyed by name)."""
    from swarmforage.controllers import get_controller
    from swarmforage.engine.kernel import compile_engine
    from swarmforage.engine.perception import make_update_vision
    from swarmforage.models.vision import DETECTORS, DetectorModel, markov_detect

    repatt, markov = get_controller("repatt"), DETECTORS["markov"]
    exact = NoiseForm("edited-test", lambda c: (), reading=_exact_reading)
    inverted = NoiseForm("edited-test", lambda c: (), reading=_inverted_reading)
    assert exact.identity != inverted.identity
    assert exact.identity == NoiseForm("edited-test", lambda c: (1.0,), reading=_exact_reading).identity
    first, second = compile_engine(repatt, exact, markov), compile_engine(repatt, inverted, markov)
    assert first is not second and first.run_until._uuid != second.run_until._uuid
    assert compile_engine(repatt, exact, markov) is first  # the same code: the same engine
    # A detector: the vision update compiled around it must be the new code's. (Comparing the two
    # engines proved nothing — they always differ — while the update was cached by name only.)
    chain = DetectorModel("edited-detector", params=lambda v: (), detect=markov_detect)
    other = DetectorModel("edited-detector", params=lambda v: (), detect=_always_seen)

    def calls(update):  # the detect function the update's closure calls
        return [c.cell_contents for c in update.py_func.__closure__
                if any(c.cell_contents is f for f in (markov_detect, _always_seen))]

    assert calls(make_update_vision(chain)) == [markov_detect] and calls(make_update_vision(other)) == [_always_seen]
    assert make_update_vision(DetectorModel("edited-detector", params=lambda v: (1.0,), detect=markov_detect)) \
        is make_update_vision(chain)  # the same code: the same update


@kernel_jit(inline="always")
def _always_seen(was_seen, k_robot, target, det):
    return True


def _cell(tmp_path, name: str, sign: str, module_name: str = "edited_cell"):
    """A notebook cell stand-in: the module ``module_name`` with a reading whose helper has ``sign``."""
    import importlib.util

    path = tmp_path / f"{name}.py"
    path.write_text("from swarmforage.core.jit import kernel_jit\n\n"
                    f"@kernel_jit(inline='always')\ndef helper(x):\n    return {sign}x\n\n"
                    "@kernel_jit(inline='always')\ndef reading(k_step, xy, bcast, S, V, comm, R):\n"
                    "    for i in range(S.shape[1]):\n        for k in range(S.shape[0]):\n"
                    "            R[k, i] = helper(S[k, i])\n")
    spec = importlib.util.spec_from_file_location(module_name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_editing_only_a_helper_changes_the_identity(tmp_path):
    """The top-level function's own identity (module, name, source) is unchanged when only its
    helper is edited; the code identity follows the helper."""
    from swarmforage.controllers import get_controller
    from swarmforage.engine.kernel import compile_engine
    from swarmforage.models.vision import DETECTORS

    before, after = _cell(tmp_path, "before", "+"), _cell(tmp_path, "after", "-")
    assert before.reading._uuid == after.reading._uuid and before.helper._uuid != after.helper._uuid
    old, new = (NoiseForm("helper-test", lambda c: (), reading=m.reading) for m in (before, after))
    assert old.identity != new.identity
    repatt, markov = get_controller("repatt"), DETECTORS["markov"]
    assert compile_engine(repatt, old, markov) is not compile_engine(repatt, new, markov)


def _serve_and_get(store: Path, key: str, *plugin: str):
    """Start ``swarmforage serve`` in a fresh process (with ``--plugin`` files), GET the run's API, stop it."""
    import re
    import signal

    import httpx

    proc = subprocess.Popen([sys.executable, "-m", "swarmforage.cli", "serve", "--store", str(store), "--port", "0",
                             *[a for p in plugin for a in ("--plugin", p)]],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONUNBUFFERED": "1", "PYTHONPATH": str(ROOT / "src")})
    try:
        url = re.search(r"at (http://127\.0\.0\.1:\d+)/", proc.stdout.readline()).group(1)
        return httpx.get(f"{url}/api/run/{key}", timeout=300)
    finally:
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=30)


def test_serve_replays_a_plugin_run_with_plugin_and_says_why_without(tmp_path):
    from swarmforage.cli import main
    from swarmforage.store import open_store

    toml = tmp_path / "e.toml"
    toml.write_text(f'[experiment]\nname = "serve-test"\nreps = 1\nplugins = ["{_EXAMPLE_FORM}"]\n'
                    '[base]\nworld = { name = "One50m" }\nswarm = { n_robots = 10 }\nrun = { max_time = 60.0 }\n'
                    'comm = { noise_form = "laplace", queue = 5 }\n[axes]\n"comm.noise" = [100.0]\n')
    store = tmp_path / "s.sqlite"
    assert main(["experiment", str(toml), "--store", str(store), "--workers", "1"]) == 0
    with open_store(store, readonly=True) as s:
        (key,) = [r["run_key"] for r in s.rows()]
    refused = _serve_and_get(store, key)
    assert refused.status_code == 422 and "'laplace'" in refused.json()["error"] and "--plugin" in refused.json()["error"]
    replayed = _serve_and_get(store, key, str(_EXAMPLE_FORM))
    assert replayed.status_code == 200 and replayed.json()["matches"] is True
    code = _LAPLACE.LAPLACE.source_identity  # recorded with the runs, and the code loaded by --plugin
    assert replayed.json()["plugins"] == {"noise form laplace": {"stored": code, "loaded": code}}


def test_the_ledger_records_a_plugins_source_wherever_it_was_loaded_from(tmp_path):
    """The same source in another module (a file loaded from another folder) compiles its own
    engine but is the same code to the ledger; an edit to a helper is not."""
    here, there = _cell(tmp_path, "here", "+", "cell_here"), _cell(tmp_path, "there", "+", "cell_there")
    edited = _cell(tmp_path, "edited", "-", "cell_edited")
    forms = [NoiseForm("source-test", lambda c: (), reading=m.reading) for m in (here, there, edited)]
    assert forms[0].identity != forms[1].identity
    assert forms[0].source_identity == forms[1].source_identity != forms[2].source_identity
    assert Plugins(noise_forms=(forms[0],)).identities() == {"noise form source-test": forms[0].source_identity}


def test_a_sweep_refuses_to_add_runs_of_an_edited_plugin_to_runs_of_the_old_one(tmp_path):
    """A run's key names its noise form, not its code: resuming a sweep after the plug-in was
    edited would have mixed both versions' runs under one grid point. It is refused before any
    run starts, and the same code resumes."""
    from swarmforage.cli import main
    from swarmforage.store import open_store

    def experiment(plugin: Path) -> Path:
        toml = tmp_path / f"{plugin.parent.name}.toml"
        toml.write_text(f'[experiment]\nname = "edit-test"\nreps = 1\nplugins = ["{plugin}"]\n'
                        '[base]\nworld = { name = "One50m" }\nswarm = { n_robots = 10 }\nrun = { max_time = 60.0 }\n'
                        'comm = { noise_form = "laplace", queue = 5 }\n[axes]\n"comm.noise" = [100.0]\n')
        return toml

    store = tmp_path / "s.sqlite"
    assert main(["experiment", str(experiment(_EXAMPLE_FORM)), "--store", str(store), "--workers", "1"]) == 0
    with open_store(store, readonly=True) as s:
        assert s.plugin_identities("edit-test") == {"noise form laplace": _LAPLACE.LAPLACE.source_identity}
    edited = tmp_path / "edited" / "laplace.py"
    edited.parent.mkdir()
    edited.write_text(_EXAMPLE_FORM.read_text().replace("1e-300", "1e-299"))  # a helper's source changes
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    refused = subprocess.run([sys.executable, "-m", "swarmforage.cli", "experiment", str(experiment(edited)),
                              "--store", str(store), "--reps", "2", "--workers", "1"],
                             env=env, capture_output=True, text=True, timeout=300)
    assert refused.returncode == 2, refused.stderr[-2000:]
    assert "noise form laplace" in refused.stderr and "made by another version" in refused.stderr
    with open_store(store, readonly=True) as s:
        assert s.count("edit-test") == 1
    assert main(["experiment", str(experiment(_EXAMPLE_FORM)), "--store", str(store), "--reps", "2",
                 "--workers", "1"]) == 0
    with open_store(store, readonly=True) as s:
        assert s.count("edit-test") == 2


def test_a_worker_takes_the_callers_version_of_a_plugin_it_already_holds():
    """A long-lived worker holding an older version (same name) of a carried form ends up with the carried one."""
    from swarmforage.models.noise import NOISE_FORMS
    from swarmforage.plugins import register

    old = NoiseForm("versioned-test", lambda c: (1.0,), paper_variance)
    new = NoiseForm("versioned-test", lambda c: (2.0,), paper_variance)
    register_noise_form(old)
    register(Plugins(noise_forms=(new,)))
    assert NOISE_FORMS["versioned-test"] is new


def test_a_controller_registered_by_a_plugin_file_is_remembered_by_its_path(tmp_path, monkeypatch):
    """Workers that load ``$SWARMFORAGE_CONTROLLERS`` must find it: the file's path, not the name
    the file was imported under (which no other process can import)."""
    from swarmforage.controllers import ENV

    monkeypatch.delenv(ENV, raising=False)
    plugin = tmp_path / "walker_plugin.py"
    plugin.write_text((ROOT / "examples" / "controllers" / "levy.py").read_text()
                      + "\nfrom swarmforage.controllers import register_controller\nregister_controller(LEVY)\n")
    load_module(str(plugin), "--plugin", "swarmforage_plugins")
    assert os.environ[ENV].split(";")[-1] == f"{plugin.resolve()}:LEVY"


@kernel_jit(inline="always")
def _never_seen(was_seen, k_robot, target, det):
    return False


def test_a_detector_registered_again_with_other_code_runs_its_new_code():
    """A detector edited and registered again under the same name (a notebook cell run again)
    must run its new code: with the old, every target in view is seen and robots pick; with the
    new, none is ever seen, so none is picked. (The compiled vision update was cached by the
    detector's name only, so the second run used the first one's code.)"""
    from swarmforage.models.vision import DetectorModel, register_detector

    register_detector(DetectorModel("reregistered-test", params=lambda v: (), detect=_always_seen,
                                    draws=lambda det: False))
    config = SimConfig.from_dict({"swarm": {"n_robots": 12}, "run": {"max_time": 300.0},
                                  "vision": {"detector": "reregistered-test"}})
    old = simulate(config, 4)
    register_detector(DetectorModel("reregistered-test", params=lambda v: (), detect=_never_seen,
                                    draws=lambda det: False))
    new = simulate(config, 4)
    assert old.picked > 0 and new.picked == 0


_CONSTANT_FORM = '''
import math
import numpy as np
from swarmforage.core.jit import kernel_jit
from swarmforage.models.noise import NoiseForm

GAIN = {gain}  # a module-level constant the compiled code reads (numba freezes it in)
OFFSETS = np.array([0.0, {offset}])


@kernel_jit(inline="always")
def scaled(x):
    return GAIN * x


@kernel_jit(inline="always")
def reading(k_step, xy, bcast, S, V, comm, R):
    for i in range(S.shape[1]):
        for k in range(S.shape[0]):
            R[k, i] = scaled(S[k, i]) + OFFSETS[k]


FORM = NoiseForm("constant-test", lambda c: (), reading=reading)
'''


def test_an_edited_module_level_constant_is_other_code_to_the_ledger(tmp_path):
    """Issue 26: only the functions' source was hashed, so editing a constant that a plug-in's
    compiled code reads (here in a helper, and an array) kept its identity and a resumed sweep
    mixed runs of old and new code under one grid point. Now the values are part of both
    identities, and Store.check_plugins refuses the edited version."""
    from .experiments_fakes import new_run

    from swarmforage.store import open_store

    def form(folder: str, gain: str, offset: str = "0.0"):
        path = tmp_path / folder / "constant_form.py"
        path.parent.mkdir()
        path.write_text(_CONSTANT_FORM.format(gain=gain, offset=offset))
        return load_module(str(path), "--plugin", "swarmforage_plugins")[0].FORM

    original, same, gain, offset = form("a", "2.0"), form("b", "2.0"), form("c", "3.0"), form("d", "2.0", "1.0")
    assert original.source_identity == same.source_identity  # the same code loaded from another folder
    assert len({original.source_identity, gain.source_identity, offset.source_identity}) == 3
    assert len({original.identity, gain.identity, offset.identity}) == 3  # and each compiles its own engine
    with open_store(tmp_path / "s.sqlite") as st:
        assert st.add([new_run(0)], Plugins(noise_forms=(original,)).identities()) == 1
        st.check_plugins("e", Plugins(noise_forms=(same,)).identities())  # unchanged code resumes
        for edited in (gain, offset):
            with pytest.raises(ConfigError, match="noise form constant-test.*made by another version"):
                st.check_plugins("e", Plugins(noise_forms=(edited,)).identities())
