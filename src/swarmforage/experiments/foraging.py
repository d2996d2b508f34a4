"""Experiment ``foraging``: the main comparison (SPEC §8, the study's Fig. 6).

Grid: algorithms RW, N0-Q1, N100-Q40 (RepAtt A4m100d-R1m10d) and ALNS × the ten worlds ×
30 repetitions, 36 robots. Table: per world and algorithm, runs, censored, mean t_90 (s)
with its 95 % CI, and the mean normalised by RW in the same world::

    normalised(world, alg) = mean t_90(world, alg) / mean t_90(world, RW)

Figure 6: per world, one bar per algorithm of the normalised t_90 with its 95 % CI.
"""

from __future__ import annotations

from ..worlds import WORLDS
from .algorithms import STUDY_ALGORITHMS, display_name
from .base import Experiment, QuickSettings
from .configs import world_algorithm_grid
from .figures import grouped_bars, legend_outside, panel_axes
from .tables import CENSORING_NOTE, NORM_COLUMNS, normalisation_note, TIME_COLUMNS, Part, Table, normalise, time_rows

__all__ = ["EXPERIMENT", "table", "plot"]

KEYS = ("world", "algorithm")


def table(runs) -> Table:
    """Per world and algorithm: time summary, normalised by RW in the same world."""
    rows = normalise(time_rows(runs, KEYS, "foraging"), lambda row: {"world": row["world"], "algorithm": "rw"}, KEYS)
    return Table("foraging", "foraging: t_90 per world and algorithm, normalised by RW (the study's Fig. 6)",
                 (Part("per_world", KEYS + TIME_COLUMNS + NORM_COLUMNS, tuple(rows), "per world and algorithm"),),
                 (CENSORING_NOTE, normalisation_note("RW in the same world")))


def plot(tab: Table, ax=None):
    """Fig. 6: grouped bars, x = world, one bar per algorithm (normalised t_90 ± 95 % CI)."""
    rows = tab.part("per_world").rows
    worlds = list(dict.fromkeys(r["world"] for r in rows))
    algorithms = list(dict.fromkeys(r["algorithm"] for r in rows))
    cell = {(r["world"], r["algorithm"]): r for r in rows}
    nan = float("nan")
    series = [(display_name(a), [cell.get((w, a), {}).get("normalised", nan) for w in worlds],
               [cell.get((w, a), {}).get("norm_ci_low", nan) for w in worlds],
               [cell.get((w, a), {}).get("norm_ci_high", nan) for w in worlds],
               [cell.get((w, a), {}).get("bound") for w in worlds]) for a in algorithms]
    fig, (axis,) = panel_axes(ax, 1, panel_size=(max(6.0, 0.9 * len(worlds) + 2) + 2.5, 4.0))
    bounds = grouped_bars(axis, worlds, series)
    axis.set_ylabel("t_90 / t_90 of RW")
    axis.set_title("Fig. 6: foraging time by world, normalised by RW (95 % CI)")
    legend_outside(axis, censored=bounds)
    return fig


EXPERIMENT = Experiment(
    name="foraging",
    title="main comparison: RW, N0-Q1, N100-Q40, ALNS over the ten worlds",
    figure="6",
    grid=world_algorithm_grid,
    table=table,
    plot=plot,
    worlds=tuple(WORLDS),
    algorithms=STUDY_ALGORITHMS,
    quick=QuickSettings(reps=5, max_time=4000.0),
)
