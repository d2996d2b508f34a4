"""Plan cache: memory and disk hits, keys, atomic files, $SWARMFORAGE_CACHE."""

from __future__ import annotations

import json

import numpy as np

from swarmforage.planning import PlanCache, Problem, cache_dir, plan, plan_key


def problem(k=8):
    rng = np.random.default_rng(4)
    return Problem(rng.uniform(-10, 10, (10, 2)), np.zeros((2, 3)) + [0.8, 0.0, 0.0], k=k, speed=0.605)


class CountingPlanner:
    def __init__(self):
        self.calls = 0

    def __call__(self, *args, **kwargs):
        self.calls += 1
        return plan(*args, **kwargs)


def test_hit_returns_the_identical_plan(tmp_path):
    counter = CountingPlanner()
    cache = PlanCache(tmp_path, planner=counter)
    first = cache.get(problem(), 30, 1)
    assert cache.get(problem(), 30, 1) is first  # memory hit
    from_disk = PlanCache(tmp_path, planner=counter).get(problem(), 30, 1)  # a new process: disk hit
    assert from_disk == first
    assert counter.calls == 1
    files = list(tmp_path.iterdir())
    assert [f.name for f in files] == [f"{plan_key(problem(), 30, 1)}.json"]
    assert json.loads(files[0].read_text())["routes"] == [list(r) for r in first.routes]


def test_key_changes_with_iterations_seed_and_instance(tmp_path):
    keys = {plan_key(problem(), 30, 1), plan_key(problem(), 31, 1), plan_key(problem(), 30, 2),
            plan_key(problem(k=7), 30, 1)}
    assert len(keys) == 4
    counter = CountingPlanner()
    cache = PlanCache(tmp_path, planner=counter)
    cache.get(problem(), 30, 1)
    cache.get(problem(), 30, 2)
    assert counter.calls == 2


def test_a_broken_file_is_planned_again(tmp_path):
    key = plan_key(problem(), 20, 0)
    (tmp_path / f"{key}.json").write_text('{"key": "')  # half a file
    counter = CountingPlanner()
    result = PlanCache(tmp_path, planner=counter).get(problem(), 20, 0)
    assert counter.calls == 1
    assert json.loads((tmp_path / f"{key}.json").read_text())["makespan_s"] == result.makespan_s
    assert not [f for f in tmp_path.iterdir() if f.name.endswith(".tmp")]


def test_cache_dir_follows_the_environment(tmp_path, monkeypatch):
    monkeypatch.setenv("SWARMFORAGE_CACHE", str(tmp_path / "plans"))
    assert cache_dir() == tmp_path / "plans"
    PlanCache().get(problem(), 10, 0)
    assert len(list((tmp_path / "plans").glob("*.json"))) == 1
    monkeypatch.delenv("SWARMFORAGE_CACHE")
    assert cache_dir().parts[-3:] == (".cache", "swarmforage", "plans")


def test_memory_only_cache_writes_nothing(tmp_path, monkeypatch):
    monkeypatch.setenv("SWARMFORAGE_CACHE", str(tmp_path))
    cache = PlanCache(False)
    assert cache.get(problem(), 10, 0) is cache.get(problem(), 10, 0)
    assert not list(tmp_path.iterdir())


class SlowFilePlanner:
    """Plans after a pause and leaves one line per call in ``log`` (picklable, for worker processes)."""

    def __init__(self, log):
        self.log = str(log)

    def __call__(self, *args, **kwargs):
        import time

        with open(self.log, "a") as f:
            f.write("planned\n")
        time.sleep(0.5)
        return plan(*args, **kwargs)


def _plan_in_worker(folder, log):
    return PlanCache(folder, planner=SlowFilePlanner(log)).get(problem(), 30, 1).routes


def test_parallel_workers_plan_an_instance_once(tmp_path):
    """Two processes miss at once: the lock lets one plan while the other waits and reads its file."""
    import concurrent.futures as cf
    import multiprocessing as mp

    log = tmp_path / "calls.txt"
    with cf.ProcessPoolExecutor(max_workers=2, mp_context=mp.get_context("spawn")) as pool:
        routes = list(pool.map(_plan_in_worker, [tmp_path / "plans"] * 2, [log] * 2))
    assert routes[0] == routes[1]
    assert log.read_text().count("planned") == 1
