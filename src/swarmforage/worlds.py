"""Named worlds, target-layout generators, start formations and CSV loaders (SPEC §1).

Data flows one way: a :class:`~swarmforage.config.WorldConfig` is resolved here into
plain arrays, ``targets: (T, 2)`` and ``starts: (n, 3)`` (x, y in m, yaw in rad).

Each distribution is a list of ``(count, box)`` rules: ``count`` targets uniform in the
axis-aligned ``box = (x0, x1, y0, y1)`` (m). The 100 m worlds use the same coordinates as
the 50 m ones; only the walls move.
"""

from __future__ import annotations

import csv
import functools
import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .core.errors import ConfigError
from .geometry import check_starts, check_targets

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
    "targets_follow_world",
    "check_world",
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


#: Columns a layout or start file may hold besides its coordinates (a label per row, ignored).
_LABEL_COLUMNS = ("name", "id", "label")


def _read_rows(path: str | Path, field_name: str, columns: tuple[str, ...]) -> np.ndarray:
    """Rows of ``columns`` from a CSV: a header naming them (plus an optional label column), or
    no header and exactly ``len(columns)`` numbers per row. Anything else — another file kind
    such as a routes CSV, binary data, text that is not UTF-8 — is a :class:`ConfigError`."""
    p = Path(path)
    what = ",".join(columns)
    try:
        text = p.read_bytes().decode("utf-8-sig")
    except OSError as exc:
        raise ConfigError(field_name, str(path), f"must be a readable CSV file ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise ConfigError(field_name, str(path), f"must be a UTF-8 text CSV of {what} rows (this is not text)") from None
    if "\x00" in text:
        raise ConfigError(field_name, str(path), f"must be a text CSV of {what} rows (it holds NUL bytes)")
    try:
        rows = list(csv.reader(io.StringIO(text, newline="")))
    except csv.Error as exc:
        raise ConfigError(field_name, str(path), f"must be a CSV file ({exc})") from None
    rows = [r for r in rows if any(c.strip() for c in r)]
    if not rows:
        raise ConfigError(field_name, str(path), f"must hold rows of {what}")
    header = [c.strip().lower() for c in rows[0]]
    if all(c in header for c in columns):
        extra = [c for c in header if c not in columns and c not in _LABEL_COLUMNS]
        if extra or len(set(header)) != len(header):
            raise ConfigError(field_name, str(path),
                              f"must have the columns {what} (and optionally one of {', '.join(_LABEL_COLUMNS)}); "
                              f"it has {','.join(header)} (another kind of file?)")
        idx = [header.index(c) for c in columns]
        body, first_line, width = rows[1:], 2, len(header)
    else:  # no header: exactly the coordinates
        idx = list(range(len(columns)))
        body, first_line, width = rows, 1, len(columns)
    out = []
    for line, row in enumerate(body, start=first_line):
        if len(row) != width:
            raise ConfigError(f"{field_name} line {line} of {p.name}", ",".join(row),
                              f"must hold {width} columns with numbers in {what}")
        vals = []
        for name, i in zip(columns, idx):
            where = f"{field_name} line {line}, column {i + 1} ({name}) of {p.name}"
            try:
                v = float(row[i])
            except ValueError:
                raise ConfigError(where, row[i].strip(), f"must be a number ({what} rows)") from None
            if not math.isfinite(v):  # a position or a heading: nan or inf is refused, never simulated
                raise ConfigError(where, row[i].strip(), "must be a finite number")
            vals.append(v)
        out.append(vals)
    if not out:
        raise ConfigError(field_name, str(path), f"must hold at least one row of {what}")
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


def targets_follow_world(name: str, targets) -> bool:
    """Whether ``targets ((x, y), ...)`` follow the named world's rule: as many targets as the
    distribution holds, each inside one of its boxes (SPEC §1). The authors' layouts do."""
    rules = WORLDS[name].distribution.rules
    t = np.asarray(targets, dtype=np.float64).reshape(-1, 2)
    if len(t) != sum(c for c, _ in rules):
        return False
    eps = 1e-9
    inside = np.zeros(len(t), dtype=bool)
    for _, (x0, x1, y0, y1) in rules:
        inside |= (t[:, 0] >= x0 - eps) & (t[:, 0] <= x1 + eps) & (t[:, 1] >= y0 - eps) & (t[:, 1] <= y1 + eps)
    return bool(inside.all())


def check_world(world, swarm) -> None:
    """Refuse an impossible world before it is simulated (called once per :class:`SimConfig`).

    A named world must have its own arena side and, when its targets are given, targets that
    follow its rule (else it is ``custom``); explicit targets must be outside the nest; the
    start poses — given, or the ring formation for ``swarm.n_robots`` — must fit the arena,
    clear the nest and walls, and not overlap for ``swarm.radius`` (see :mod:`.geometry`).
    """
    _check_world_cached(world, swarm.n_robots, swarm.radius)


@functools.lru_cache(maxsize=512)
def _check_world_cached(world, n_robots: int, radius: float) -> None:
    spec = WORLDS.get(world.name)
    if spec is not None:
        if world.arena_side != spec.arena_side:
            raise ConfigError("world.arena_side", world.arena_side,
                              f"must be {spec.arena_side:g} for world.name = {world.name} (the named world's arena); "
                              "set world.name = custom for another arena")
        if world.targets is not None and not targets_follow_world(world.name, world.targets):
            raise ConfigError("world.targets", f"{len(world.targets)} targets",
                              f"do not follow {world.name}'s rule ({spec.distribution.n_targets} targets in its boxes); "
                              "set world.name = custom for another layout")
    if world.targets is not None:
        check_targets(np.asarray(world.targets, dtype=np.float64), world.nest_radius)
    if world.starts is not None:
        check_starts(np.asarray(world.starts, dtype=np.float64), world.arena_side, radius, world.nest_radius)
    else:
        check_starts(ring_formation(n_robots), world.arena_side, radius, world.nest_radius,
                     field=f"ring formation (swarm.n_robots = {n_robots}, swarm.radius = {radius:g}) pose",
                     remedy="use fewer or smaller robots, a larger arena, or explicit world.starts")
