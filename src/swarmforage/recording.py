"""Snapshots of a run taken every ``record_every`` simulated seconds (filled by :func:`swarmforage.simulate`).

Shapes: ``F`` frames, ``n`` robots, ``T`` targets.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .config import SimConfig

__all__ = ["Recording"]


@dataclass(frozen=True, eq=False)
class Recording:
    times: np.ndarray  # (F,) s
    pos: np.ndarray  # (F, n, 2) m
    heading: np.ndarray  # (F, n) rad
    state: np.ndarray  # (F, n) int8, codes of result.STATE_NAMES
    carried: np.ndarray  # (F, n) int16, targets carried
    broadcast: np.ndarray  # (F, n) int8: 0 silent, 1 repulsion, 2 attraction
    picked: np.ndarray  # (F, T) bool
    targets: np.ndarray  # (T, 2) m
    arena_side: float  # m
    nest_radius: float  # m
    robot_radius: float  # m
    config: SimConfig
    seed: int
