"""Experiment ``queue``: the size of the average filter under noise (SPEC §8, the study's Fig. 5c).

Grid: N100 with queue Q ∈ {1, 8, 20, 40, 80, 120}, plus N0-Q1 and RW, all RepAtt
A4m100d-R1m10d × the ten worlds × 30 repetitions, 36 robots. Table: per world and
algorithm the time summary normalised by RW in the same world (as :mod:`.foraging`), and
per algorithm the mean of the normalised values over the worlds::

    mean_normalised(alg) = (1/W) Σ_w mean t_90(w, alg) / mean t_90(w, RW)

Figure 5c: one bar per algorithm (mean normalised t_90 over worlds), one dot per world.
"""

from __future__ import annotations

import math

import numpy as np

from ..worlds import WORLDS
from .algorithms import comm_label, display_name
from .base import Experiment, QuickSettings
from .configs import world_algorithm_grid
from .figures import legend_outside, mark_bounds, panel_axes, world_dots
from .tables import CENSORING_NOTE, combine_bounds, NORM_COLUMNS, normalisation_note, TIME_COLUMNS, Part, Table, normalise, time_rows

__all__ = ["EXPERIMENT", "QUEUES", "ALGORITHMS", "table", "plot"]

#: Queue sizes of the noisy (N100) filter.
QUEUES = (1, 8, 20, 40, 80, 120)
#: RW, N0-Q1, then N100-Q{QUEUES}.
ALGORITHMS = ("rw", "n0q1") + tuple(comm_label(1.0, q) for q in QUEUES)
KEYS = ("world", "algorithm")


def table(runs) -> Table:
    rows = normalise(time_rows(runs, KEYS, "queue"), lambda row: {"world": row["world"], "algorithm": "rw"}, KEYS)
    summary = []
    for a in dict.fromkeys(r["algorithm"] for r in rows):
        vals = [r["normalised"] for r in rows if r["algorithm"] == a and math.isfinite(r["normalised"])]
        bound = combine_bounds(r["bound"] for r in rows if r["algorithm"] == a and math.isfinite(r["normalised"]))
        summary.append({"algorithm": a, "worlds": len(vals), "bound": bound,
                        "mean_normalised": float(np.mean(vals)) if vals else math.nan,
                        "min_normalised": float(np.min(vals)) if vals else math.nan,
                        "max_normalised": float(np.max(vals)) if vals else math.nan})
    return Table("queue", "queue: filter size under noise, t_90 normalised by RW (the study's Fig. 5c)",
                 (Part("per_world", KEYS + TIME_COLUMNS + NORM_COLUMNS, tuple(rows), "per world and algorithm"),
                  Part("summary", ("algorithm", "worlds", "mean_normalised", "min_normalised", "max_normalised", "bound"),
                       tuple(summary), "per algorithm, over worlds")),
                 (CENSORING_NOTE, normalisation_note("RW in the same world")))


def plot(tab: Table, ax=None):
    """Fig. 5c: bars = mean over worlds of t_90 / t_90(RW), dots = single worlds."""
    summary = tab.part("summary").rows
    rows = tab.part("per_world").rows
    fig, (axis,) = panel_axes(ax, 1, panel_size=(7.0, 4.0))
    names = [display_name(r["algorithm"]) for r in summary]
    x = np.arange(len(summary), dtype=float)
    bars = axis.bar(x, np.nan_to_num([r["mean_normalised"] for r in summary], nan=0.0), 0.6, color="tab:blue",
                    label="bar: mean over worlds")
    censored = mark_bounds(bars, [r.get("bound") for r in summary])
    world_dots(axis, x, [[r for r in rows if r["algorithm"] == s["algorithm"]] for s in summary])
    axis.set_xticks(x, names, rotation=30, ha="right")
    axis.axhline(1.0, color="0.4", lw=0.8, ls="--")
    axis.set_ylabel("t_90 / t_90 of RW")
    axis.set_title("Fig. 5c: queue size of the average filter (N100)")
    legend_outside(axis, censored=censored)
    return fig


EXPERIMENT = Experiment(
    name="queue",
    title="filter size: N100 with Q in {1, 8, 20, 40, 80, 120}, N0-Q1 and RW",
    figure="5c",
    grid=world_algorithm_grid,
    table=table,
    plot=plot,
    worlds=tuple(WORLDS),
    algorithms=ALGORITHMS,
    quick=QuickSettings(reps=4, max_time=3000.0, worlds=("One50m", "Two50m", "Uniform50m")),
)
