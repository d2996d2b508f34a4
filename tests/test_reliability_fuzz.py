"""Fuzzing the edges where outside data enters (docs/reliability.md): ``SimConfig.from_dict``
and the CSV loaders. Every rejected input raises :class:`ConfigError` — never another
exception — and every accepted one builds and runs 10 simulated seconds.

To keep each run short, an accepted configuration is run with ``run.max_time = 10`` and at
most 20 ALNS iterations (both are validated fields set through ``replace``, so the run is
of the configuration that was accepted, only shorter).
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from swarmforage import SimConfig, simulate
from swarmforage.config import ConfigError
from swarmforage.worlds import WORLDS, load_layout_csv, load_starts_csv

JUNK = st.one_of(st.none(), st.booleans(), st.text(max_size=8), st.integers(-2**70, 2**70),
                 st.floats(allow_nan=True, allow_infinity=True), st.lists(st.integers(-3, 3), max_size=3),
                 st.dictionaries(st.text(max_size=3), st.integers(), max_size=2))


#: Per field: values that are mostly valid, with a few out of range (the checks must name those).
POINT2 = st.lists(st.floats(-30, 30), min_size=2, max_size=2)
POINT3 = st.lists(st.floats(-30, 30), min_size=3, max_size=3)
FIELDS = {
    "world": {
        "name": st.sampled_from([*WORLDS, "custom", "Nowhere"]),
        "arena_side": st.sampled_from([50.0, 100.0, 20.0, 1.0]),
        "targets": st.lists(POINT2, min_size=0, max_size=6),
        "starts": st.lists(POINT3, min_size=1, max_size=4),
        "layout_seed": st.integers(-1, 5),
    },
    "swarm": {
        "n_robots": st.integers(0, 40),
        "capacity": st.integers(0, 6),
        "radius": st.sampled_from([0.25, 0.1, 0.2, 0.4, 0.0]),
        "speed": st.sampled_from([0.6, 0.1, 2.0, 0.0]),
        "pause_before_turn": st.sampled_from([0.0, 0.275, -1.0]),
    },
    "controller": {
        "kind": st.sampled_from(["rw", "repatt", "alns", "rw", "repatt", "magic"]),
        "a_m": st.floats(0.9, 200),
        "r_d": st.floats(0.9, 200),
        "base_tumble": st.floats(-0.01, 1.0),
        "escape_run": st.sampled_from(["every_bump", "homing_or_abandon", "x"]),
        "plan_targets": st.integers(0, 10),
        "plan_iterations": st.integers(-1, 30),
    },
    "comm": {
        "noise": st.floats(-0.1, 3),
        "queue": st.integers(0, 50),
        "alpha": st.floats(-0.1, 5),
        "noise_rel_std": st.one_of(st.floats(0, 1), st.floats(0, 1e308)),
        "noise_form": st.sampled_from(["paper", "original", "loud"]),
    },
    "vision": {
        "p_s2s": st.floats(-0.1, 1.0),
        "p_u2s": st.floats(0.0, 1.1),
        "rate_hz": st.sampled_from([40.0, 4.0, 1.0, 3.0]),
        "fov_deg": st.floats(1, 400),
    },
    "run": {
        "dt": st.sampled_from([0.025, 0.05, 0.0, 2.0]),
        "stop_fraction": st.floats(0.01, 1.5),
    },
}


@st.composite
def config_dicts(draw):
    """A dict as TOML or JSON would give it: sections mostly tables of known fields, with junk
    (scalars for sections, wrong types, unknown names) at a rate drawn per example."""
    junk_rate = draw(st.sampled_from([0.0, 0.0, 0.05, 0.3]))

    def junk() -> bool:
        return junk_rate > 0 and draw(st.floats(0, 1)) < junk_rate

    data = {}
    if draw(st.booleans()):
        data["profile"] = draw(JUNK) if junk() else draw(st.sampled_from(["paper", "original"]))
    for name, fields in FIELDS.items():
        if junk():
            data[name] = draw(JUNK)
            continue
        if draw(st.booleans()):
            continue
        chosen = draw(st.lists(st.sampled_from(sorted(fields)), unique=True, max_size=3))
        data[name] = {f: (draw(JUNK) if junk() else draw(fields[f])) for f in chosen}
        if junk():
            data[name]["no_such_field"] = 1
    if junk():
        data["extra_section"] = {}
    return data


def _runs_ten_seconds(config: SimConfig) -> None:
    short = config.replace(run={"max_time": 10.0})
    if config.controller.kind == "alns":  # only route following has planner fields (config.RouteConfig)
        short = short.replace(controller={"plan_iterations": min(config.controller.plan_iterations, 20)})
    result = simulate(short, 0)
    assert result.t_end <= 10.0 + 1e-9 and result.steps == round(result.t_end / short.run.dt)
    assert np.all(np.isfinite(result.robot_distance))


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(config_dicts())
def test_from_dict_raises_config_error_or_builds_a_config_that_runs(data):
    try:
        config = SimConfig.from_dict(data)
    except ConfigError as exc:
        assert "\n" not in str(exc)
        return
    _runs_ten_seconds(config)


CSV_TEXT = st.one_of(
    st.binary(max_size=200).map(lambda b: b),
    st.lists(st.lists(st.one_of(st.one_of(st.floats(-30, 30), st.floats()).map(repr),
                                st.sampled_from(["", "x", "y", "yaw", "name", "robot", "nan", "1e400", " 3 "])),
                      min_size=1, max_size=4), max_size=6).map(lambda rows: "\n".join(",".join(r) for r in rows).encode()),
)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(CSV_TEXT, st.booleans())
def test_csv_loaders_raise_config_error_or_give_a_world_that_runs(tmp_path, content, as_starts):
    path = tmp_path / "in.csv"
    path.write_bytes(content)
    try:
        rows = load_starts_csv(path) if as_starts else load_layout_csv(path)
    except ConfigError as exc:
        assert "\n" not in str(exc)
        return
    assert rows.ndim == 2 and rows.shape[1] == (3 if as_starts else 2) and np.isfinite(rows).all()
    world = {"name": "custom", "arena_side": 50.0}
    swarm = {"n_robots": 4}
    if as_starts:
        world.update(targets=[[5.0, 5.0]], starts=rows.tolist())
        swarm["n_robots"] = len(rows)
    else:
        world["targets"] = rows.tolist()
    try:
        config = SimConfig.from_dict({"world": world, "swarm": swarm})
    except ConfigError:
        return  # e.g. a target in the nest, robots overlapping: refused with a named field
    _runs_ten_seconds(config)
    assert math.isfinite(config.world.arena_side)
