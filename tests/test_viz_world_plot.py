"""World pictures (Fig. 4 of the study): the plotted data on the axes, for all ten worlds."""

from __future__ import annotations

import math

import numpy as np
import pytest
from matplotlib.patches import Circle, Rectangle
from PIL import Image

from swarmforage.config import ConfigError, SimConfig, WorldConfig
from swarmforage.viz import plot_world, save_world
from swarmforage.viz.scene import make_axes
from swarmforage.worlds import WORLDS, resolve_targets, ring_formation


def _collection(ax, label):
    found = [c for c in ax.collections if c.get_label() == label]
    assert len(found) == 1, f"one {label!r} collection expected, got {len(found)}"
    return found[0]


@pytest.mark.parametrize("name", list(WORLDS))
def test_every_world_shows_its_targets_and_36_robots_facing_out(name):
    ax = plot_world(name)
    world = WorldConfig(name=name)
    np.testing.assert_allclose(_collection(ax, "targets").get_offsets(), resolve_targets(world))
    assert len(_collection(ax, "picked targets").get_offsets()) == 0

    robots = _collection(ax, "robots").get_offsets()
    starts = ring_formation(36)
    np.testing.assert_allclose(robots, starts[:, :2])
    assert np.all(np.hypot(*robots.T) >= 0.8 - 1e-9)  # first ring at 0.8 m (SPEC §1)
    # heading ticks run from the centre outward: direction = polar angle
    seg = np.asarray(_collection(ax, "headings").get_segments())
    d = seg[:, 1] - seg[:, 0]
    np.testing.assert_allclose(np.arctan2(d[:, 1], d[:, 0]) % (2 * np.pi),
                               np.arctan2(robots[:, 1], robots[:, 0]) % (2 * np.pi), atol=1e-9)

    walls = [p for p in ax.patches if isinstance(p, Rectangle) and p.get_label() == "walls"]
    assert len(walls) == 1 and walls[0].get_width() == world.arena_side
    assert walls[0].get_xy() == (-world.arena_side / 2, -world.arena_side / 2)
    nest = [p for p in ax.patches if isinstance(p, Circle) and p.get_label() == "nest"]
    assert len(nest) == 1 and nest[0].get_radius() == 0.45 and tuple(nest[0].center) == (0.0, 0.0)
    assert ax.get_xlim()[1] > world.arena_side / 2
    assert f"{name}: 200 targets, 36 robots" in ax.get_title()


@pytest.mark.parametrize("n", [1, 9, 100])
def test_robot_count_follows_n_robots(n):
    ax = plot_world("One50m", n_robots=n)
    assert len(_collection(ax, "robots").get_offsets()) == n
    # the nest inset shows the same robots
    (inset,) = ax.child_axes
    assert len(_collection(inset, "robots").get_offsets()) == n


def test_rings_fill_inner_first_as_in_spec():
    """For 36 robots the rings at 0.8, 1.3, 1.8 m hold 9 + 16 + 11 (SPEC §1)."""
    r = np.hypot(*_collection(plot_world("Two50m"), "robots").get_offsets().T)
    counts = [int(np.sum(np.isclose(r, ring))) for ring in (0.8, 1.3, 1.8)]
    assert counts == [9, 16, 11]


def test_custom_world_uses_its_targets_and_starts():
    targets = ((1.0, 2.0), (-3.0, 4.0), (5.0, -6.0))
    starts = ((2.0, 0.0, math.pi), (0.0, 3.0, 0.0))
    world = WorldConfig(name="custom", arena_side=20.0, targets=targets, starts=starts)
    ax = plot_world(world, n_robots=36)  # explicit starts win: one robot per pose
    np.testing.assert_allclose(_collection(ax, "targets").get_offsets(), targets)
    np.testing.assert_allclose(_collection(ax, "robots").get_offsets(), [p[:2] for p in starts])
    seg = np.asarray(_collection(ax, "headings").get_segments())
    assert seg[0, 1, 0] < seg[0, 0, 0]  # the first robot faces −x (yaw π)


def test_sim_config_and_given_axes():
    cfg = SimConfig.from_dict({"world": {"name": "Half100m"}, "swarm": {"radius": 0.2}})
    ax = make_axes(400)
    assert plot_world(cfg, n_robots=4, ax=ax, zoom=False) is ax
    assert ax.child_axes == []
    assert len(_collection(ax, "targets").get_offsets()) == 200
    discs = _collection(ax, "robots")
    assert np.allclose(discs.get_widths(), 2 * 0.2)  # diameters in m: the config's radius 0.2 m, to scale


def test_png_is_a_valid_image(tmp_path):
    path = save_world("Uniform100m", tmp_path / "world.png", n_robots=16, size=400)
    with Image.open(path) as im:
        im.verify()
    with Image.open(path) as im:
        assert im.format == "PNG" and im.size == (560, 400)
        pixels = np.asarray(im.convert("RGB"))
    assert pixels.std() > 5  # not a blank picture


@pytest.mark.parametrize("world, match", [("Nowhere50m", "world"), (42, "world")])
def test_unknown_world(world, match):
    with pytest.raises(ConfigError, match=match):
        plot_world(world)


def test_bad_output_paths(tmp_path):
    with pytest.raises(ConfigError, match="must end in .png"):
        save_world("One50m", tmp_path / "world.jpg")
    with pytest.raises(ConfigError, match="existing folder"):
        save_world("One50m", tmp_path / "missing" / "world.png")
