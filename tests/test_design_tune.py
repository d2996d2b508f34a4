"""``swarmforage.tune`` on real simulations (tiny ones): the ledger, resume, censoring, a user controller, the CLI."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import pytest

import swarmforage as sf
from swarmforage.cli import main
from swarmforage.config import ConfigError
from swarmforage.design.figures import plot_alive, plot_elites, plot_progress, save_figure
from swarmforage.design.spec import tune_spec
from swarmforage.executors import InlineExecutor
from swarmforage.store import open_store

ROOT = Path(__file__).resolve().parents[1]
LEVY = ROOT / "examples" / "controllers" / "levy.py"
# six targets 4-5 m from the nest in a 16 m arena: four robots deliver 90 % in about a minute
SMALL = sf.SimConfig().replace(
    world={"name": "custom", "arena_side": 16.0,
           "targets": [[3, 3], [-3, 3], [3, -3], [-3, -3], [4, 0], [0, 4]]},
    swarm={"n_robots": 4}, run={"max_time": 300.0})
SPACE = {"controller.a_m": [1, 4, 8], "controller.r_m": sf.Integer(1, 10)}
INSTANCES = {"swarm.n_robots": [3, 4]}


@pytest.fixture(autouse=True)
def _quiet():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        yield


class Interrupting(InlineExecutor):
    """Ctrl-C after ``after`` chunks: the sweep stores what finished and the tune stops."""

    def __init__(self, after: int):
        self.after = after

    def map(self, run, chunks):
        for items in chunks:
            if self.after == 0:
                raise KeyboardInterrupt
            self.after -= 1
            yield from super().map(run, [items])


def small_tune(store, executor=None, **kw):
    args = dict(budget=60, seed=5, validate=2, executor=executor or InlineExecutor(), progress=False)
    args.update(kw)
    return sf.tune(SMALL, SPACE, INSTANCES, store=store, **args)


def test_tune_spends_at_most_its_budget_through_the_ledger(tmp_path):
    store = tmp_path / "runs.sqlite"
    result = small_tune(store)
    assert result.runs <= 60 and result.trace.runs.max() <= 60
    assert set(result.best) == set(SPACE) and result.best in result.elites
    assert result.best_config.controller.a_m == result.best["controller.a_m"]
    # every search run and every validation run is in the ledger, and nothing else
    with open_store(store) as ledger:
        assert ledger.count("design") == result.runs
        assert ledger.count("design-validation") == result.validation_runs
    # validation: 2 fresh reps × 2 instances for each elite, and its reference runs
    v = result.validation
    assert set(v.instance) == {"swarm.n_robots=3", "swarm.n_robots=4", "all"}
    assert (v[v.instance != "all"].reps == 2).all()
    assert result.validation_runs == 2 * 2 * (len(result.elites) + 1)
    best = v[(v.candidate == 0) & (v.instance == "all")].iloc[0]
    assert best.ci_low <= best.score <= best.ci_high and result.score == best.score


def test_an_interrupted_tune_resumed_equals_an_uninterrupted_one(tmp_path):
    whole = small_tune(tmp_path / "whole.sqlite")
    store = tmp_path / "resumed.sqlite"
    with pytest.raises(KeyboardInterrupt):
        small_tune(store, executor=Interrupting(after=7))
    with open_store(store) as ledger:
        stored = ledger.count()
    assert 0 < stored < whole.runs
    resumed = small_tune(store)
    assert resumed.best == whole.best and resumed.elites == whole.elites and resumed.runs == whole.runs
    assert resumed.history.equals(whole.history)
    assert resumed.trace.equals(whole.trace) and resumed.validation.equals(whole.validation)


def test_same_seed_same_tune_and_a_resumed_ledger_reruns_nothing(tmp_path):
    store = tmp_path / "runs.sqlite"
    first = small_tune(store)
    calls = []

    class Counting(InlineExecutor):
        def map(self, run, chunks):
            chunks = list(chunks)
            calls.extend(item for c in chunks for item in c)
            return super().map(run, chunks)

    again = small_tune(store, executor=Counting())
    assert calls == [] and again.history.equals(first.history) and again.best == first.best


def test_censored_runs_enter_the_race_at_their_time_limit(tmp_path):
    # 4 robots, a 60 s limit: some runs deliver 90 % in time and some do not
    result = sf.tune(SMALL.replace(run={"max_time": 60.0}), SPACE, INSTANCES, budget=40, seed=1, validate=0,
                     store=tmp_path / "runs.sqlite", executor=InlineExecutor(), progress=False)
    h = result.history
    assert h.censored.any() and (h.loc[h.censored, "value"] == 60.0).all()
    assert (h.loc[~h.censored, "value"] < 60.0).all()
    assert ((h.score - h.value / h.reference_value).abs() < 1e-12).all()


def test_tuning_the_levy_walks_mu_over_two_worlds(tmp_path):
    from swarmforage.controllers import load_controller

    load_controller(f"{LEVY}:LEVY")
    # 6 robots, the run ends at 5 % of the 200 targets (10 picks): seconds per run, some censored
    base = sf.SimConfig().replace(controller={"kind": "levy"}, swarm={"n_robots": 6},
                                  run={"max_time": 400.0, "stop_fraction": 0.05})
    result = sf.tune(base, {"controller.mu": sf.Real(1.1, 3.0)}, {"world": ["One50m", "Uniform50m"]},
                     budget=50, seed=0, validate=2, store=tmp_path / "levy.sqlite", executor=InlineExecutor(),
                     initial=[{"controller.mu": 2.0}], compare={"defaults": {"controller.mu": 2.0}}, progress=False)
    assert 1.1 <= result.best["controller.mu"] <= 3.0 and result.runs <= 50
    assert result.best_config.controller.kind == "levy"
    assert "defaults" in set(result.validation.name)
    with open_store(tmp_path / "levy.sqlite") as ledger:
        runs = ledger.runs("design")
    # candidate runs are Lévy walks with their mu; the reference runs are Random Walk's
    assert {"controller.mu"} == {k for r in runs if "candidate" in r.labels for k in r.labels["candidate"]}
    assert all(r.labels["reference"] == {"controller.kind": "rw"} for r in runs if "candidate" not in r.labels)


def test_bad_input_names_the_field(tmp_path):
    with pytest.raises(ConfigError, match="space.controller.a_m"):
        sf.tune(SMALL, {"controller.a_m": [0, 1]}, INSTANCES, budget=10, progress=False)
    with pytest.raises(ConfigError, match="method"):
        sf.tune(SMALL, SPACE, INSTANCES, budget=10, method="grid", progress=False)
    with pytest.raises(ConfigError, match="candidate.controller.zz"):
        sf.tune(SMALL, SPACE, INSTANCES, budget=10, initial=[{"controller.zz": 1}], progress=False)
    with pytest.raises(ConfigError, match="space.controller.a_d"):
        tune_spec({"space": {"controller.a_d": {"real": [1]}}, "instances": {"world": ["One50m"]}})
    with pytest.raises(ConfigError, match="tune.budgt"):
        tune_spec({"tune": {"budgt": 3}, "space": {"controller.a_m": [1]}, "instances": {"world": ["One50m"]}})


SPEC = """
[tune]
budget = 40
seed = 2
validate = 1
race = { first_test = 3 }

[base]
world = { name = "custom", arena_side = 16.0, targets = [[3, 3], [-3, 3], [3, -3], [-3, -3], [4, 0], [0, 4]] }
swarm = { n_robots = 4 }
run = { max_time = 300.0 }

[space]
"controller.a_m" = [1, 4, 8]
"controller.r_m" = { integer = [1, 10] }

[instances]
"swarm.n_robots" = [3, 4]
"""


def test_the_tune_command_prints_json_and_writes_figures(tmp_path, capsys):
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC)
    code = main(["tune", str(spec), "--store", str(tmp_path / "t.sqlite"), "--workers", "1", "--budget", "30",
                 "--figures", str(tmp_path / "figs"), "--json"])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) >= {"best", "runs", "score", "elites"} and out["runs"] <= 30
    assert set(out["best"]) == {"controller.a_m", "controller.r_m"} and out["best"] == out["elites"][0]
    for name in ("tune-alive.png", "tune-elites.png"):
        assert (tmp_path / "figs" / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_tune_command_refuses_bad_input_with_exit_code_2(tmp_path, capsys):
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC.replace('"controller.a_m" = [1, 4, 8]', '"controller.a_m" = [1, 4, -8]'))
    assert main(["tune", str(spec), "--json"]) == 2
    err = capsys.readouterr().err
    assert "space.controller.a_m = -8" in err and "Traceback" not in err and err.count("\n") == 1


def test_figures_draw_traces_and_validation(tmp_path):
    result = small_tune(tmp_path / "runs.sqlite")
    p1 = save_figure(plot_alive(result.trace), tmp_path / "alive.png")
    save_figure(plot_progress({"race": result.trace, "again": result.trace}), tmp_path / "progress.png")
    p2 = save_figure(plot_elites(result.validation), tmp_path / "elites.png")
    assert p1.stat().st_size > 5000 and p2.stat().st_size > 5000
