"""Experiment ``gains``: the gain search (SPEC §8, the study's Fig. 5a/5b).

Grid: a_m, r_m ∈ {1, 2, 4, 6, 8, 10}; a_d, r_d ∈ {1, 10, 50, 100, 1000} (900 combinations)
× the ten worlds × 30 repetitions × comm {N0-Q1, N100-Q40}; 36 robots (540,000 runs).

Ranking, separately for each comm setting (SPEC §8): in each world, rank the combinations
by mean t_90, 1 = fastest (ties share the mean of their ranks); a combination's score is
the sum of its ranks over the worlds; the lowest score wins. Combinations measured in fewer
worlds are listed after those measured in all; equal scores are ordered by the mean
normalised t_90, then by name. ``normalised`` is the mean t_90 divided by that of
A1m1d-R1m1d (RepAtt with all gains 1, i.e. Random Walk) in the same world and comm.

Figure 5a (N0-Q1) / 5b (N100-Q40): the ``top`` best combinations, bar = mean over worlds of
the normalised t_90, dots = single worlds.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from ..config import format_gains
from ..worlds import WORLDS
from .algorithms import RW_GAINS, display_name
from .base import Experiment, GridPoint, QuickSettings, Resolved
from .configs import point_config
from .figures import legend_outside, mark_bounds, panel_axes, world_dots
from .stats import rank_average
from .tables import CENSORING_NOTE, combine_bounds, NORM_COLUMNS, normalisation_note, TIME_COLUMNS, Part, Table, normalise, time_rows

__all__ = ["EXPERIMENT", "MULTIPLIERS", "DIVISORS", "combinations", "grid", "table", "ranking", "plot"]

#: a_m and r_m values of the search.
MULTIPLIERS = (1, 2, 4, 6, 8, 10)
#: a_d and r_d values of the search.
DIVISORS = (1, 10, 50, 100, 1000)
#: The coarse grid of ``--quick``: contains RW (all 1) and the study's best.
QUICK_MULTIPLIERS = ((1, 4), (1, 4))  # a_m, r_m
QUICK_DIVISORS = ((1, 100), (1, 10))  # a_d, r_d
COMMS = ("n0q1", "n100q40")
KEYS = ("world", "algorithm", "gains")


def combinations(quick: bool = False) -> list[str]:
    """The gain combinations in notation ``A{a_m}m{a_d}d-R{r_m}m{r_d}d``, RW (all 1) first."""
    am: tuple[int, ...]
    rm: tuple[int, ...]
    ad: tuple[int, ...]
    rd: tuple[int, ...]
    if quick:
        (am, rm), (ad, rd) = QUICK_MULTIPLIERS, QUICK_DIVISORS
    else:
        am = rm = MULTIPLIERS
        ad = rd = DIVISORS
    return [format_gains(a_m, a_d, r_m, r_d) for a_m, a_d, r_m, r_d in itertools.product(am, ad, rm, rd)]


def grid(r: Resolved) -> list[GridPoint]:
    return [GridPoint({"world": w, "algorithm": c, "gains": g}, point_config(w, c, r.max_time, gains=g, profile=r.profile).to_dict())
            for w in r.worlds for c in r.algorithms for g in combinations(r.quick)]


def ranking(rows: list[dict], comm: str) -> list[dict]:
    """The ranking of one comm setting from per-world rows that carry ``rank`` (see the module docstring)."""
    combos: dict[str, dict] = {}
    for r in rows:
        if r["algorithm"] != comm:
            continue
        c = combos.setdefault(r["gains"], {"gains": r["gains"], "score": 0.0, "worlds": 0, "_norm": [], "_bounds": []})
        c["score"] += r["rank"]
        c["worlds"] += 1
        if math.isfinite(r["normalised"]):
            c["_norm"].append(r["normalised"])
            c["_bounds"].append(r.get("bound"))
    out = []
    for c in combos.values():
        norm = c.pop("_norm")
        c["mean_normalised"] = float(np.mean(norm)) if norm else math.nan
        c["bound"] = combine_bounds(c.pop("_bounds"))
        out.append(c)
    out.sort(key=lambda c: (-c["worlds"], c["score"],
                            c["mean_normalised"] if math.isfinite(c["mean_normalised"]) else math.inf, c["gains"]))
    return [{"algorithm": comm, "rank": i + 1, **c} for i, c in enumerate(out)]


def table(runs) -> Table:
    rows = normalise(time_rows(runs, KEYS, "gains"),
                     lambda row: {"world": row["world"], "algorithm": row["algorithm"], "gains": RW_GAINS}, KEYS)
    for (world, comm) in dict.fromkeys((r["world"], r["algorithm"]) for r in rows):
        block = [r for r in rows if r["world"] == world and r["algorithm"] == comm]
        for r, rank in zip(block, rank_average([r["mean_t90"] for r in block])):
            r["rank"] = float(rank)
    comms = list(dict.fromkeys(r["algorithm"] for r in rows))
    parts = [Part("per_world", KEYS + TIME_COLUMNS + NORM_COLUMNS + ("rank",), tuple(rows),
                  "per world, comm and gains (rank 1 = fastest in that world)", text_rows=0)]
    for comm in comms:
        parts.append(Part(f"ranking_{comm}", ("algorithm", "rank", "gains", "score", "worlds", "mean_normalised", "bound"),
                          tuple(ranking(rows, comm)), f"gain ranking, {display_name(comm)}: score = sum of per-world ranks",
                          text_rows=15))
    return Table("gains", "gains: ranking of the gain combinations (the study's Fig. 5a/5b)", tuple(parts),
                 (CENSORING_NOTE, normalisation_note("A1m1d-R1m1d (all gains 1, i.e. RW) in the same world and comm"),
                  "ties within a world share the mean of their ranks; a censored mean ranks at its lower bound"))


def plot(tab: Table, ax=None, top: int = 10):
    """Fig. 5a/5b: one panel per comm setting, the ``top`` combinations in rank order."""
    rankings = [p for p in tab.parts if p.name.startswith("ranking_")]
    per_world = tab.part("per_world").rows
    fig, axes = panel_axes(ax, len(rankings), ncols=1, panel_size=(10.5, 3.8))
    for axis, part, letter in zip(axes, rankings, "abcdefgh"):
        best = part.rows[:top]
        x = np.arange(len(best), dtype=float)
        bars = axis.bar(x, np.nan_to_num([r["mean_normalised"] for r in best], nan=0.0), 0.6,
                        label=f"bar: mean over worlds ({display_name(part.rows[0]['algorithm'])})")
        censored = mark_bounds(bars, [r.get("bound") for r in best])
        world_dots(axis, x, [[w for w in per_world if w["algorithm"] == r["algorithm"] and w["gains"] == r["gains"]]
                             for r in best])
        axis.set_xticks(x, [f"{r['gains']}\n({r['score']:g})" for r in best], rotation=45, ha="right", fontsize="x-small")
        axis.axhline(1.0, color="0.4", lw=0.8, ls="--")
        axis.set_ylabel("t_90 / t_90 of RW")
        axis.set_title(f"Fig. 5{letter}: best gains, {display_name(part.rows[0]['algorithm'])} (score in brackets)")
        legend_outside(axis, censored=censored)
    return fig


EXPERIMENT = Experiment(
    name="gains",
    title="gain search: 900 combinations x 10 worlds x {N0-Q1, N100-Q40}",
    figure="5a/5b",
    grid=grid,
    table=table,
    plot=plot,
    worlds=tuple(WORLDS),
    algorithms=COMMS,
    quick=QuickSettings(reps=3, max_time=3000.0, worlds=("One50m", "Two50m", "Uniform50m"),
                        note="16 combinations (a_m, r_m in {1, 4}; a_d in {1, 100}; r_d in {1, 10})"),
)
