"""Experiment ``robustness``: spread of foraging time over the worlds (SPEC §8, the study's Fig. 7).

It is computed from the runs of :mod:`.foraging` (same grid, same seeds, same store rows:
running it runs, or reuses, the foraging runs). Per algorithm ``a``::

    best(a)        = the world with the smallest mean t_90 of a
    normalised(w)  = mean t_90(w, a) / mean t_90(best(a), a)
    variability(a) = max_w mean t_90(w, a) / min_w mean t_90(w, a)

Figure 7: per algorithm, one box per world of the per-run t_90 divided by the mean t_90 of
the algorithm's best world.
"""

from __future__ import annotations

import math

import numpy as np

from .algorithms import display_name
from .base import Experiment
from .figures import legend_outside, panel_axes

#: Legend text of the censored runs drawn over the boxes.
CENSORED_RUNS = "hollow: censored run (at its time limit, a lower bound)"
from .foraging import EXPERIMENT as FORAGING
from .stats import ratio_ci
from .tables import (CENSORING_NOTE, NORM_COLUMNS, TIME_COLUMNS, Part, Table, group_runs, normalise, ratio_bound,
                     row_summary, time_rows)

__all__ = ["EXPERIMENT", "table", "plot"]

KEYS = ("algorithm", "world")  # grouped per algorithm, worlds in order


def table(runs) -> Table:
    rows = time_rows(runs, KEYS, "robustness")
    best: dict[str, dict] = {}
    for r in rows:
        if math.isfinite(r["mean_t90"]) and (r["algorithm"] not in best or r["mean_t90"] < best[r["algorithm"]]["mean_t90"]):
            best[r["algorithm"]] = r
    rows = normalise(rows, lambda row: ({"world": best[row["algorithm"]]["world"], "algorithm": row["algorithm"]}
                                        if row["algorithm"] in best else None), KEYS)
    variability = []
    for a, b in best.items():
        means = [r for r in rows if r["algorithm"] == a and math.isfinite(r["mean_t90"])]
        worst = max(means, key=lambda r: r["mean_t90"])
        _, low, high = ratio_ci(row_summary(worst), row_summary(b))
        variability.append({"algorithm": a, "best_world": b["world"], "best_mean_t90": b["mean_t90"],
                            "worst_world": worst["world"], "worst_mean_t90": worst["mean_t90"],
                            "variability": worst["mean_t90"] / b["mean_t90"], "var_ci_low": low, "var_ci_high": high,
                            "bound": ratio_bound(worst["censored"] > 0, b["censored"] > 0), "worlds": len(means)})
    per_run = []
    for labels, rs in group_runs(runs, KEYS):
        ref = best.get(labels["algorithm"])
        for run in rs:
            per_run.append({**labels, "rep": run.rep, "censored": run.censored,
                            "normalised_time": run.time / ref["mean_t90"] if ref and run.time is not None else math.nan})
    return Table("robustness", "robustness: t_90 per world relative to each algorithm's best world (the study's Fig. 7)",
                 (Part("per_world", KEYS + TIME_COLUMNS + NORM_COLUMNS, tuple(rows),
                       "per algorithm and world, normalised by the algorithm's best world"),
                  Part("variability", ("algorithm", "best_world", "best_mean_t90", "worst_world", "worst_mean_t90",
                                       "variability", "var_ci_low", "var_ci_high", "bound", "worlds"), tuple(variability),
                       "variability = largest / smallest mean t_90 over worlds (delta-method 95 % CI)"),
                  Part("runs", ("algorithm", "world", "rep", "censored", "normalised_time"), tuple(per_run),
                       "per run: t_90 / mean t_90 of the algorithm's best world", text_rows=0)),
                 (CENSORING_NOTE,
                  "normalised = mean t_90 / mean t_90 of the same algorithm's best world (CI bounds over the same mean)"))


def plot(tab: Table, ax=None):
    """Fig. 7: one panel per algorithm, one box per world (per-run t_90 / best world's mean)."""
    runs = tab.part("runs").rows
    algorithms = list(dict.fromkeys(r["algorithm"] for r in runs))
    fig, axes = panel_axes(ax, len(algorithms), ncols=min(2, max(1, len(algorithms))), panel_size=(6.0, 3.6))
    any_cens = {a: False for a in algorithms}
    for axis, a in zip(axes, algorithms):
        worlds = list(dict.fromkeys(r["world"] for r in runs if r["algorithm"] == a))
        data = [[r["normalised_time"] for r in runs if r["algorithm"] == a and r["world"] == w] for w in worlds]
        parts = axis.boxplot(data, tick_labels=worlds, flierprops={"markersize": 3})
        for w, line in zip(worlds, parts["medians"]):
            line.set_gid(f"median:{a}:{w}")
        for k, w in enumerate(worlds, start=1):  # censored runs sit at their time limit: hollow, so they are seen
            ys = [r["normalised_time"] for r in runs if r["algorithm"] == a and r["world"] == w and r["censored"]]
            if ys:
                axis.plot(np.full(len(ys), k, dtype=float), ys, ls="none", marker="o", ms=5, markerfacecolor="none",
                          color="tab:red", gid=f"censored:{a}:{w}", label=None if any_cens[a] else CENSORED_RUNS)
                any_cens[a] = True
        if any_cens[a]:
            legend_outside(axis, fontsize="x-small")
        axis.tick_params(axis="x", labelrotation=45)
        axis.axhline(1.0, color="0.4", lw=0.8, ls="--")
        axis.set_ylabel("t_90 / mean t_90 of best world")
        axis.set_title(f"Fig. 7: {display_name(a)}")
    return fig


EXPERIMENT = Experiment(
    name="robustness",
    title="robustness: each algorithm's mean t_90 per world relative to its best world (from the foraging runs)",
    figure="7",
    grid=FORAGING.grid,
    table=table,
    plot=plot,
    worlds=FORAGING.worlds,
    algorithms=FORAGING.algorithms,
    quick=FORAGING.quick,
    runs_of="foraging",
)
