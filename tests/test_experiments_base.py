"""Experiments as data: seeds and keys, grids, options, the registry, algorithm labels, user TOML."""

from __future__ import annotations

import hashlib
import json
import re
from pathlib import Path

import pytest

from swarmforage.config import ConfigError, SimConfig
from swarmforage.experiments import registry
from swarmforage.experiments.algorithms import algorithm_overrides, display_name
from swarmforage.experiments.claims import claims_of
from swarmforage.experiments.base import (Experiment, GridOptions, GridPoint, canonical_json, config_key, run_key,
                                          run_seed)
from swarmforage.experiments.user import load_user_experiment, resolve_experiment, user_experiment

SPEC = Path(__file__).resolve().parents[2] / "shared" / "SPEC.md"
#: SPEC §8 rows that are modelling commands (tables and fits), not sweeps of runs.
NOT_SWEEPS = {"vision-mc", "vision-fit", "comm-fit"}


def test_seed_is_sha256_of_experiment_config_and_rep():
    # golden value: the first 8 bytes of sha256("foraging/abc/3"), big-endian, top bit cleared
    digest = hashlib.sha256(b"foraging/abc/3").digest()
    assert run_seed("foraging", "abc", 3) == int.from_bytes(digest[:8], "big") & (2**63 - 1)
    assert run_seed("foraging", "abc", 3) < 2**63
    assert len({run_seed(e, "abc", r) for e in ("foraging", "queue") for r in range(50)}) == 100


def test_run_key_covers_config_and_seed():
    cj = SimConfig().to_json()
    assert config_key(cj) == SimConfig().key()
    assert run_key(cj, 5) == hashlib.sha256(('{"config":' + cj + ',"seed":5}').encode()).hexdigest()
    assert run_key(cj, 5) == hashlib.sha256(canonical_json({"config": json.loads(cj), "seed": 5}).encode()).hexdigest()
    assert run_key(cj, 5) != run_key(cj, 6)
    assert run_key(cj, 5) != run_key(SimConfig().replace(comm={"queue": 8}).to_json(), 5)


def test_specs_do_not_depend_on_order_or_count():
    e = registry.get("foraging")
    two = e.specs(GridOptions(reps=2, worlds=("One50m", "Two50m"), algorithms=("rw", "n0q1")))
    swapped = e.specs(GridOptions(reps=3, worlds=("Two50m", "One50m"), algorithms=("n0q1", "rw")))
    by_key = {s.run_key: s for s in swapped}
    assert len(two) == 8 and len(swapped) == 12
    for s in two:  # same run -> same seed and key, whatever the other options
        assert by_key[s.run_key].seed == s.seed
        assert s.seed == run_seed("foraging", s.config_key, s.rep)
        assert SimConfig.from_dict(json.loads(s.config_json)).key() == s.config_key


def test_spec_config_is_the_full_resolved_config():
    e = registry.get("queue")
    (spec,) = e.specs(GridOptions(reps=1, worlds=("One100m",), algorithms=("n100q8",), max_time=500.0))
    cfg = SimConfig.from_dict(json.loads(spec.config_json))
    assert cfg.world.name == "One100m" and cfg.world.arena_side == 100.0
    assert (cfg.controller.kind, cfg.controller.gains, cfg.comm.noise, cfg.comm.queue) == ("repatt", "A4m100d-R1m10d", 1.0, 8)
    assert cfg.run.max_time == 500.0
    assert cfg.to_json() == spec.config_json
    assert json.loads(spec.labels_json) == {"algorithm": "n100q8", "world": "One100m"}


def test_algorithm_labels():
    assert algorithm_overrides("rw")["controller"]["kind"] == "rw"
    assert algorithm_overrides("alns")["controller"]["kind"] == "alns"
    n0 = algorithm_overrides("n0q1")
    assert n0["comm"] == {"noise": 0.0, "queue": 1} and n0["controller"]["a_d"] == 100.0
    assert algorithm_overrides("n100q40")["comm"] == {"noise": 1.0, "queue": 40}
    assert [display_name(a) for a in ("rw", "n0q1", "n100q40", "alns")] == ["RW", "N0-Q1", "N100-Q40", "ALNS"]
    with pytest.raises(ConfigError, match="algorithm"):
        algorithm_overrides("fastest")


def test_options_are_checked():
    e = registry.get("foraging")
    with pytest.raises(ConfigError, match="--worlds"):
        e.resolve(GridOptions(worlds=("Mars50m",)))
    with pytest.raises(ConfigError, match="--algorithms"):
        e.resolve(GridOptions(algorithms=("n100q8",)))
    with pytest.raises(ConfigError, match="--reps"):
        GridOptions(reps=0)
    with pytest.raises(ConfigError, match="--max-time"):
        GridOptions(max_time=-1.0)
    with pytest.raises(ConfigError, match="does not apply"):
        registry.get("vision-1d").resolve(GridOptions(worlds=("One50m",)))
    quick = e.resolve(GridOptions(quick=True))
    assert quick.reps == e.quick.reps and quick.max_time == e.quick.max_time
    assert e.resolve(GridOptions(quick=True, reps=7, max_time=99.0)).reps == 7


def test_duplicate_grid_points_are_an_error():
    cfg = SimConfig().to_dict()
    e = Experiment(name="dup", title="", grid=lambda r: [GridPoint({"a": 1}, cfg), GridPoint({"a": 2}, cfg)],
                   table=lambda runs: None)
    with pytest.raises(ConfigError, match="same configuration"):
        e.specs()


def _spec_experiment_ids() -> set[str]:
    text = SPEC.read_text()
    section = text[text.index("## 8."):text.index("## 9.")]
    return set(re.findall(r"^\| ([a-z0-9-]+) \|", section, flags=re.M)) - {"id"}


def test_registry_is_complete():
    expected = {"gains", "queue", "foraging", "robustness", "scalability", "vision-foraging", "vision-1d"}
    assert set(registry.names()) == expected
    if SPEC.exists():
        assert _spec_experiment_ids() == expected | NOT_SWEEPS
    for name in registry.names():
        e = registry.get(name)
        assert e.name == name
        assert e.default_reps == 30
        assert callable(e.grid) and callable(e.table) and callable(e.plot) and callable(e.run)
        assert e.figure and claims_of(e.name)
        assert e.specs(GridOptions(quick=True, reps=1))
    assert registry.get("robustness").namespace == "foraging"
    with pytest.raises(ConfigError, match="must be one of"):
        registry.get("nope")


def test_full_grid_sizes_follow_spec_section_8():
    def size(name, **options):
        return len(registry.get(name).points(GridOptions(**options)))

    # gains and vision-foraging are checked on one world and one algorithm (the product is the same)
    assert size("gains", worlds=("One50m",), algorithms=("n0q1",)) == 900
    assert len(registry.get("gains").default_worlds) == 10 and registry.get("gains").default_algorithms == ("n0q1", "n100q40")
    assert size("queue") == 8 * 10
    assert size("foraging") == 4 * 10
    assert size("scalability") == 9 * 3 * 10
    assert size("vision-foraging", worlds=("One50m",), algorithms=("rw",)) == 14 * 14 * 3
    assert len(registry.get("vision-foraging").default_worlds) == 4
    assert size("vision-1d") == 14 * 14 * 3


USER_TOML = """
[experiment]
name = "mine"
reps = 4
normalise = { algorithm = "rw" }

[base]
swarm = { n_robots = 9 }

[axes]
world = ["One50m", "Two100m"]
algorithm = ["rw", "n100q40"]
"swarm.capacity" = [3, 5]
"""


def test_user_experiment_from_toml(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text(USER_TOML)
    e = load_user_experiment(path)
    specs = e.specs()
    assert e.name == "mine" and len(specs) == 2 * 2 * 2 * 4
    cfgs = [SimConfig.from_dict(json.loads(s.config_json)) for s in specs]
    assert {c.swarm.n_robots for c in cfgs} == {9}
    assert {(c.world.name, c.world.arena_side) for c in cfgs} == {("One50m", 50.0), ("Two100m", 100.0)}
    assert {c.swarm.capacity for c in cfgs} == {3, 5}
    assert len(e.specs(GridOptions(worlds=("Two100m",), reps=1))) == 4
    assert resolve_experiment(str(path)).name == "mine"


@pytest.mark.parametrize("change, match", [
    ({"experiment": {"name": "foraging"}}, "study experiment"),
    ({"experiment": {"name": "x", "colour": 1}}, "unknown key"),
    ({"axes": {"swarm.n_robotz": [1]}}, "unknown field|does not have"),
    ({"axes": {"world": ["Mars"]}}, "axes.world"),
    ({"axes": {"world": []}}, "non-empty"),
    ({"base": {"swarm": {"n_robots": 0}}}, "swarm.n_robots"),
    ({"experiment": {"name": "x", "normalise": {"algorithm": "alns"}}}, "normalise"),
])
def test_user_experiment_errors(change, match):
    data = {"experiment": {"name": "x"}, "axes": {"algorithm": ["rw", "n0q1"]}}
    data.update(change)
    with pytest.raises(ConfigError, match=match):
        user_experiment(data).specs()


def test_profile_is_a_grid_option_paper_by_default():
    e = registry.get("foraging")
    paper = e.specs(GridOptions(reps=1, worlds=("One50m",)))
    assert [s.run_key for s in paper] == [s.run_key for s in e.specs(GridOptions(reps=1, worlds=("One50m",),
                                                                                 profile="paper"))]
    original = e.specs(GridOptions(reps=1, worlds=("One50m",), profile="original"))
    assert not {s.config_key for s in paper} & {s.config_key for s in original}
    assert {json.loads(s.config_json)["profile"] for s in original} == {"original"}
    assert {json.loads(s.config_json)["comm"]["alpha"] for s in original} == {0.1039}
    v1d = registry.get("vision-1d").points(GridOptions(quick=True, profile="original"))
    assert {p.config["rule"] for p in v1d} == {"original"}
    with pytest.raises(ConfigError, match="--profile"):
        GridOptions(profile="theirs")
