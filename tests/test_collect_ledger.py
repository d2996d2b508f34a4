"""Collected per-step data and custom metrics through sweeps, workers, the ledger, export and user experiments."""

from __future__ import annotations

import json
import math
import sqlite3

import numpy as np
import pandas as pd
import pytest

import swarmforage as sf
from swarmforage import ConfigError, SimConfig, simulate
from swarmforage.cli import main
from swarmforage.collect import Collect
from swarmforage.metrics import METRICS, compute_metrics, register_metric
from swarmforage.store import convert_ledger, open_store

from . import ledger_v1

BASE = SimConfig.from_profile("paper", swarm={"n_robots": 4}, run={"max_time": 40.0})
AXES = {"swarm.n_robots": [3, 5]}


def mean_distance(result):
    """A metric importable by reference (this test module)."""
    return float(np.mean(result.robot_distance))


@pytest.fixture()
def metrics_registered():
    saved = dict(METRICS)
    register_metric("mean_distance", mean_distance)
    # defined here, not importable by workers: it travels by value (cloudpickle)
    register_metric("searching_share", lambda r: float(r.state_time["searching"].sum() / (r.t_end * len(r.robot_picks))))
    yield
    METRICS.clear()
    METRICS.update(saved)


def test_sweep_collects_and_computes_metrics_in_spawned_workers(tmp_path, metrics_registered):
    store = tmp_path / "s.sqlite"
    runs, collected = sf.sweep(BASE, AXES, reps=2, workers=2, store=store, collect=Collect(every=80), progress=False)
    assert len(runs) == 4 and set(collected["run_key"]) == set(runs["run_key"])
    assert {"mean_distance", "searching_share"} <= set(runs.columns)
    for _, row in runs.iterrows():
        cfg = BASE.replace(swarm={"n_robots": int(row["swarm.n_robots"])})
        again = simulate(cfg, int(row["seed"]), collect=Collect(every=80))
        # the worker's metric values and per-step data are exactly those of the same run here
        assert row["mean_distance"] == mean_distance(again)
        assert row["searching_share"] == METRICS["searching_share"](again)
        mine = collected[collected.run_key == row["run_key"]].reset_index(drop=True)
        assert (mine["swarm.n_robots"] == row["swarm.n_robots"]).all() and (mine["rep"] == row["rep"]).all()
        assert mine[list(again.collected.columns)].equals(again.collected)
    # collection changed no stored result: the plain sweep (another namespace, same seeds rule) matches
    plain = sf.sweep(BASE, AXES, reps=2, workers=1, progress=False, metrics=[])
    assert list(plain["t_end"]) == list(runs["t_end"]) and list(plain["picked"]) == list(runs["picked"])
    assert "mean_distance" not in plain.columns
    # rereading the store: same frames, nothing recomputed
    with open_store(store, readonly=True) as s:
        assert s.collected().drop(columns=["experiment"]).equals(collected.drop(columns=["experiment"]))
        assert set(s.metrics()) == set(runs["run_key"])
        for whole in s.runs(s.experiments()[0], with_results=True):  # one run by key carries its metrics too
            assert s.run(whole.run_key) == whole and whole.metrics is not None
        frame = s.to_pandas()
    assert sorted(frame["mean_distance"]) == sorted(runs["mean_distance"])


def test_metrics_validate_names_and_values():
    with pytest.raises(ConfigError, match="metric"):
        register_metric("t_90", mean_distance)
    with pytest.raises(ConfigError, match="metric"):
        register_metric("2bad", mean_distance)
    with pytest.raises(ConfigError, match="registered"):
        sf.sweep(BASE, AXES, reps=1, metrics=["no_such_metric"], progress=False)
    r = simulate(BASE.replace(run={"max_time": 2.0}), 1)
    assert compute_metrics(r, [("a", lambda r: math.inf), ("b", lambda r: None), ("c", lambda r: 2)]) == \
        {"a": None, "b": None, "c": 2.0}
    with pytest.raises(ConfigError, match="metric d"):
        compute_metrics(r, [("d", lambda r: "x")])


def _drop_extra_tables(path):
    con = sqlite3.connect(path)
    con.execute("DROP TABLE collected")
    con.execute("DROP TABLE metrics")
    con.commit()
    con.close()


def test_older_schema_2_ledgers_gain_the_tables_on_write_and_version_1_reads_as_none(tmp_path):
    old = tmp_path / "old.sqlite"
    sf.sweep(BASE.replace(run={"max_time": 5.0}), AXES, reps=1, workers=1, store=old, progress=False)
    _drop_extra_tables(old)  # as a version-2 ledger written before these tables existed
    with open_store(old, readonly=True) as s:
        assert s.collected().empty and s.metrics() == {} and s.count() == 2
        assert all(r.metrics is None for r in s.runs("sweep"))
    runs, collected = sf.sweep(BASE.replace(run={"max_time": 5.0}), {"swarm.n_robots": [3, 5, 7]}, reps=1, workers=1,
                               store=old, collect=40, progress=False)
    # the two stored runs are kept as they were (no per-step data); only the new one was collected
    assert len(runs) == 3 and collected["swarm.n_robots"].unique().tolist() == [7]
    v1 = tmp_path / "v1.sqlite"
    with ledger_v1.open_store(v1) as s1, open_store(old, readonly=True) as s2:
        s1.add([ledger_v1.NewRun(**{k: row[k] for k in ledger_v1.NewRun.__dataclass_fields__}) for row in s2.rows()])
    with open_store(v1, readonly=True) as s:
        assert s.version == 1 and s.collected().empty and s.metrics() == {}
        assert len(s.to_pandas()) == 3
    # converting a ledger carries its per-step data and metrics
    new = tmp_path / "new.sqlite"
    assert convert_ledger(old, new) == 3
    with open_store(old, readonly=True) as a, open_store(new, readonly=True) as b:
        assert a.collected().equals(b.collected())


def test_cli_user_experiment_collects_metrics_tables_and_exports(tmp_path, capsys):
    (tmp_path / "my_metrics.py").write_text("def delivered_share(result):\n"
                                            "    return result.delivered / len(result.pick_times)\n")
    toml = tmp_path / "e.toml"
    toml.write_text('[experiment]\nname = "collect-test"\nreps = 2\nmetrics = ["my_metrics.py:delivered_share"]\n'
                    'metric = "delivered_share"\n'
                    '[base]\nswarm = { n_robots = 6 }\nrun = { max_time = 150.0 }\n'
                    '[axes]\n"swarm.n_robots" = [3, 6]\n')
    store = tmp_path / "s.sqlite"
    assert main(["experiment", str(toml), "--store", str(store), "--workers", "2", "--collect", "40"]) == 0
    capsys.readouterr()
    assert main(["table", str(toml), "--store", str(store), "--json"]) == 0
    table = json.loads(capsys.readouterr().out)
    rows = table["parts"]["per_point"]["rows"]
    with open_store(store, readonly=True) as s:
        df = s.to_pandas("collect-test")
    for row in rows:
        values = df[df["swarm.n_robots"] == row["swarm.n_robots"]]["delivered_share"]
        assert row["runs"] == 2 and row["mean"] == pytest.approx(values.mean(), rel=1e-12)
        assert (df["delivered_share"] == df["delivered"] / 200).all()
    assert main(["plot", str(toml), "--store", str(store), "--out", str(tmp_path / "f.png")]) == 0
    out = tmp_path / "c.csv"
    assert main(["export", "--store", str(store), "--what", "collected", "--format", "csv", "--out", str(out)]) == 0
    exported = pd.read_csv(out)
    assert set(exported["run_key"]) == set(df["run_key"]) and "picked" in set(exported["reporter"])
    last = exported.sort_values("step").groupby("run_key").last()
    picked_final = exported[exported.reporter == "picked"].sort_values("step").groupby("run_key")["value"].last()
    assert dict(picked_final) == dict(zip(df["run_key"], df["picked"].astype(float)))
    assert len(last) == 4
    assert main(["table", "foraging", "--store", str(store), "--metric", "x"]) == 2
    assert main(["experiment", str(toml), "--store", str(store), "--collect", "0"]) == 2


def test_cli_run_collect(tmp_path, capsys):
    out = tmp_path / "c.parquet"
    assert main(["run", "--robots", "3", "--max-time", "5", "--collect", "40", "--collect-out", str(out), "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    df = pd.read_parquet(out)
    assert sorted(df["step"].unique()) == list(range(0, 201, 40))
    assert df[df.reporter == "picked"]["value"].iloc[-1] == result["picked"]
    assert main(["run", "--robots", "3", "--max-time", "2", "--collect", "40"]) == 0
    assert "robots.searching" in capsys.readouterr().out
    assert main(["run", "--collect", "40", "--collect-out", str(tmp_path / "x.txt")]) == 2
    assert main(["run", "--collect-out", str(out)]) == 2


def test_reporters_registered_by_name_reach_spawned_workers(tmp_path):
    # a lambda registered here exists in no worker's registry: the spec carries it by value
    sf.register_reporter("test_mean_x", lambda sim: float(sim.positions[:, 0].mean()))
    cfg = BASE.replace(run={"max_time": 10.0})
    spec = Collect(every=40, reporters=("picked", "area", "test_mean_x"))
    here = simulate(cfg.replace(swarm={"n_robots": 3}), 0, collect=spec)  # also leaves live state in this process
    runs, collected = sf.sweep(cfg, {"swarm.n_robots": [3]}, reps=1, workers=2, collect=spec, progress=False,
                               metrics=[])
    assert set(collected.reporter.unique()) == {"picked", "area", "test_mean_x"}
    seed = int(runs["seed"].iloc[0])
    again = simulate(cfg.replace(swarm={"n_robots": 3}), seed, collect=spec).collected
    assert collected[list(again.columns)].reset_index(drop=True).equals(again)
    assert here.collected is not None
