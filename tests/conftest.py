"""Test-wide isolation: plan caches and user presets go to a temporary folder, never the user's home."""

from __future__ import annotations

import signal

import pytest

# A shell without job control starts a background job (``make test &``, ``nohup make test &``) with SIGINT
# ignored, and every process it starts inherits that: the tests that stop a run, a sweep or the server with
# Ctrl-C (SIGINT) would then wait for a process that never sees it. A handler, unlike SIG_IGN, is reset to the
# default on exec, so the processes the tests start get Python's own Ctrl-C behaviour again.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)


@pytest.fixture(autouse=True, scope="session")
def _isolated_user_dirs(tmp_path_factory):
    mp = pytest.MonkeyPatch()
    base = tmp_path_factory.mktemp("swarmforage-home")
    mp.setenv("SWARMFORAGE_CACHE", str(base / "plans"))
    mp.setenv("SWARMFORAGE_HOME", str(base / "home"))
    yield
    mp.undo()


#: Test modules left out by ``pytest -m "not slow"`` (``make test-fast``): those that compile
#: engines for many configurations or controllers, run statistical or full-length simulations,
#: or drive other processes (the CLI, sweeps' workers, Dask, notebooks, browsers). A test of
#: another module may also be marked ``@pytest.mark.slow`` on its own.
SLOW_MODULES = frozenset({
    "test_batch", "test_cli_experiments", "test_cli_run", "test_cli_viz", "test_collect", "test_collect_ledger",
    "test_controllers", "test_controllers_routes", "test_determinism", "test_engine_invariants",
    "test_engine_neighbours", "test_engine_reference", "test_engine_statistics", "test_envs",
    "test_example_sweep_notebook", "test_executors", "test_experiments_claims", "test_experiments_figures",
    "test_experiments_vision_1d", "test_packaging", "test_planning_alns", "test_planning_cli", "test_plugins",
    "test_recording", "test_reliability_dask", "test_reliability_errors", "test_reliability_fits",
    "test_reliability_fuzz", "test_reliability_plans", "test_reliability_shutdown", "test_reliability_writes",
    "test_simulation_steps", "test_viz_animate", "test_viz_browser", "test_viz_notebook", "test_viz_player",
    "test_viz_server",
    # compile-heavy or subprocess-heavy modules added with the design, RL, backend and reliability work
    "test_backend", "test_controller_interface", "test_controllers_mlp", "test_design_evolve", "test_design_evolve_loop",
    "test_design_tune",
    "test_docs_commands", "test_engine_safety", "test_envs_example", "test_envs_tasks", "test_experiments_claims_rules",
    "test_models_noise_fields", "test_plugins_cache", "test_plugins_cli", "test_reliability_inputs",
    "test_reliability_ledgers", "test_reliability_server", "test_recording_controller_state",
})


def pytest_collection_modifyitems(config, items):
    for item in items:
        if item.module is not None and item.module.__name__.rpartition(".")[2] in SLOW_MODULES:
            item.add_marker(pytest.mark.slow)
