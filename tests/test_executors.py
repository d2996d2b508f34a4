"""Executors and the sweep driver: chunks, failures, Ctrl-C, worker environment, Dask = local."""

from __future__ import annotations

import json
import os

import pytest

from .experiments_fakes import env_run, failing_run, fake_run
from swarmforage.config import ConfigError
from swarmforage.executors import (WORKER_ENV, DaskExecutor, InlineExecutor, LocalExecutor, RunItem, make_executor,
                                   run_chunk)
from swarmforage.experiments.base import Experiment, GridOptions, GridPoint
from swarmforage.experiments.sweep import chunk_size_for, run_sweep
from swarmforage.experiments.user import user_experiment
from swarmforage.store import open_store


def _fake_experiment(n=6, run=fake_run, extra=None):
    extra = extra or {}
    return Experiment(name="fake", title="fake", grid=lambda r: [GridPoint({"i": i}, {"offset": i, **extra.get(i, {})})
                                                                 for i in range(n)],
                      table=lambda runs: None, run=run, default_reps=2)


def test_run_chunk_isolates_failures():
    items = [RunItem("a", json.dumps({"fail": True}), 1), RunItem("b", "{}", 2)]
    out = run_chunk(failing_run, items)
    assert [o.run_key for o in out] == ["a", "b"]
    assert out[0].result_json is None and "meant to fail" in out[0].error
    assert out[1].error is None and json.loads(out[1].result_json)["seed"] == 2


def test_chunk_size_keeps_every_worker_busy():
    assert chunk_size_for(10, 2) == 1
    assert chunk_size_for(100, 2) == 4
    assert chunk_size_for(10**6, 2) == 16


def test_make_executor_validates():
    with pytest.raises(ConfigError, match="--executor"):
        make_executor("threads")
    with pytest.raises(ConfigError, match="--scheduler"):
        make_executor("local", scheduler="tcp://x:1")
    with pytest.raises(ConfigError, match="--workers"):
        make_executor("local", workers=0)
    assert isinstance(make_executor("dask"), DaskExecutor)


def test_local_workers_are_single_threaded_and_env_is_restored():
    before = {k: os.environ.get(k) for k in WORKER_ENV}
    ex = LocalExecutor(workers=2)
    ex.start()
    try:
        chunks = [[RunItem(f"k{i}", "{}", i)] for i in range(4)]
        outs = [o for batch in ex.map(env_run, chunks) for o in batch]
    finally:
        ex.close()
    assert sorted(o.run_key for o in outs) == ["k0", "k1", "k2", "k3"]
    assert {json.loads(o.result_json)["numba_threads"] for o in outs} == {"1"}
    assert {k: os.environ.get(k) for k in WORKER_ENV} == before


def test_sweep_resumes_and_retries_failures(tmp_path):
    exp = _fake_experiment(extra={3: {"fail": True}}, run=failing_run)
    with open_store(tmp_path / "s.sqlite") as st:
        first = run_sweep(exp, st, InlineExecutor())
        assert (first.total, first.added, first.failed) == (12, 10, 2)
        assert all("meant to fail" in e for e in first.errors)
        again = run_sweep(exp, st, InlineExecutor())
        assert (again.reused, again.added, again.failed) == (10, 0, 2)
        more = run_sweep(exp, st, InlineExecutor(), GridOptions(reps=3))  # more reps: only the new ones run
        assert (more.total, more.reused, more.added) == (18, 10, 5)
        assert st.count("fake") == 15


class _InterruptAfterFirst(InlineExecutor):
    def map(self, run, chunks):
        for i, batch in enumerate(super().map(run, chunks)):
            if i == 1:
                raise KeyboardInterrupt
            yield batch


def test_ctrl_c_keeps_finished_runs(tmp_path):
    exp = _fake_experiment(n=20)
    with open_store(tmp_path / "s.sqlite") as st:
        report = run_sweep(exp, st, _InterruptAfterFirst())
        assert report.interrupted and not report.complete
        kept = st.count("fake")
        assert 0 < kept < 40 and kept == report.added
        rest = run_sweep(exp, st, InlineExecutor())
        assert rest.reused == kept and rest.complete


def _ledger(path):
    with open_store(path, readonly=True) as st:
        rows = list(st.rows())
    for r in rows:  # the code version belongs to the checkout, not to the executor
        r.pop("finished_at")
        r.pop("code_version")
        result = json.loads(r["result_json"])
        result.pop("version")
        r["result_json"] = result
    return rows


TINY = {"experiment": {"name": "tiny-dask", "reps": 2},
        "base": {"swarm": {"n_robots": 3}, "run": {"max_time": 20.0}},
        "axes": {"world": ["One50m", "Uniform50m"], "algorithm": ["rw", "n100q40"]}}


def test_dask_local_cluster_gives_the_local_ledger(tmp_path):
    exp = user_experiment(TINY)
    for name, ex in (("local", LocalExecutor(workers=2)), ("dask", DaskExecutor(workers=2))):
        with open_store(tmp_path / f"{name}.sqlite") as st:
            assert run_sweep(exp, st, ex).complete
    local, dask = _ledger(tmp_path / "local.sqlite"), _ledger(tmp_path / "dask.sqlite")
    assert len(local) == 8
    assert local == dask
