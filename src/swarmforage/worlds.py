"""Named worlds, target-layout generators, start formations and CSV loaders (SPEC §1).

Data flows one way: a :class:`~swarmforage.config.WorldConfig` is resolved here into
plain arrays, ``targets: (T, 2)`` and ``starts: (n, 3)`` (x, y in m, yaw in rad).

Each distribution is a list of ``(count, box)`` rules: ``count`` targets uniform in the
axis-aligned ``box = (x0, x1, y0, y1)`` (m). The 100 m worlds use the same coordinates as
the 50 m ones; only the walls move.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = [
    "Distribution",
    "WorldSpec",
    "DISTRIBUTIONS",
    "WORLDS",
    "generate_targets",
    "ring_formation",
    "load_layout_csv",
    "load_starts_csv",
    "resolve_targets",
    "resolve_starts",
]

Box = tuple[float, float, float, float]


@dataclass(frozen=True)
class Distribution:
    """A target distribution: ``rules = ((count, (x0, x1, y0, y1)), ...)``."""

    name: str
    rules: tuple[tuple[int, Box], ...]

    @property
    def n_targets(self) -> int:
        return sum(c for c, _ in self.rules)


@dataclass(frozen=True)
class WorldSpec:
    """A named world: a distribution in an arena of side ``arena_side`` m."""

    name: str
    distribution: Distribution
    arena_side: float


_LO, _HI = (-25.0, -10.0), (10.0, 25.0)
DISTRIBUTIONS: dict[str, Distribution] = {
    d.name: d
    for d in (
        Distribution("One", ((200, (*_LO, *_LO)),)),
        Distribution("Two", ((100, (*_LO, *_LO)), (100, (*_HI, *_HI)))),
        Distribution("Four", ((50, (*_LO, *_LO)), (50, (*_HI, *_LO)), (50, (*_LO, *_HI)), (50, (*_HI, *_HI)))),
        Distribution("Half", ((100, (*_LO, *_LO)), (100, (-25.0, 25.0, -25.0, 25.0)))),
        Distribution("Uniform", ((200, (-25.0, 25.0, -25.0, 25.0)),)),
    )
}

WORLDS: dict[str, WorldSpec] = {
    f"{d}{side}m": WorldSpec(f"{d}{side}m", DISTRIBUTIONS[d], float(side))
    for side in (50, 100)
    for d in DISTRIBUTIONS
}


def generate_targets(distribution: str, seed: int) -> np.ndarray:
    """Targets ``(T, 2)`` in m drawn by the distribution's rules from ``numpy.random.default_rng(seed)``.

    The stream is keyed by the distribution name as well, so the five distributions
    with one seed are independent while the 50 m and 100 m twins coincide.
    """
    dist = DISTRIBUTIONS[distribution]
    key = sum((i + 1) * ord(c) for i, c in enumerate(dist.name))
    rng = np.random.default_rng([int(seed), key])
    parts = []
    for count, (x0, x1, y0, y1) in dist.rules:
        parts.append(np.column_stack([rng.uniform(x0, x1, count), rng.uniform(y0, y1, count)]))
    return np.concatenate(parts)


def ring_formation(n: int, first_radius: float = 0.8, ring_gap: float = 0.5, spacing: float = 0.5) -> np.ndarray:
    """Start poses ``(n, 3)``: rings around the nest, inner ring first, facing outward.

    Ring ``k`` has radius ``r_k = first_radius + k·ring_gap``; neighbours on a ring are
    ``spacing`` apart (chord), i.e. the angle step is ``2·asin(spacing / (2 r_k))`` and the
    ring holds ``floor(2π / step)`` robots, the first at angle 0. Heading = polar angle.
    For 36 robots that is 9 + 16 + 11 (SPEC §1), as in the authors' start files.
    """
    poses = np.empty((n, 3))
    k = 0
    ring = 0
    while k < n:
        r = first_radius + ring * ring_gap
        step = 2.0 * math.asin(spacing / (2.0 * r))
        for m in range(int(math.floor(2.0 * math.pi / step + 1e-9))):
            if k == n:
                break
            a = m * step
            poses[k] = (r * math.cos(a), r * math.sin(a), a)
            k += 1
        ring += 1
    return poses


def _read_rows(path: str | Path, field_name: str, columns: tuple[str, ...]) -> np.ndarray:
    from .config import ConfigError

    p = Path(path)
    try:
        with p.open(newline="") as fh:
            rows = list(csv.reader(fh))
    except OSError as exc:
        raise ConfigError(field_name, str(path), f"must be a readable CSV file ({exc.strerror})") from None
    rows = [r for r in rows if any(c.strip() for c in r)]
    if not rows:
        raise ConfigError(field_name, str(path), f"must hold rows of {','.join(columns)}")
    header = [c.strip().lower() for c in rows[0]]
    if all(c in header for c in columns):
        idx = [header.index(c) for c in columns]
        body, first_line = rows[1:], 2
    else:  # no header: the first len(columns) columns
        idx = list(range(len(columns)))
        body, first_line = rows, 1
    out = []
    for line, row in enumerate(body, start=first_line):
        try:
            vals = [float(row[i]) for i in idx]
        except (ValueError, IndexError):
            raise ConfigError(f"{field_name} line {line}", ",".join(row),
                              f"must hold numbers in columns {','.join(columns)}") from None
        if not all(math.isfinite(v) for v in vals):
            raise ConfigError(f"{field_name} line {line}", ",".join(row), "must hold finite numbers")
        out.append(vals)
    if not out:
        raise ConfigError(field_name, str(path), f"must hold at least one row of {','.join(columns)}")
    return np.asarray(out, dtype=np.float64)


def load_layout_csv(path: str | Path) -> np.ndarray:
    """Targets ``(T, 2)`` from a CSV with columns ``x,y`` (header optional; other columns ignored)."""
    return _read_rows(path, "layout", ("x", "y"))


def load_starts_csv(path: str | Path) -> np.ndarray:
    """Start poses ``(n, 3)`` from a CSV with columns ``x,y,yaw`` (m, m, rad)."""
    return _read_rows(path, "starts", ("x", "y", "yaw"))


def resolve_targets(world) -> np.ndarray:
    """The world's targets as a ``(T, 2)`` float64 array."""
    if world.targets is not None:
        return np.asarray(world.targets, dtype=np.float64).reshape(-1, 2)
    return generate_targets(WORLDS[world.name].distribution.name, world.layout_seed)


def resolve_starts(world, n_robots: int) -> np.ndarray:
    """The start poses as a ``(n, 3)`` float64 array."""
    if world.starts is not None:
        return np.asarray(world.starts, dtype=np.float64).reshape(-1, 3)
    return ring_formation(n_robots)
