"""Vision geometry: which targets are in view, found through a uniform cell grid (SPEC §3), then the detector.

A target is in view when ``|t − p| ≤ range`` and its bearing relative to the heading is
within ±FoV/2. The grid's cells are at least ``range + skin`` wide, so the 3 × 3 cells
around the robot's cell hold every target within that reach (see :func:`update_vision`). With ``fov_wrap_bug`` (original profile) the
relative bearing is ``atan2(dy, dx) − heading`` without re-wrapping, which hides the wedge
behind the robot where that difference leaves [−π, π].
"""

from __future__ import annotations

import math

import numpy as np

from ..core import rng
from ..core.jit import kernel_jit
from ..modes import PARKED
from .motion import wrap


def build_grid(targets: np.ndarray, arena_side: float, cell: float):
    """CSR cell grid of the targets: ``(nx, cell, cell_start (nx²+1,), cell_items (T,))``.

    Cell ``(cx, cy)`` has index ``cx·nx + cy`` and covers
    ``[−L/2 + cx·cell, −L/2 + (cx+1)·cell) × [...]``; ``cell ≥ range``.
    """
    nx = max(1, int(math.floor(arena_side / cell)))
    cell = arena_side / nx  # >= requested size, so 3 x 3 cells still cover the range
    half = arena_side / 2.0
    cx = np.clip(((targets[:, 0] + half) / cell).astype(np.int64), 0, nx - 1)
    cy = np.clip(((targets[:, 1] + half) / cell).astype(np.int64), 0, nx - 1)
    cid = cx * nx + cy
    order = np.argsort(cid, kind="stable")
    counts = np.bincount(cid, minlength=nx * nx)
    start = np.zeros(nx * nx + 1, dtype=np.int64)
    np.cumsum(counts, out=start[1:])
    return nx, float(cell), start, order.astype(np.int64)


def make_update_vision(detector):
    """The vision update compiled around one detector model (:class:`~swarmforage.models.vision.DetectorModel`).

    Built once per process and model code (keyed by name and code identity: a model registered
    again with other code gets its own update); numba caches it on disk (one index file per
    model: the closure's qualified name carries the model's name).
    """
    key = (detector.name, detector.identity)
    if key not in _UPDATES:
        _UPDATES[key] = _build_update_vision(detector.detect, detector.name)
    return _UPDATES[key]


_UPDATES: dict = {}


def _build_update_vision(detect, name: str):
    def update_vision(k_step, xy, heading, mode, targets, picked, grid_nx, cell, half, cell_start, cell_items,
                      range2, skin, fov_full, fov_half, fov_bug, det, draws, seen, seen_list, seen_cnt, scratch,
                      cand, cand_cnt, cand_at):
        """One vision update of every robot not parked: redraw its seen set over the targets in view.

        Each robot keeps a candidate list of the targets within ``range + skin`` of the point
        ``cand_at`` where the list was built (a Verlet list). Targets do not move, so while the
        robot is within ``skin`` of that point every target in range is on the list; the list is
        rebuilt from the grid when it moves farther. The answer is the same as scanning all targets.
        For each target in view the detector's ``detect(was_seen, k_robot, t, det)`` gives its
        new state — the one place the detector model enters; ``draws`` False (a deterministic
        model) skips the robot's key.
        """
        reach = math.sqrt(range2) + skin
        for i in range(xy.shape[1]):
            if mode[i] == PARKED:
                continue
            x = xy[0, i]
            y = xy[1, i]
            dx = x - cand_at[0, i]
            dy = y - cand_at[1, i]
            if not (dx * dx + dy * dy <= skin * skin):  # also true for the NaN of "never built"
                _build_candidates(i, x, y, reach * reach, targets, picked, grid_nx, cell, half, cell_start,
                                  cell_items, cand, cand_cnt)
                cand_at[0, i] = x
                cand_at[1, i] = y
            h = heading[i]
            kr = rng.robot_key(k_step, i) if draws else np.uint64(0)
            m = 0
            for q in range(cand_cnt[i]):
                t = cand[i, q]
                if picked[t]:
                    continue
                dx = targets[t, 0] - x
                dy = targets[t, 1] - y
                if dx * dx + dy * dy > range2:
                    continue
                if fov_bug or not fov_full:
                    b = math.atan2(dy, dx)
                    rel = b - h if fov_bug else wrap(b - h)
                    if abs(rel) > fov_half:
                        continue
                if detect(seen[i, t] != 0, kr, t, det):
                    scratch[m] = t
                    m += 1
            for q in range(seen_cnt[i]):
                seen[i, seen_list[i, q]] = 0
            for q in range(m):
                t = scratch[q]
                seen[i, t] = 1
                seen_list[i, q] = t
            seen_cnt[i] = m

    update_vision.__qualname__ = f"vision_{name}.update_vision"
    # the label names the detect function's own identity (module, name, source), so an
    # engine closing over this update is recompiled when the model's code changes
    return kernel_jit(update_vision, label=f"update_vision[{name}:{getattr(detect, '_MemoMixin__uuid', name)}]")


@kernel_jit
def _build_candidates(i, x, y, reach2, targets, picked, grid_nx, cell, half, cell_start, cell_items, cand, cand_cnt):
    """Robot ``i``'s candidate list: targets not picked within ``sqrt(reach2)`` of (x, y), from the 3 × 3 cells."""
    cx = min(max(int((x + half) / cell), 0), grid_nx - 1)
    cy = min(max(int((y + half) / cell), 0), grid_nx - 1)
    m = 0
    for gx in range(max(cx - 1, 0), min(cx + 2, grid_nx)):
        for gy in range(max(cy - 1, 0), min(cy + 2, grid_nx)):
            c = gx * grid_nx + gy
            for q in range(cell_start[c], cell_start[c + 1]):
                t = cell_items[q]
                if picked[t]:
                    continue
                dx = targets[t, 0] - x
                dy = targets[t, 1] - y
                if dx * dx + dy * dy <= reach2:
                    cand[i, m] = t
                    m += 1
    cand_cnt[i] = m
