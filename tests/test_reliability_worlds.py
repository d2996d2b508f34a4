"""Promise 2 (docs/reliability.md): impossible worlds are refused at configuration time, with
one line naming the field; the default worlds stay valid (and byte-identical, see test_golden)."""

from __future__ import annotations

import numpy as np
import pytest

from swarmforage import SimConfig
from swarmforage.config import ConfigError
from swarmforage.geometry import first_overlap
from swarmforage.worlds import WORLDS, generate_targets, resolve_starts, resolve_targets, targets_follow_world

from .reliability_cli import assert_failed_cleanly, assert_unchanged, run_cli, snapshot


def test_checks_use_the_worlds_own_nest_radius():
    targets = ((0.6, 0.0), (5.0, 5.0))
    SimConfig.from_dict({"world": {"name": "custom", "arena_side": 20.0, "targets": targets}})
    with pytest.raises(ConfigError, match="world.targets"):
        SimConfig.from_dict({"world": {"name": "custom", "arena_side": 20.0, "targets": targets, "nest_radius": 0.7}})


@pytest.mark.parametrize("name", list(WORLDS))
@pytest.mark.parametrize("n", [1, 36, 100])
def test_default_worlds_are_valid(name, n):
    cfg = SimConfig.from_dict({"world": {"name": name}, "swarm": {"n_robots": n}})
    targets, half, w = resolve_targets(cfg.world), cfg.world.arena_side / 2, cfg.world
    assert len(targets) > 0 and np.all(np.abs(targets) <= half)  # every target inside the arena …
    assert np.all(np.hypot(targets[:, 0], targets[:, 1]) >= w.nest_radius)  # … and off the nest
    # the start ring fits n robots (touching ones are exactly 2r apart: geometry allows 1e-9 m)
    assert first_overlap(resolve_starts(w, n)[:, :2], 2 * cfg.swarm.radius - 1e-9) is None


BAD_WORLDS = [
    # (sections, field named in the message)
    ({"world": {"name": "custom", "arena_side": 50.0, "targets": [[0.1, 0.2], [5, 5]]}}, "world.targets[0]"),
    ({"world": {"name": "custom", "arena_side": 50.0, "targets": [[30, 0]]}}, "world.targets[0]"),
    ({"world": {"name": "custom", "arena_side": 50.0, "targets": [[5, 5]], "starts": [[2, 2, 0], [2.3, 2, 0]]},
      "swarm": {"n_robots": 2}}, "world.starts[1]"),
    ({"world": {"name": "custom", "arena_side": 50.0, "targets": [[5, 5]], "starts": [[0.5, 0, 0]]},
      "swarm": {"n_robots": 1}}, "world.starts[0]"),
    ({"world": {"name": "custom", "arena_side": 50.0, "targets": [[5, 5]], "starts": [[24.9, 0, 0]]},
      "swarm": {"n_robots": 1}}, "world.starts[0]"),
    ({"world": {"name": "custom", "arena_side": 50.0, "targets": [[5, 5]], "starts": [[30, 0, 0]]},
      "swarm": {"n_robots": 1}}, "world.starts[0]"),
    ({"swarm": {"n_robots": 9000}}, "ring formation (swarm.n_robots = 9000"),
    ({"swarm": {"radius": 0.3}}, "swarm.radius = 0.3"),
    ({"world": {"name": "One100m", "arena_side": 50.0}}, "world.arena_side"),
    ({"world": {"name": "One50m", "targets": [[-20, -20], [-15, -15]]}}, "world.targets"),
]


@pytest.mark.parametrize("sections, field", BAD_WORLDS)
def test_impossible_worlds_raise_config_error_naming_the_field(sections, field):
    with pytest.raises(ConfigError) as exc:
        SimConfig.from_dict(sections)
    assert field in str(exc.value) and "\n" not in str(exc.value)


def test_touching_robots_are_allowed_overlapping_are_not():
    ok = {"world": {"name": "custom", "arena_side": 50.0, "targets": [[5, 5]], "starts": [[2, 2, 0], [2.5, 2, 0]]},
          "swarm": {"n_robots": 2}}
    SimConfig.from_dict(ok)  # 0.5 m apart = 2r: touching
    ok["world"]["starts"][1][0] = 2.49
    with pytest.raises(ConfigError, match="overlaps robot 0"):
        SimConfig.from_dict(ok)


def test_largest_ring_that_fits_the_50m_arena_is_accepted():
    """The ring leaves the 50 m arena between 7,000 and 9,000 robots; the check finds the edge."""
    def fits(n):
        try:
            SimConfig.from_dict({"swarm": {"n_robots": n}})
            return True
        except ConfigError:
            return False
    assert fits(7000) and not fits(9000)
    SimConfig.from_dict({"world": {"name": "One100m"}, "swarm": {"n_robots": 10000}})  # the 100 m arena holds them


def test_first_overlap_agrees_with_brute_force():
    rng = np.random.default_rng(5)
    for _ in range(50):
        xy = rng.uniform(-3, 3, size=(int(rng.integers(2, 40)), 2))
        d = np.hypot(xy[:, None, 0] - xy[None, :, 0], xy[:, None, 1] - xy[None, :, 1]) + np.eye(len(xy)) * 1e9
        found = first_overlap(xy, 0.5)
        assert (found is None) == (d.min() >= 0.5)
        if found is not None:
            assert d[found] < 0.5


def test_authors_style_layout_follows_its_world():
    assert targets_follow_world("Four50m", generate_targets("Four", 7))
    assert not targets_follow_world("One50m", generate_targets("Four", 7))


def test_renaming_a_world_via_set_is_refused_with_one_line(tmp_path):
    (tmp_path / "c.toml").write_text(SimConfig().to_toml())
    before = snapshot(tmp_path)
    proc = run_cli(["run", "--config", "c.toml", "--set", 'world.name="One100m"'], tmp_path)
    assert_failed_cleanly(proc, 2, must_say="world.arena_side")
    assert_unchanged(before, tmp_path)


def test_user_sweep_axis_renaming_the_world_is_refused(tmp_path):
    (tmp_path / "u.toml").write_text('[experiment]\nname = "ren"\nreps = 1\n[base]\nworld = { name = "One50m", '
                                     'arena_side = 50.0 }\n[axes]\n"world.name" = ["One50m", "One100m"]\n')
    proc = run_cli(["experiment", "u.toml", "--store", "s.sqlite", "--workers", "1"], tmp_path)
    assert_failed_cleanly(proc, 2, must_say="world.arena_side")


def test_layout_that_does_not_follow_the_world_becomes_custom(tmp_path):
    (tmp_path / "t.csv").write_text("x,y\n3,3\n4,4\n")
    proc = run_cli(["show-config", "--world", "One100m", "--layout", "t.csv"], tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert 'name = "custom"' in proc.stdout and "arena_side = 100.0" in proc.stdout, proc.stdout
