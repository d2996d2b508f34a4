"""Stable keys: adding a defaulted field to any section, or registering a controller, moves no key;
and the fixes of issue 11 item 9 (vision rate vs dt, stop_fraction metric, replace errors)."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest

from swarmforage import config as cfgmod
from swarmforage.config import ConfigError, SimConfig, added_field
from swarmforage.core.registry import CONTROLLERS
from swarmforage.experiments.base import config_key, run_seed

# Keys of today's configurations, computed on 342f55a (before the redesign) with
# SimConfig.from_profile(profile, **sections).key() — they must never move.
GOLDEN = Path(__file__).with_name("golden").joinpath("runs.jsonl")


def configs():
    out = [SimConfig(), SimConfig.from_profile("original"), SimConfig().replace(controller={"kind": "rw"}),
           SimConfig().replace(controller={"kind": "alns", "plan_iterations": 300})]
    for line in GOLDEN.read_text().splitlines():
        out.append(SimConfig.from_dict(json.loads(line)["result"]["config"]))
    return out


def test_golden_configs_serialise_byte_identically():
    for line in GOLDEN.read_text().splitlines():
        d = json.loads(line)["result"]["config"]
        assert SimConfig.from_dict(d).to_dict() == d


def test_fingerprint_key_of_the_default_config():
    # SimConfig().key() on 342f55a
    assert SimConfig().key() == "450fd0e0649deb68e387789a24d75cc0767e60679666ff409dd9e6efbcb5482d"


@pytest.mark.parametrize("section", list(cfgmod._SECTIONS))
def test_adding_a_defaulted_field_moves_no_key(section, monkeypatch):
    existing = [c.to_dict() for c in configs()]
    before = [(SimConfig.from_dict(d).key(), run_seed("exp", config_key(SimConfig.from_dict(d).to_json()), 0))
              for d in existing]
    def grow(old):
        return dataclasses.make_dataclass(old.__name__, [("brand_new", float, added_field(1.5))], bases=(old,),
                                          frozen=True)

    if section == "controller":  # each built-in has its own class, found through the registry: grow every one
        grown_kinds = {kind: grow(cfgmod.controller_config_class(kind)) for kind in CONTROLLERS.built_in}
        for kind, klass in grown_kinds.items():
            monkeypatch.setitem(CONTROLLERS._configs, kind, klass)
    else:
        grown = grow(cfgmod._SECTIONS[section])
        monkeypatch.setitem(cfgmod._SECTIONS, section, grown)
    rebuilt = [SimConfig.from_dict(d) for d in existing]
    assert all(isinstance(getattr(c, section), grown if section != "controller"
                          else grown_kinds[c.controller.kind]) for c in rebuilt)
    assert all(hasattr(getattr(c, section), "brand_new") for c in rebuilt)
    after = [(c.key(), run_seed("exp", config_key(c.to_json()), 0)) for c in rebuilt]
    assert after == before
    changed = SimConfig.from_dict({**existing[0], section: {**existing[0][section], "brand_new": 2.5}})
    assert changed.to_dict()[section]["brand_new"] == 2.5  # a changed value does enter the key
    assert changed.key() != before[0][0]


def test_registering_a_controller_moves_no_key():
    before = [c.key() for c in configs()]
    from examples.controllers.levy import LEVY
    from swarmforage.controllers import register_controller

    register_controller(LEVY)
    assert [c.key() for c in configs()] == before
    levy = SimConfig.from_dict({"controller": {"kind": "levy", "mu": 1.5}})
    assert levy.to_dict()["controller"] == {"kind": "levy", "mu": 1.5, "min_step": 0.5, "max_step": 50.0,
                                            "home_when_none_left": False}
    assert levy.key() != SimConfig.from_dict({"controller": {"kind": "levy"}}).key()  # its parameters enter the key


def test_world_radii_are_fields_left_out_at_their_defaults():
    w = SimConfig().world
    assert (w.nest_radius, w.home_radius, w.pick_radius, w.pick_half_angle_deg) == (0.45, 1.0, 0.25, 30.0)
    assert "nest_radius" not in SimConfig().to_dict()["world"]
    assert SimConfig().replace(world={"home_radius": 1.5}).to_dict()["world"]["home_radius"] == 1.5


def test_vision_rate_must_divide_the_step_rate():
    with pytest.raises(ConfigError, match=r"vision.rate_hz.*run.dt"):
        SimConfig().replace(run={"dt": 0.05})  # 40 Hz at 20 steps/s: was silently 20 Hz
    assert SimConfig().replace(run={"dt": 0.05}, vision={"rate_hz": 20.0}).vision.rate_hz == 20.0
    with pytest.raises(ConfigError, match=r"vision.rate_hz"):
        SimConfig().replace(run={"dt": 0.03}, vision={"rate_hz": 8.0})  # 4.17 steps


def test_stop_fraction_sets_the_time_metric():
    from swarmforage import simulate

    cfg = SimConfig().replace(world={"name": "Two50m"}, run={"stop_fraction": 0.5, "max_time": 400.0})
    r = simulate(cfg, 42)
    assert not r.censored and r.picked == 100
    assert r.t_90 == r.time_to_pick(100) == r.t_end  # the time of the stopping pick, not None
    assert cfg.run.metric_name == "t_50" and SimConfig().run.metric_name == "t_90"
    assert r.time_metric == "t_50"


def test_replace_with_an_unknown_field_is_a_config_error():
    with pytest.raises(ConfigError, match="comm.bogus"):
        SimConfig().replace(comm={"bogus": 1})
    with pytest.raises(ConfigError, match="controller.kind"):
        SimConfig().replace(controller={"kind": "nope"})
