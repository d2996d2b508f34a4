"""Neuroevolution (design/evolve.py): the strategies, determinism, resuming, the replayed network, the CLI.

The evolution tests run tiny evolutions (a few vectors, short runs: ``run.stop_fraction`` 0.1
so that runs end in tens of seconds of simulated time) in-process (``InlineExecutor``).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from swarmforage import ConfigError, SimConfig, simulate
from swarmforage.cli import main
from swarmforage.design.evolve import CMA, OpenAIES, evolve, load_evolve_spec, network_candidate
from swarmforage.executors import InlineExecutor
from swarmforage.controllers.mlp_config import flatten, hand_weights, n_weights
from swarmforage.store import open_store

BASE = SimConfig.from_dict({"controller": {"kind": "mlp"}, "swarm": {"n_robots": 12},
                            "run": {"max_time": 400.0, "stop_fraction": 0.1}})
INSTANCES = {"world": ["One50m", "Uniform50m"]}
EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "evolve"


def tiny(store, generations=2, seed=3, method="cma", validate=2):
    return evolve(BASE, INSTANCES, generations=generations, popsize=4, sigma0=0.5, seed=seed, store=store,
                  executor=InlineExecutor(), validate=validate, reps=1, method=method, progress=False)


@pytest.mark.parametrize("strategy", [CMA, OpenAIES])
def test_each_strategy_minimises_a_noisy_quadratic(strategy):
    """f(x) = |x − 1|² + noise, 10 dimensions from 0 (f ≈ 10): 40 generations of 10 bring the mean below 2.

    The noise (sd 0.1) is far below the distance to be covered, so failing means the strategy
    does not descend; the bound 2 leaves room for either method's ~σ-sized final spread.
    """
    es = strategy(np.zeros(10), 0.5, 10, seed=1)
    g = np.random.default_rng(0)
    for _ in range(40):
        xs = es.ask()
        es.tell(xs, [float(np.sum((x - 1.0) ** 2) + g.normal(0, 0.1)) for x in xs])
    assert np.sum((es.mean - 1.0) ** 2) < 2.0


def test_same_seed_same_evolution_and_other_seed_another(tmp_path):
    a = tiny(tmp_path / "a.sqlite")
    b = tiny(tmp_path / "b.sqlite")
    pd.testing.assert_frame_equal(a.generations, b.generations)
    pd.testing.assert_frame_equal(a.history, b.history)
    assert a.best == b.best and a.best_config.key() == b.best_config.key()
    assert a.score == b.score
    c = tiny(tmp_path / "c.sqlite", seed=4)
    assert c.best != a.best


def test_an_interrupted_evolution_resumed_equals_an_uninterrupted_one(tmp_path):
    """Stopped after one generation (what Ctrl-C leaves: the finished runs in the ledger), then run
    again to two with the same store: no stored run is made again, and the result is the one of
    an uninterrupted evolution with another store."""
    store = tmp_path / "resumed.sqlite"
    tiny(store, generations=1, validate=0)
    with open_store(store) as led:
        first = {r.run_key for r in led.runs("evolve")}
    resumed = tiny(store, generations=2)
    with open_store(store) as led:
        after = {r.run_key for r in led.runs("evolve")}
    whole = tiny(tmp_path / "whole.sqlite", generations=2)
    assert first < after
    pd.testing.assert_frame_equal(resumed.generations, whole.generations)
    assert resumed.best == whole.best and resumed.score == whole.score
    # the same again reads everything back: same result, nothing added
    again = tiny(store, generations=2)
    with open_store(store) as led:
        assert {r.run_key for r in led.runs("evolve")} == after
    assert again.best == whole.best


def test_runs_are_counted_and_the_fitness_is_the_mean_score(tmp_path):
    r = tiny(tmp_path / "s.sqlite", generations=2, validate=3)
    # per generation: 4 vectors + the reference, on 2 instances × 1 rep; validation: (1 + 1) × 2 × 3
    assert list(r.generations["runs"]) == [10, 20]
    assert r.runs == 20 + 12
    assert len(r.history) == 8 and r.history["fitness"].notna().all()
    assert (r.generations["best"] <= r.generations["median"]).all()
    assert r.generations["best_so_far"].is_monotonic_decreasing
    v = r.validation_runs
    assert len(v) == 6 and np.allclose(v["score"], v["value"] / v["reference_value"])
    assert r.validation["instance"].tolist() == ["world=One50m", "world=Uniform50m", "all"]
    assert r.score == pytest.approx(v["score"].mean())


def test_the_saved_network_replays_its_stored_t90(tmp_path, capsys):
    r = tiny(tmp_path / "r.sqlite", generations=1)
    paths = r.save(tmp_path / "out")
    assert paths["fitness.png"].read_bytes()[:4] == b"\x89PNG"
    best = SimConfig.from_toml(paths["best.toml"])
    assert best == r.best_config and best.controller.kind == "mlp"
    assert flatten(best.controller.weights) != flatten(hand_weights(4))  # evolved away from the start
    for _, row in r.validation_runs.iterrows():
        world = r.instances[int(row["instance"])]["world"]
        assert main(["run", "--config", str(paths["best.toml"]), "--world", world, "--seed", str(int(row["seed"])),
                     "--json"]) == 0
        out = json.loads(capsys.readouterr().out)
        # the time of the stopping pick (the JSON field keeps its name t_90); a censored run is
        # stored at its time limit t_end (the objective's rule)
        assert out["censored"] == bool(row["censored"])
        assert (out["t_end"] if out["censored"] else out["t_90"]) == row["value"]
    assert not r.validation_runs["censored"].all()  # at least one replayed t_90 is a real one
    assert r.replay_command().startswith("swarmforage run --config best.toml --world One50m --seed ")


def test_the_network_candidate_is_the_config_layout():
    x = np.arange(n_weights(4), dtype=float)
    cand = network_candidate(x, 4)
    cfg = BASE.replace(controller={"weights": cand["controller.weights"]})
    assert flatten(cfg.controller.weights) == list(x)
    assert simulate(cfg, 1).t_end > 0  # a valid network runs


def test_bad_arguments_are_one_line_errors(tmp_path):
    with pytest.raises(ConfigError, match="method = 'ga'"):
        evolve(BASE, INSTANCES, method="ga", progress=False)
    with pytest.raises(ConfigError, match="generations = 0"):
        evolve(BASE, INSTANCES, generations=0, progress=False)
    with pytest.raises(ConfigError, match="popsize = 3: must be an even number"):
        evolve(BASE, INSTANCES, popsize=3, method="openai-es", progress=False)
    with pytest.raises(ConfigError, match="sigma0"):
        evolve(BASE, INSTANCES, sigma0=-1.0, progress=False)


def test_spec_file_and_cli(tmp_path, capsys):
    spec = tmp_path / "spec.toml"
    spec.write_text('[evolve]\ngenerations = 1\npopsize = 4\nreps = 1\nvalidate = 1\nseed = 2\n'
                    '[instances]\nworld = ["One50m"]\n'
                    '[base]\nswarm = { n_robots = 12 }\nrun = { max_time = 400.0, stop_fraction = 0.1 }\n')
    loaded = load_evolve_spec(spec)
    assert loaded["base"].controller.kind == "repatt" and loaded["generations"] == 1
    code = main(["evolve", str(spec), "--store", str(tmp_path / "l.sqlite"), "--workers", "1", "--json",
                 "--out", str(tmp_path / "o")])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert out["runs"] == 5 + 2 and out["generations"] == 1 and (tmp_path / "o" / "best.toml").exists()
    assert out["replay"].startswith(f"swarmforage run --config {tmp_path / 'o' / 'best.toml'} --world One50m")
    bad = tmp_path / "bad.toml"
    bad.write_text('[evolve]\ngenerashuns = 1\n[instances]\nworld = ["One50m"]\n')
    assert main(["evolve", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "evolve.generashuns" in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_the_examples_load():
    spec = load_evolve_spec(EXAMPLES / "spec.toml")
    assert spec["base"].controller.kind == "mlp" and spec["instances"] == {"world": ["One50m", "Uniform50m"]}
    best = SimConfig.from_toml(EXAMPLES / "best.toml")
    assert best.controller.kind == "mlp" and best.comm.queue == 40
    assert flatten(best.controller.weights) != flatten(hand_weights(4))


def test_the_10hz_example_replays_its_first_validation_run():
    # examples/evolve/best_10hz.toml, evolved at decide_every = 4 (docs/design_evolve.md): its
    # header names the first validation run; the ledger had t_90 = 544.9 s for it.
    spec = load_evolve_spec(EXAMPLES / "spec_10hz.toml")  # the spec that evolved it (reproduced to the byte)
    assert spec["base"].controller.decide_every == 4 and spec["base"].run.max_time == 3000.0
    best = SimConfig.from_toml(EXAMPLES / "best_10hz.toml")
    assert best.controller.kind == "mlp" and best.controller.decide_every == 4 and best.comm.queue == 40
    header = (EXAMPLES / "best_10hz.toml").read_text().splitlines()[2]
    seed = int(header.split("--seed ")[1].split()[0])
    from swarmforage import simulate
    assert simulate(best, seed).t_90 == 544.9
