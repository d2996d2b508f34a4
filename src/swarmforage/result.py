"""The record of one finished simulation (SPEC §6)."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from .config import SimConfig
from .modes import SIGNAL_NAMES, STATE_NAMES

__all__ = ["RunResult", "STATE_NAMES", "SIGNAL_NAMES", "result_row", "config_columns"]

# STATE_NAMES (columns of time_in_state) and SIGNAL_NAMES (columns of broadcast_time) live in .modes.


@dataclass(frozen=True, eq=False)
class RunResult:
    """Outcome of ``simulate(config, seed)``.

    Times are simulated seconds. ``pick_times[k]`` is when target ``k`` was grabbed (NaN if
    never); ``t_90`` is the run's time metric, the time of the stopping pick — the
    ``ceil(stop_fraction·T)``-th, so the ``ceil(0.9·T)``-th for the study's 0.9 — (``None``
    if the run ended before it, which is then ``censored``); :attr:`time_metric` names it
    (``t_90``, or e.g. ``t_50`` for ``stop_fraction = 0.5``). The field keeps its name so
    that every stored result and table reads the same; a finished run always has it.
    """

    t_90: float | None
    t_end: float  # s, simulated time when the run stopped
    censored: bool
    picked: int
    delivered: int
    pick_times: np.ndarray  # (T,) s, NaN = not picked
    picked_by: np.ndarray  # (T,) robot index, -1 = not picked
    robot_distance: np.ndarray  # (n,) m driven
    robot_picks: np.ndarray  # (n,) targets grabbed
    time_in_state: np.ndarray  # (n, 6) s, columns STATE_NAMES
    broadcast_time: np.ndarray  # (n, 2) s, columns SIGNAL_NAMES
    steps: int
    seed: int
    config: SimConfig
    version: str
    recording: Any = field(default=None, repr=False)  # swarmforage.recording.Recording or None
    collected: Any = field(default=None, repr=False)  # pandas DataFrame of per-step data (swarmforage.collect) or None

    @property
    def time_metric(self) -> str:
        """Name of what :attr:`t_90` holds: ``t_90`` for ``stop_fraction = 0.9``, else e.g. ``t_50``."""
        return self.config.run.metric_name

    @property
    def state_time(self) -> dict[str, np.ndarray]:
        """:attr:`time_in_state` labelled: ``{"searching": (n,) s, "acquiring": …, …}`` by :data:`STATE_NAMES`."""
        return {name: self.time_in_state[:, k] for k, name in enumerate(STATE_NAMES)}

    @property
    def signal_time(self) -> dict[str, np.ndarray]:
        """:attr:`broadcast_time` labelled: ``{"repulsion": (n,) s, "attraction": (n,) s}``."""
        return {name: self.broadcast_time[:, k] for k, name in enumerate(SIGNAL_NAMES)}

    def to_row(self) -> dict[str, Any]:
        """One flat row (metrics, per-robot means, ``section.field`` config columns), as in
        :func:`swarmforage.sweep` DataFrames (:func:`result_row`)."""
        return result_row(self.to_dict())

    def __repr__(self) -> str:
        t = "None" if self.t_90 is None else f"{self.t_90:g}"
        return (f"RunResult({self.time_metric}={t} s, censored={self.censored}, picked={self.picked}/"
                f"{len(self.pick_times)}, delivered={self.delivered}, t_end={self.t_end:g} s, steps={self.steps}, "
                f"seed={self.seed}, {self.config.world.name}, {self.config.label}, n={len(self.robot_distance)})")

    def time_to_pick(self, count: int) -> float | None:
        """Time (s) of the ``count``-th pick, or ``None`` if fewer were picked."""
        t = np.sort(self.pick_times[np.isfinite(self.pick_times)])
        return float(t[count - 1]) if 0 < count <= len(t) else None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (NaN pick times become ``null``); the recording is not included."""
        def flist(a):
            return [None if not math.isfinite(x) else float(x) for x in np.asarray(a, dtype=float).ravel()]

        return {
            "t_90": self.t_90,
            "t_end": self.t_end,
            "censored": self.censored,
            "picked": self.picked,
            "delivered": self.delivered,
            "pick_times": flist(self.pick_times),
            "picked_by": [int(x) for x in self.picked_by],
            "robot_distance": flist(self.robot_distance),
            "robot_picks": [int(x) for x in self.robot_picks],
            "time_in_state": {name: flist(self.time_in_state[:, k]) for k, name in enumerate(STATE_NAMES)},
            "broadcast_time": {name: flist(self.broadcast_time[:, k]) for k, name in enumerate(SIGNAL_NAMES)},
            "steps": self.steps,
            "seed": self.seed,
            "version": self.version,
            "config": self.config.to_dict(),
        }

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))

    def _repr_html_(self) -> str | None:
        """In a notebook, the run's player when it has a recording (``None``: plain repr)."""
        return None if self.recording is None else self.recording._repr_html_()

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "RunResult":
        """Inverse of :meth:`to_dict`."""
        def farr(v):
            return np.array([np.nan if x is None else x for x in v], dtype=float)

        tis = np.column_stack([farr(d["time_in_state"][name]) for name in STATE_NAMES])
        bt = np.column_stack([farr(d["broadcast_time"][name]) for name in SIGNAL_NAMES])
        return cls(
            t_90=d["t_90"], t_end=d["t_end"], censored=d["censored"], picked=d["picked"],
            delivered=d["delivered"], pick_times=farr(d["pick_times"]),
            picked_by=np.array(d["picked_by"], dtype=np.int64), robot_distance=farr(d["robot_distance"]),
            robot_picks=np.array(d["robot_picks"], dtype=np.int64), time_in_state=tis, broadcast_time=bt,
            steps=d["steps"], seed=d["seed"], config=SimConfig.from_dict(d["config"]), version=d["version"],
        )


#: The scalar fields of a result dict that are columns of a row as they are.
_SCALARS = ("t_90", "t_end", "censored", "picked", "delivered", "steps", "seed")


def _mean(values) -> float:
    vals = [v for v in values if v is not None and math.isfinite(v)]
    return sum(vals) / len(vals) if vals else math.nan


def config_columns(config: Mapping[str, Any]) -> dict[str, Any]:
    """A config dict (:meth:`SimConfig.to_dict`) as ``section.field`` columns, lists left out."""
    out: dict[str, Any] = {"profile": config.get("profile")}
    for section, values in config.items():
        if isinstance(values, dict):
            for name, value in values.items():
                if not isinstance(value, (list, tuple, dict)):
                    out[f"{section}.{name}"] = value
    return out


def result_row(result: Mapping[str, Any]) -> dict[str, Any]:
    """One flat row of a result dict (:meth:`RunResult.to_dict`): metrics, then config columns.

    The per-robot arrays are summarised as means over robots: ``distance_m`` (m), ``time_{state}_s``
    per :data:`~swarmforage.modes.STATE_NAMES` and ``broadcast_{signal}_s`` per
    :data:`~swarmforage.modes.SIGNAL_NAMES` (s); the rows of :func:`swarmforage.sweep` DataFrames.
    """
    row: dict[str, Any] = {k: result.get(k) for k in _SCALARS}
    row["t_90"] = math.nan if row["t_90"] is None else float(row["t_90"])
    row["distance_m"] = _mean(result.get("robot_distance") or ())
    for name in STATE_NAMES:
        row[f"time_{name}_s"] = _mean((result.get("time_in_state") or {}).get(name) or ())
    for name in SIGNAL_NAMES:
        row[f"broadcast_{name}_s"] = _mean((result.get("broadcast_time") or {}).get(name) or ())
    row["version"] = result.get("version")
    if "config" in result:
        row.update(config_columns(result["config"]))
    return row
