"""Configuration: validation, TOML round trip, the study's notations, profiles."""

from __future__ import annotations

import pytest

from swarmforage.config import (ConfigError, SimConfig, format_comm, format_gains, parse_comm, parse_gains,
                                profile_defaults)


def test_notations_both_ways():
    assert parse_gains("A4m100d-R1m10d") == (4.0, 100.0, 1.0, 10.0)
    assert format_gains(4, 100, 1, 10) == "A4m100d-R1m10d"
    assert parse_comm("N100-Q40") == (1.0, 40)
    assert format_comm(1.0, 40) == "N100-Q40"
    assert format_comm(*parse_comm("N50-Q8")) == "N50-Q8"
    for bad in ("A4m100d", "A0m1d-R1m1d", "a4m100d-r1m10d", ""):
        with pytest.raises(ConfigError):
            parse_gains(bad)
    for bad in ("N100", "N100-Q0", "Q40-N100", "N-Q1"):
        with pytest.raises(ConfigError):
            parse_comm(bad)


def test_toml_round_trip(tmp_path):
    cfg = SimConfig.from_profile("original", swarm={"n_robots": 9}, vision={"p_s2s": 0.3, "rate_hz": 4.0},
                                 world={"name": "custom", "arena_side": 20.0, "targets": [(1.0, 2.0), (-3.0, 4.5)]})
    path = tmp_path / "c.toml"
    path.write_text(cfg.to_toml())
    back = SimConfig.from_toml(path)
    assert back == cfg and back.key() == cfg.key()


def test_profiles_differ_only_in_switches():
    paper, orig = SimConfig.from_profile("paper"), SimConfig.from_profile("original")
    assert paper == SimConfig()
    diff = {(sec, k) for sec in ("comm", "swarm", "controller", "vision")
            for k, v in paper.to_dict()[sec].items() if orig.to_dict()[sec][k] != v}
    switches = {(sec, k) for sec, vals in profile_defaults("original").items() for k in vals}
    assert diff == switches and len(switches) == 8
    # each switch can be set alone
    one = SimConfig.from_profile("paper", vision={"fov_wrap_bug": True})
    assert one.vision.fov_wrap_bug and one.comm.alpha == 0.12


@pytest.mark.parametrize("section, field, value, words", [
    ("vision", "p_s2s", 1.5, "[0, 1]"),
    ("vision", "p_u2s", -0.1, "[0, 1]"),
    ("swarm", "n_robots", 0, ">= 1"),
    ("swarm", "capacity", -2, ">= 1"),
    ("vision", "rate_hz", 3.0, "divide"),
    ("comm", "queue", 0, ">= 1"),
    ("world", "name", "Moon50m", "One50m"),
    ("controller", "kind", "pso", "repatt"),
])
def test_bad_values_name_field_value_and_range(section, field, value, words):
    with pytest.raises(ConfigError) as e:
        SimConfig.from_dict({section: {field: value}})
    msg = str(e.value)
    assert f"{section}.{field}" in msg and repr(value) in msg and words in msg


def test_unknown_fields_and_sections():
    with pytest.raises(ConfigError, match="unknown field"):
        SimConfig.from_dict({"comm": {"nosie": 1}})
    with pytest.raises(ConfigError, match="unknown section"):
        SimConfig.from_dict({"comms": {}})
    with pytest.raises(ConfigError, match="one pose per robot"):
        SimConfig.from_dict({"world": {"starts": [[1, 1, 0]]}, "swarm": {"n_robots": 2}})
