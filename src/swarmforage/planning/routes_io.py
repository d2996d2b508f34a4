"""Route files: our CSV (read and write) and the study's ``.xy`` plans (read).

Our CSV
-------
One row per waypoint, header ``robot,order,kind,target,x,y``:

=======  ====================================================================
robot    robot index, 0-based (row of the start-pose table)
order    waypoint index within the robot's route, 0-based; row 0 is its start
kind     ``start`` (where the robot stands), ``target`` or ``nest`` (end of a trip)
target   target index, 0-based (row of the layout) for ``target`` rows; ``-1`` for
         ``nest`` rows; empty for ``start`` rows
x, y     position of the waypoint, m (informational; checked against the layout
         when one is given)
=======  ====================================================================

Every robot has a ``start`` row, so idle robots (no other rows) are kept. Example::

    robot,order,kind,target,x,y
    0,0,start,,0.8,0.0
    0,1,target,122,-10.8209,-24.7663
    0,2,nest,-1,0.0,0.0

The study's ``.xy`` plans
-------------------------
Blocks ``# m_4wrobotK`` (robot ``K − 1``), then lines ``x y # label``: first
``(Start)``, then ``m_litterN`` targets in visiting order (target ``N − 1``, i.e. row
``N − 1`` of ``worlds/litter_positions_*.csv``), ``0 0 # REUSE-k`` = back to the nest and
a new trip, ``0 0 # (End)`` = back to the nest, end of the route.
"""

from __future__ import annotations

import csv
import io
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..atomic import atomic_write
from ..config import ConfigError
from .problem import NEST, Routes

__all__ = ["XYPlan", "read_xy", "read_routes_csv", "write_routes_csv", "read_routes", "atomic_write_text",
           "CSV_HEADER"]

CSV_HEADER = ("robot", "order", "kind", "target", "x", "y")
#: Largest distance between a file's coordinates and the layout's for the same target, m
#: (the ``.xy`` files print about 6 significant digits).
COORD_TOLERANCE_M = 1e-3


def atomic_write_text(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically (see :func:`swarmforage.atomic.atomic_write`), so
    parallel workers never read a half-written file."""
    atomic_write(path, lambda fh: fh.write(text), binary=False)


# --------------------------------------------------------------------------- our CSV
def write_routes_csv(path: str | Path, routes: Routes, targets: np.ndarray, starts: np.ndarray) -> None:
    """Write ``routes`` (see :mod:`.problem`) as our CSV; ``targets (T, 2)``, ``starts (n, ≥2)`` in m."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_HEADER)
    for r, route in enumerate(routes):
        w.writerow([r, 0, "start", "", repr(float(starts[r, 0])), repr(float(starts[r, 1]))])
        for order, node in enumerate(route, start=1):
            node = int(node)
            if node == NEST:
                w.writerow([r, order, "nest", NEST, 0.0, 0.0])
            else:
                w.writerow([r, order, "target", node, repr(float(targets[node, 0])), repr(float(targets[node, 1]))])
    atomic_write_text(path, buf.getvalue())


def read_routes_csv(path: str | Path, targets: np.ndarray | None = None) -> list[list[int]]:
    """Read our CSV back into routes; with ``targets (T, 2)``, also check indices and coordinates."""
    text = _read_text(path)
    rows = [row for row in csv.reader(io.StringIO(text)) if any(c.strip() for c in row)]
    if not rows or tuple(c.strip() for c in rows[0]) != CSV_HEADER:
        raise ConfigError("routes file", str(path), "must start with the header " + ",".join(CSV_HEADER))
    routes: list[list[int]] = []
    for line, row in enumerate(rows[1:], start=2):
        where = f"routes file line {line}"
        if len(row) != len(CSV_HEADER):
            raise ConfigError(where, ",".join(row), f"must have {len(CSV_HEADER)} columns")
        robot, order, kind, target, x, y = (c.strip() for c in row)
        try:
            robot_i, order_i, xy = int(robot), int(order), (float(x), float(y))
        except ValueError:
            raise ConfigError(where, ",".join(row), "robot and order must be integers, x and y numbers") from None
        _check_finite(f"{where} of {Path(path).name}", xy, (5, 6))
        if kind == "start":
            if robot_i != len(routes) or order_i != 0:
                raise ConfigError(where, ",".join(row), f"expected the start row of robot {len(routes)} (order 0)")
            routes.append([])
            continue
        if not routes or robot_i != len(routes) - 1 or order_i != len(routes[-1]) + 1:
            raise ConfigError(where, ",".join(row), "rows must follow their robot's start row, in order")
        if kind == "nest":
            routes[-1].append(NEST)
        elif kind == "target":
            routes[-1].append(_target_index(where, target, xy, targets))
        else:
            raise ConfigError(where, kind, "kind must be start, target or nest")
    if not routes:
        raise ConfigError("routes file", str(path), "holds no robot")
    return routes


def _check_finite(where: str, xy: tuple[float, float], columns: tuple[int, int]) -> None:
    """Refuse a non-finite coordinate, naming ``where`` (file and line) and its column: a NaN is
    never compared (``nan > tolerance`` is false), so it would pass as any target."""
    for value, column, name in zip(xy, columns, ("x", "y")):
        if not math.isfinite(value):
            raise ConfigError(f"{where}, column {column} ({name})", value, "must be a finite number (m)")


def _target_index(where: str, text: str, xy: tuple[float, float], targets: np.ndarray | None) -> int:
    try:
        j = int(text)
    except ValueError:
        raise ConfigError(where, text, "target must be an integer index") from None
    if j < 0 or (targets is not None and j >= len(targets)):
        bound = "" if targets is None else f" < {len(targets)}"
        raise ConfigError(where, j, f"target must be an index >= 0{bound}")
    if targets is not None and np.hypot(*(np.asarray(xy) - targets[j])) > COORD_TOLERANCE_M:
        tx, ty = (float(v) for v in targets[j])
        raise ConfigError(where, xy, f"is not where target {j} is in the layout ({tx:.4f}, {ty:.4f}); "
                                     "is this the plan's layout?")
    return j


# --------------------------------------------------------------------------- the study's .xy
@dataclass(frozen=True)
class XYPlan:
    """A plan read from the study's ``.xy`` file.

    Attributes
    ----------
    routes : per robot, waypoints (target index, or ``-1`` = nest), in robot order.
    starts : ndarray, shape (n, 2)
        The ``(Start)`` positions in the file, m.
    """

    routes: list[list[int]]
    starts: np.ndarray


_ROBOT_RE = re.compile(r"^#\s*m_4wrobot(\d+)\s*$")
_LINE_RE = re.compile(r"^(\S+)\s+(\S+)\s*#\s*(.+?)\s*$")
_LITTER_RE = re.compile(r"^m_litter(\d+)$")


def read_xy(path: str | Path, targets: np.ndarray | None = None) -> XYPlan:
    """Read a ``.xy`` plan; ``m_litterN`` becomes target ``N − 1``.

    With ``targets (T, 2)``, every target line is checked against the layout (within
    :data:`COORD_TOLERANCE_M`), which confirms the name-to-index mapping.
    """
    blocks: dict[int, tuple[list[int], tuple[float, float] | None]] = {}
    current: int | None = None
    for line_no, raw in enumerate(_read_text(path).splitlines(), start=1):
        line = raw.strip()
        if not line:
            continue
        where = f"{Path(path).name} line {line_no}"
        head = _ROBOT_RE.match(line)
        if head:
            current = int(head.group(1)) - 1
            if current < 0 or current in blocks:
                raise ConfigError(where, line, "robot numbers must be unique and >= 1")
            blocks[current] = ([], None)
            continue
        m = _LINE_RE.match(line)
        if current is None or not m:
            raise ConfigError(where, line, "expected '# m_4wrobotK' or 'x y # label' inside a robot block")
        try:
            xy = (float(m.group(1)), float(m.group(2)))
        except ValueError:
            raise ConfigError(where, line, "x and y must be numbers") from None
        _check_finite(where, xy, (1, 2))
        route, start = blocks[current]
        label = m.group(3)
        if label == "(Start)":
            if start is not None or route:
                raise ConfigError(where, line, "(Start) must be the first line of its block")
            blocks[current] = (route, xy)
        elif start is None:
            raise ConfigError(where, line, "the block must begin with its (Start) line")
        elif label == "(End)" or label.startswith("REUSE"):
            route.append(NEST)
        elif (lit := _LITTER_RE.match(label)):
            route.append(_target_index(where, str(int(lit.group(1)) - 1), xy, targets))
        else:
            raise ConfigError(where, label, "label must be (Start), m_litterN, REUSE-k or (End)")
    if not blocks or sorted(blocks) != list(range(len(blocks))):
        raise ConfigError(str(path), sorted(b + 1 for b in blocks), "must hold robots m_4wrobot1 … m_4wrobotN")
    for r, (route, start) in blocks.items():
        if start is None:  # a block with its header only: the file ends (or was cut) there
            raise ConfigError(str(path), f"m_4wrobot{r + 1}", "has no '(Start)' line (is the file cut short?)")
        if route and route[-1] != NEST:
            raise ConfigError(str(path), f"m_4wrobot{r + 1}", "every route must end with '0 0 # (End)'")
    order = range(len(blocks))
    return XYPlan(routes=[blocks[r][0] for r in order], starts=np.array([blocks[r][1] for r in order], dtype=float))


def read_routes(path: str | Path, targets: np.ndarray | None = None) -> list[list[int]]:
    """Routes from ``.xy`` (the study's) or ``.csv`` (ours), chosen by the file's suffix."""
    suffix = Path(path).suffix.lower()
    if suffix == ".xy":
        return read_xy(path, targets).routes
    if suffix == ".csv":
        return read_routes_csv(path, targets)
    raise ConfigError("routes file", str(path), "must be a .xy (the study's) or .csv (ours) file")


def _read_text(path: str | Path) -> str:
    try:
        return Path(path).read_text()
    except OSError as exc:
        raise ConfigError("routes file", str(path), f"must be a readable file ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise ConfigError("routes file", str(path), "must be a text file") from None
