"""Worlds: generated layouts follow SPEC §1's rules; formations; CSV loading."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from swarmforage.config import ConfigError, WorldConfig
from swarmforage.worlds import (DISTRIBUTIONS, WORLDS, generate_targets, load_layout_csv, load_starts_csv,
                                resolve_targets, ring_formation)
from .shared_data import need_data

ORIGINAL = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "original"


def test_registry_is_complete():
    assert sorted(WORLDS) == sorted(f"{d}{s}m" for d in ("One", "Two", "Four", "Half", "Uniform") for s in (50, 100))


@pytest.mark.parametrize("dist", list(DISTRIBUTIONS))
def test_layout_rules(dist):
    pts = generate_targets(dist, 2018)
    assert pts.shape == (200, 2)
    k = 0
    for count, (x0, x1, y0, y1) in DISTRIBUTIONS[dist].rules:
        block = pts[k:k + count]
        assert np.all((block[:, 0] >= x0) & (block[:, 0] <= x1) & (block[:, 1] >= y0) & (block[:, 1] <= y1))
        k += count
    np.testing.assert_array_equal(generate_targets(dist, 2018), pts)  # fixed seed, fixed layout
    assert not np.array_equal(generate_targets(dist, 2019), pts)


def test_100m_worlds_share_the_50m_coordinates():
    for d in DISTRIBUTIONS:
        a = resolve_targets(WorldConfig(name=f"{d}50m"))
        b = resolve_targets(WorldConfig(name=f"{d}100m"))
        np.testing.assert_array_equal(a, b)
        assert WORLDS[f"{d}100m"].arena_side == 100.0


def test_ring_formation():
    p = ring_formation(36)
    r = np.hypot(p[:, 0], p[:, 1])
    assert [int(np.sum(np.isclose(r, R))) for R in (0.8, 1.3, 1.8)] == [9, 16, 11]
    np.testing.assert_allclose(p[:, 2], np.arctan2(p[:, 1], p[:, 0]) % (2 * np.pi), atol=1e-12)
    d = np.hypot(p[:, None, 0] - p[None, :, 0], p[:, None, 1] - p[None, :, 1]) + np.eye(36)
    assert d.min() >= 0.5 - 1e-12


@pytest.mark.parametrize("n", [1, 9, 16, 25, 36, 49, 64, 81, 100])
def test_ring_formation_matches_authors_start_poses(n):
    path = ORIGINAL / "robots" / f"robot_start_positions_r{n}.csv"
    need_data(path, "authors' data")
    np.testing.assert_allclose(ring_formation(n), load_starts_csv(path), atol=1e-9)


def test_loads_authors_layout_csv():
    path = ORIGINAL / "worlds" / "litter_positions_One.csv"
    need_data(path, "authors' data")
    pts = load_layout_csv(path)
    assert pts.shape == (200, 2) and pts.max() <= -10 + 1e-6


def test_csv_errors_name_the_line(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("x,y\n1,2\n3,oops\n")
    with pytest.raises(ConfigError, match="layout line 3"):
        load_layout_csv(bad)
    with pytest.raises(ConfigError, match="readable"):
        load_layout_csv(tmp_path / "missing.csv")
    short = tmp_path / "short.csv"
    short.write_text("x,y,yaw\n1,2\n")
    with pytest.raises(ConfigError, match="starts line 2"):
        load_starts_csv(short)
    noheader = tmp_path / "nh.csv"
    noheader.write_text("1,2\n3,4\n")
    assert load_layout_csv(noheader).shape == (2, 2)
    outside = tmp_path / "out.csv"
    outside.write_text("x,y\n30,0\n")
    with pytest.raises(ConfigError, match="inside the arena"):
        WorldConfig(name="One50m", targets=tuple(map(tuple, load_layout_csv(outside))))
