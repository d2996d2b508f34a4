"""The evolution loop's machinery: worker processes give the same evolution as one process, the pool
starts its workers at once, and a generation reads back only its own runs from the ledger.

Tiny evolutions as in tests/test_design_evolve.py (12 robots, ``run.stop_fraction`` 0.1); the
local executor's workers are real spawned processes (each loads the compiled kernel: seconds).
"""

from __future__ import annotations

import pandas as pd
import pytest

from swarmforage import SimConfig, simulate
from swarmforage import store as store_module
from swarmforage.design.evolve import evolve
from swarmforage.executors import InlineExecutor, LocalExecutor
from swarmforage.experiments.base import canonical_json, config_key, run_key
from swarmforage.store import NewRun, open_store

BASE = SimConfig.from_dict({"controller": {"kind": "mlp"}, "swarm": {"n_robots": 12},
                            "run": {"max_time": 400.0, "stop_fraction": 0.1}})
INSTANCES = {"world": ["One50m", "Uniform50m"]}


def small(store, **kwargs):
    return evolve(BASE, INSTANCES, generations=2, popsize=4, sigma0=0.5, seed=5, store=store, validate=2, reps=2,
                  progress=False, **kwargs)


def test_an_evolution_on_two_workers_equals_one_on_one_worker_and_in_process(tmp_path):
    """Same seed, same evolution whatever runs it: 1 or 2 worker processes, or the calling process.

    Two workers finish the runs in another order (and write them in other batches), so this
    fails if a value depended on the order, the worker or the batching."""
    one = small(tmp_path / "one.sqlite", workers=1)
    two = small(tmp_path / "two.sqlite", workers=2)
    inline = small(tmp_path / "inline.sqlite", executor=InlineExecutor())
    for other in (two, inline):
        pd.testing.assert_frame_equal(one.generations, other.generations)
        pd.testing.assert_frame_equal(one.history, other.history)
        pd.testing.assert_frame_equal(one.validation_runs, other.validation_runs)
        assert one.best == other.best and one.score == other.score and one.runs == other.runs
    with open_store(tmp_path / "one.sqlite") as a, open_store(tmp_path / "two.sqlite") as b:
        assert a.keys() == b.keys() and a.count() == one.runs


def test_the_local_pool_spawns_every_worker_when_it_starts():
    """Not one per task on demand: right after ``start()`` (before any task) every worker process exists."""
    ex = LocalExecutor(2)
    try:
        ex.start()
        assert ex._pool is not None
        processes = list(ex._pool._processes.values())  # no public handle before Python 3.14
        assert len(processes) == 2
    finally:
        ex.close()
    assert all(_ended(p) for p in processes)


def _ended(p) -> bool:
    """Whether worker process ``p`` has exited. Not ``p.is_alive()``: the pool's manager thread
    reaps its workers too, and when it wins the ``waitpid`` race ``is_alive()`` here reads
    ECHILD as "running" for an instant (seen: a gone process, exit code -15, reported alive).
    So: an exit code, or no such process, or a zombie waiting to be reaped."""
    if p.exitcode is not None:
        return True
    try:
        with open(f"/proc/{p.pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] == "Z"
    except FileNotFoundError:
        return True


def _stored(config: SimConfig, seed: int, experiment: str) -> NewRun:
    cj = canonical_json(config.to_dict())
    result = simulate(config, seed)
    return NewRun(run_key(cj, seed), experiment, canonical_json({"n": config.swarm.n_robots}), 0, config_key(cj), cj,
                  seed, result.t_90, result.t_end, result.censored, result.to_json(), "test")


@pytest.mark.parametrize("batch", [2, 500])
def test_runs_of_some_configurations_are_those_of_the_full_read(tmp_path, monkeypatch, batch):
    """``Store.runs(experiment, config_keys=...)`` gives exactly the full read's runs of those
    configurations, of that experiment only (with IN lists of 2 values too, so the batching of
    the query is exercised)."""
    monkeypatch.setattr(store_module, "_IN_BATCH", batch)
    short = SimConfig.from_dict({"swarm": {"n_robots": 2}, "run": {"max_time": 2.0}})
    configs = [short.replace(swarm={"n_robots": n}) for n in (2, 3, 4, 5, 6)]
    with open_store(tmp_path / "l.sqlite") as led:
        led.add([_stored(c, s, "a") for c in configs for s in (1, 2)] + [_stored(configs[0], 9, "b")])
        full = led.runs("a")
        assert len(full) == 10
        for chosen in ([configs[0]], configs[1:4], configs, []):
            keys = {config_key(canonical_json(c.to_dict())) for c in chosen}
            assert led.runs("a", config_keys=keys) == [r for r in full if r.config_key in keys]
            assert len(led.runs("a", config_keys=keys)) == 2 * len(chosen)
        assert [r.seed for r in led.runs("b", config_keys={full[0].config_key, led.runs("b")[0].config_key})] == [9]
        with_results = led.runs("a", with_results=True, config_keys={full[0].config_key})
        assert [r.result for r in with_results] == [r.result for r in led.runs("a", with_results=True)
                                                    if r.config_key == full[0].config_key]
