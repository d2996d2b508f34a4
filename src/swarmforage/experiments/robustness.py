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

from .algorithms import display_name
from .base import Experiment
from .claims import Claim
from .figures import panel_axes
from .foraging import EXPERIMENT as FORAGING
from .tables import (CENSORING_NOTE, NORM_COLUMNS, TIME_COLUMNS, Part, Table, group_runs, normalise,
                     time_rows)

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
        variability.append({"algorithm": a, "best_world": b["world"], "best_mean_t90": b["mean_t90"],
                            "worst_world": worst["world"], "worst_mean_t90": worst["mean_t90"],
                            "variability": worst["mean_t90"] / b["mean_t90"], "worlds": len(means)})
    per_run = []
    for labels, rs in group_runs(runs, KEYS):
        ref = best.get(labels["algorithm"])
        for r in rs:
            per_run.append({**labels, "rep": r.rep, "censored": r.censored,
                            "normalised_time": r.time / ref["mean_t90"] if ref else math.nan})
    return Table("robustness", "robustness: t_90 per world relative to each algorithm's best world (SPEC §8, Fig. 7)",
                 (Part("per_world", KEYS + TIME_COLUMNS + NORM_COLUMNS, tuple(rows),
                       "per algorithm and world, normalised by the algorithm's best world"),
                  Part("variability", ("algorithm", "best_world", "best_mean_t90", "worst_world", "worst_mean_t90",
                                       "variability", "worlds"), tuple(variability),
                       "variability = largest / smallest mean t_90 over worlds"),
                  Part("runs", ("algorithm", "world", "rep", "censored", "normalised_time"), tuple(per_run),
                       "per run: t_90 / mean t_90 of the algorithm's best world", text_rows=0)),
                 (CENSORING_NOTE,
                  "normalised = mean t_90 / mean t_90 of the same algorithm's best world (CI bounds over the same mean)"))


def plot(tab: Table, ax=None):
    """Fig. 7: one panel per algorithm, one box per world (per-run t_90 / best world's mean)."""
    runs = tab.part("runs").rows
    algorithms = list(dict.fromkeys(r["algorithm"] for r in runs))
    fig, axes = panel_axes(ax, len(algorithms), ncols=min(2, max(1, len(algorithms))), panel_size=(6.0, 3.6))
    for axis, a in zip(axes, algorithms):
        worlds = list(dict.fromkeys(r["world"] for r in runs if r["algorithm"] == a))
        data = [[r["normalised_time"] for r in runs if r["algorithm"] == a and r["world"] == w] for w in worlds]
        parts = axis.boxplot(data, tick_labels=worlds)
        for w, line in zip(worlds, parts["medians"]):
            line.set_gid(f"median:{a}:{w}")
        axis.tick_params(axis="x", labelrotation=45)
        axis.axhline(1.0, color="0.4", lw=0.8, ls="--")
        axis.set_ylabel("t_90 / mean t_90 of best world")
        axis.set_title(f"Fig. 7: {display_name(a)}")
    return fig


def _repatt_more_robust(tab: Table) -> Claim:
    statement = "RepAtt (N0-Q1, N100-Q40) varies less over the worlds than RW (smaller largest/smallest mean t_90)"
    v = {r["algorithm"]: r["variability"] for r in tab.part("variability").rows}
    if "rw" not in v or not any(a in v for a in ("n0q1", "n100q40")):
        return Claim.unmeasured(statement)
    others = {a: v[a] for a in ("n0q1", "n100q40") if a in v}
    return Claim(statement, all(x < v["rw"] for x in others.values()),
                 "variability: " + ", ".join(f"{display_name(a)} {x:.2f}" for a, x in {"rw": v["rw"], **others}.items()))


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
    claims=(_repatt_more_robust,),
)
