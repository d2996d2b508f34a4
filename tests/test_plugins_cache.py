"""A controller loaded from a file is served from numba's disk cache in later processes and workers.

Issue 22: every process that loaded examples/controllers/levy.py by path compiled its engine
again (14–16 s) and added one entry to the cache, because the cache index pickles the
controller's NamedTuple classes with a tracker id that was random per process
(core/imports.py ``_stable_class_ids``); a sweep's workers compiled again too, because they ran
a copy by value of the plug-in (plugins.py ``_file_twins``). These tests count the cache's
files (a later process that recompiles adds one), not seconds; the times are
benchmarks/bench_plugin_startup.py's.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

SWEEP = """
import json, sys
import swarmforage as sf
from swarmforage.controllers import load_controller

if __name__ == "__main__":
    load_controller(sys.argv[1] + ":LEVY")
    base = sf.SimConfig.from_dict({"controller": {"kind": "levy"}, "run": {"max_time": 20.0}})
    frame = sf.sweep(base, {"controller.mu": [1.5, 2.5]}, reps=1, workers=2, progress=False, metrics=[])
    print(json.dumps(sorted(frame["distance_m"].tolist())))
"""


@pytest.fixture(scope="module")
def cache(tmp_path_factory) -> Path:
    """One numba cache for this module's processes (the built-in kernel compiles into it once)."""
    return tmp_path_factory.mktemp("numba-cache")


def _cache_files(cache: Path) -> list[str]:
    return sorted(str(p.relative_to(cache)) for p in cache.rglob("*") if p.suffix in (".nbi", ".nbc"))


def _env(cache: Path) -> dict[str, str]:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache), "PYTHONPATH": str(ROOT / "src")}
    env.pop("SWARMFORAGE_CONTROLLERS", None)
    return env


def _run(plugin: Path, cache: Path) -> dict:
    out = subprocess.run([sys.executable, "-m", "swarmforage", "run", "--controller", f"{plugin}:LEVY",
                          "--max-time", "20", "--json"], env=_env(cache), capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads(out.stdout)


@pytest.mark.slow
def test_a_file_loaded_controller_adds_no_cache_entry_in_later_processes_and_workers(tmp_path, cache):
    plugin = tmp_path / "levy.py"
    shutil.copy(ROOT / "examples" / "controllers" / "levy.py", plugin)
    first = _run(plugin, cache)
    after_first = _cache_files(cache)
    assert any("engine_levy" in f for f in after_first)  # the engine around the plug-in was cached
    second = _run(plugin, cache)
    assert _cache_files(cache) == after_first  # served from the cache: no new entry, no new index
    assert second == first
    script = tmp_path / "sweep.py"
    script.write_text(SWEEP)
    out = subprocess.run([sys.executable, str(script), str(plugin)], env=_env(cache), capture_output=True, text=True,
                         cwd=str(tmp_path), timeout=900)
    assert out.returncode == 0, out.stderr[-3000:]
    assert len(json.loads(out.stdout.strip().splitlines()[-1])) == 2
    # the sweep's coordinator and its two spawned workers compiled nothing new around the
    # plug-in either (the grid's configurations differ only in numbers, which the engine takes
    # as arguments); the workers' warm-up compiles the built-in standard kernel, once
    assert [f for f in _cache_files(cache) if "levy" in f] == [f for f in after_first if "levy" in f]


@pytest.mark.slow
def test_an_edited_plugin_file_is_not_served_the_old_engine(tmp_path, cache):
    """The other side of the cache key: a later process that loads an edited file compiles anew
    and its runs follow the new code."""
    plugin = tmp_path / "levy.py"
    source = (ROOT / "examples" / "controllers" / "levy.py").read_text()
    plugin.write_text(source)
    before = _run(plugin, cache)
    edited = source.replace("cs.run_left[i] = length if length < cp.max_step else cp.max_step",
                            "cs.run_left[i] = 0.5 * (length if length < cp.max_step else cp.max_step)")
    assert edited != source
    plugin.write_text(edited)
    after = _run(plugin, cache)
    assert after["robot_distance"] != before["robot_distance"]
