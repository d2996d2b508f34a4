"""The tuning objective: spaces checked against the base, common random numbers, the ledger, censoring."""

from __future__ import annotations

import math

import pytest

import swarmforage as sf
from swarmforage.config import ConfigError
from swarmforage.design import Categorical, Integer, Objective, Real, check_space
from swarmforage.design.objective import EVALUATION_COLUMNS, instance_list
from swarmforage.executors import InlineExecutor
from swarmforage.store import open_store

# six targets 4-5 m from the nest in a 16 m arena: four robots deliver 90 % in about a minute
SMALL = sf.SimConfig().replace(
    world={"name": "custom", "arena_side": 16.0,
           "targets": [[3, 3], [-3, 3], [3, -3], [-3, -3], [4, 0], [0, 4]]},
    swarm={"n_robots": 4}, run={"max_time": 300.0})
INSTANCES = {"swarm.n_robots": [3, 4]}
CANDIDATES = [{"controller.a_m": 1}, {"controller.a_m": 8}]


def test_check_space_accepts_fields_and_ranges():
    dims = check_space(sf.SimConfig(), {"controller.a_m": [1, 2, 4], "comm.queue": Integer(1, 40),
                                        "controller.a_d": Real(1, 1000, log=True), "world": ["One50m", "Two100m"]})
    assert isinstance(dims["controller.a_m"], Categorical) and dims["controller.a_m"].values == (1, 2, 4)


@pytest.mark.parametrize("space, field, text", [
    ({"controller.zz": [1]}, "space.controller.zz", "no field zz"),
    ({"controller.a_m": [2, 0]}, "space.controller.a_m", "must be in [1"),
    ({"nothing.a_m": [1]}, "space.nothing.a_m", "section.field"),
    ({"comm.queue": Real(0.0, 3.0)}, "space.comm.queue", "integer >= 1"),
    ({"comm.noise_form": Real(0.0, 3.0)}, "space.comm.noise_form", "must be one of paper"),
    ({"world": ["Nowhere"]}, "space.world", "Nowhere"),
    ({"controller.a_m": []}, "space.controller.a_m", "at least one value"),
])
def test_check_space_names_the_field_the_value_and_what_is_allowed(space, field, text):
    with pytest.raises(ConfigError) as info:
        check_space(SMALL, space)
    assert info.value.field_name == field and text in str(info.value)


def test_dimensions_map_to_the_unit_interval_and_back():
    r = Real(1.0, 1000.0, log=True)
    assert r.from_unit(r.to_unit(10.0)) == pytest.approx(10.0)
    assert r.from_unit(0.5) == pytest.approx(math.sqrt(1000.0))  # the geometric midpoint on a log scale
    i = Integer(1, 10)
    assert {i.from_unit(u / 100) for u in range(101)} == set(range(1, 11))
    assert all(i.from_unit(i.to_unit(k)) == k for k in range(1, 11))
    with pytest.raises(ConfigError, match="Real.lo"):
        Real(0.0, 1.0, log=True)


def test_instances_are_the_product_of_their_axes():
    assert instance_list({"world": ["A", "B"], "swarm.n_robots": [3, 4]}) == [
        {"world": "A", "swarm.n_robots": 3}, {"world": "A", "swarm.n_robots": 4},
        {"world": "B", "swarm.n_robots": 3}, {"world": "B", "swarm.n_robots": 4}]
    with pytest.raises(ConfigError, match="instances.swarm.n_robots"):
        Objective(SMALL, {"swarm.n_robots": [0]}, executor=InlineExecutor())


def test_common_random_numbers_scores_and_reproducible_runs(tmp_path):
    with Objective(SMALL, INSTANCES, store=tmp_path / "runs.sqlite", executor=InlineExecutor()) as obj:
        df = obj.evaluate(CANDIDATES, [0, 1], [0, 1])
    assert list(df.columns) == list(EVALUATION_COLUMNS) and len(df) == 8
    # the same (instance, rep) has the same seed for every candidate (and the reference)
    seeds = df.pivot_table(index=["instance", "rep"], columns="candidate", values="seed")
    assert (seeds[0] == seeds[1]).all() and seeds[0].nunique() == 4
    assert (df.score == df.value / df.reference_value).all()
    assert not df.censored.any() and df.value.between(1, 300).all()
    # every value is the plain simulation of its stored configuration and seed
    row = df.iloc[5]
    config = obj.config(CANDIDATES[int(row.candidate)], int(row.instance))
    assert sf.simulate(config, int(row.seed)).t_90 == row.value
    ref = sf.simulate(obj.config(None, int(row.instance)), int(row.seed))
    assert ref.t_90 == row.reference_value and config.replace(controller={"kind": "rw"}).key() != config.key()


def test_stored_runs_are_read_back_not_rerun(tmp_path):
    store = tmp_path / "runs.sqlite"
    with Objective(SMALL, INSTANCES, store=store, executor=InlineExecutor()) as obj:
        first = obj.evaluate(CANDIDATES[:1], [0], [0, 1])
        assert len(obj.requested) == 4  # two candidate runs and their two reference runs
    with open_store(store) as ledger:
        stored = ledger.count()
    calls = []

    class Counting(InlineExecutor):
        def map(self, run, chunks):
            chunks = list(chunks)
            calls.extend(item.run_key for c in chunks for item in c)
            return super().map(run, chunks)

    with Objective(SMALL, INSTANCES, store=store, executor=Counting()) as obj:
        again = obj.evaluate(CANDIDATES, [0], [0, 1])
    assert again[again.candidate == 0].reset_index(drop=True).equals(first)
    assert len(calls) == 2  # only the second candidate's runs were computed
    with open_store(store) as ledger:
        assert ledger.count() == stored + 2


def test_censored_runs_enter_at_their_time_limit(tmp_path):
    short = SMALL.replace(run={"max_time": 10.0})  # nobody delivers 90 % of the targets in 10 s
    with Objective(short, INSTANCES, store=tmp_path / "runs.sqlite", executor=InlineExecutor()) as obj:
        df = obj.evaluate(CANDIDATES[:1], [0], [0])
    assert df.censored.all() and df.reference_censored.all()
    assert (df.value == 10.0).all() and (df.reference_value == 10.0).all() and (df.score == 1.0).all()


def test_raw_values_without_reference_and_fresh_seeds(tmp_path):
    with Objective(SMALL, INSTANCES, reference=None, store=tmp_path / "r.sqlite", executor=InlineExecutor()) as obj:
        df = obj.evaluate(CANDIDATES[:1], [0], [0])
        assert (df.score == df.value).all() and df.reference_run_key.isna().all() and len(obj.requested) == 1
        fresh = obj.fresh("design-validation")
        assert fresh.seed(0, 0) != obj.seed(0, 0) and fresh.seed(0, 0) == fresh.seed(0, 0)
        assert fresh.evaluate(CANDIDATES[:1], [0], [0]).seed.iloc[0] == fresh.seed(0, 0)


def _mean_distance(result) -> float:
    return float(sum(result.robot_distance) / len(result.robot_distance))


def test_a_registered_metric_is_the_value(tmp_path):
    sf.register_metric("tune_test_distance", _mean_distance)
    with Objective(SMALL, INSTANCES, metric="tune_test_distance", reference=None, store=tmp_path / "m.sqlite",
                   executor=InlineExecutor()) as obj:
        df = obj.evaluate(CANDIDATES[:1], [0], [0, 1])
        assert obj.namespace == "design-tune_test_distance"
    row = df.iloc[1]
    result = sf.simulate(obj.config(CANDIDATES[0], 0), int(row.seed))
    assert row.value == pytest.approx(_mean_distance(result)) and (df.score == df.value).all()
    with pytest.raises(ConfigError, match="metric"):
        Objective(SMALL, INSTANCES, metric="no_such_metric", executor=InlineExecutor())
