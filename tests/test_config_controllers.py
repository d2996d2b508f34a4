"""Each built-in controller has its own config class with its own fields; keys follow the legacy serialisation rule.

The rule (config.py docstring, docs/architecture.md "Stable keys"): the three built-ins'
sections serialise the pre-redesign field set, ``LEGACY_CONTROLLER_FIELDS``; a field of that
set the built-in does not own is a legacy field — accepted, checked, kept apart from the
class's fields, ignored by the controller, serialised (its old default when not given).
"""

from __future__ import annotations

import json
from dataclasses import fields
from pathlib import Path

import pytest

from swarmforage import ConfigError, SimConfig, simulate
from swarmforage.config import (LEGACY_CONTROLLER_FIELDS, ControllerConfig, RandomWalkConfig, RepAttConfig,
                                RouteConfig, legacy_gains)

MOTION = {"pick_time", "escape_min", "escape_max", "escape_run", "abandon_prob"}
OWN = {
    RepAttConfig: {"kind", "a_m", "a_d", "r_m", "r_d", "base_tumble", "tumble_mean_deg", "tumble_std_deg",
                   "broadcast_rule", "home_when_none_left"} | MOTION,
    RandomWalkConfig: {"kind", "base_tumble", "tumble_mean_deg", "tumble_std_deg", "home_when_none_left"} | MOTION,
    RouteConfig: {"kind", "plan_targets", "plan_iterations", "plan_seed"} | MOTION,
}
GOLDEN = Path(__file__).with_name("golden").joinpath("runs.jsonl")


@pytest.mark.parametrize("klass", list(OWN))
def test_each_builtin_has_its_own_fields_only(klass):
    assert {f.name for f in fields(klass)} - {"legacy"} == OWN[klass]


@pytest.mark.parametrize("kind, klass", [("repatt", RepAttConfig), ("rw", RandomWalkConfig), ("alns", RouteConfig)])
def test_a_builtin_section_serialises_the_legacy_field_set(kind, klass):
    cfg = SimConfig.from_dict({"controller": {"kind": kind}})
    assert type(cfg.controller) is klass
    expected = {k for k, v in LEGACY_CONTROLLER_FIELDS.items() if v is not None}  # None was never serialised
    assert set(cfg.to_dict()["controller"]) == expected


def test_golden_configs_of_every_builtin_round_trip_byte_identically():
    kinds = set()
    for line in GOLDEN.read_text().splitlines():
        d = json.loads(line)["result"]["config"]
        cfg = SimConfig.from_dict(d)
        kinds.add(cfg.controller.kind)
        assert json.dumps(cfg.to_dict(), sort_keys=True) == json.dumps(d, sort_keys=True)
    assert kinds == {"repatt", "rw", "alns"}


def test_legacy_values_are_kept_for_the_key_but_are_not_the_controllers_fields():
    """An rw section stored with gains (rw made from a RepAtt base with other gains) keeps them, and its key."""
    stored = {**SimConfig().replace(controller={"kind": "rw"}).to_dict()["controller"], "a_m": 2.0}
    cfg = SimConfig.from_dict({"controller": stored})
    assert cfg.to_dict()["controller"] == stored
    assert not hasattr(cfg.controller, "a_m")
    assert legacy_gains(cfg.controller) == "A2m100d-R1m10d"
    assert cfg.key() != SimConfig().replace(controller={"kind": "rw"}).key()
    plain = simulate(SimConfig.from_dict({"controller": {"kind": "rw"}, "run": {"max_time": 30.0}}), 2)
    other = simulate(SimConfig.from_dict({"controller": {**stored}, "run": {"max_time": 30.0}}), 2)
    assert plain.robot_distance.tobytes() == other.robot_distance.tobytes()  # the walk ignores them


def test_switching_between_builtins_carries_the_section_as_before():
    base = SimConfig().replace(controller={"a_m": 3.0})
    rw = base.replace(controller={"kind": "rw"})
    assert legacy_gains(rw.controller) == "A3m100d-R1m10d"
    back = rw.replace(controller={"kind": "repatt"})
    assert back == base and back.key() == base.key()


def test_the_pre_redesign_constructor_builds_the_kinds_class():
    route = ControllerConfig(kind="alns", plan_iterations=40)
    assert route == RouteConfig(plan_iterations=40)
    assert ControllerConfig() == RepAttConfig()


@pytest.mark.parametrize("section, field", [
    ({"kind": "rw", "a_m": 0.5}, "controller.a_m"),
    ({"kind": "alns", "broadcast_rule": "loud"}, "controller.broadcast_rule"),
    ({"kind": "rw", "mu": 2.0}, "controller.mu"),
    ({"kind": "alns", "plan_iterations": -1}, "controller.plan_iterations"),
    ({"kind": "repatt", "escape_min": 2.0, "escape_max": 1.0}, "controller.escape_max"),
])
def test_bad_controller_fields_are_config_errors(section, field):
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        SimConfig.from_dict({"controller": section})
