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
from .claims import Claim, per_world_values
from .configs import world_algorithm_grid
from .figures import grouped_bars, panel_axes
from .tables import CENSORING_NOTE, NORM_COLUMNS, normalisation_note, TIME_COLUMNS, Part, Table, normalise, time_rows

__all__ = ["EXPERIMENT", "table", "plot"]

KEYS = ("world", "algorithm")


def table(runs) -> Table:
    """Per world and algorithm: time summary, normalised by RW in the same world."""
    rows = normalise(time_rows(runs, KEYS, "foraging"), lambda row: {"world": row["world"], "algorithm": "rw"}, KEYS)
    return Table("foraging", "foraging: t_90 per world and algorithm, normalised by RW (SPEC §8, Fig. 6)",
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
               [cell.get((w, a), {}).get("norm_ci_high", nan) for w in worlds]) for a in algorithms]
    fig, (axis,) = panel_axes(ax, 1, panel_size=(max(6.0, 0.9 * len(worlds) + 2), 4.0))
    grouped_bars(axis, worlds, series)
    axis.set_ylabel("t_90 / t_90 of RW")
    axis.set_title("Fig. 6: foraging time by world, normalised by RW (95 % CI)")
    axis.legend(fontsize="small")
    return fig


def _faster_than_rw(tab: Table) -> Claim:
    vals = {a: per_world_values(tab, "per_world", a, "normalised") for a in ("n0q1", "n100q40")}
    measured = {a: v for a, v in vals.items() if v}
    if not measured:
        return Claim.unmeasured("RepAtt (N0-Q1 and N100-Q40) is faster than RW in every world")
    held = all(x < 1.0 for v in measured.values() for x in v.values())
    text = "; ".join(f"{display_name(a)}: t_90/RW from {min(v.values()):.3f} to {max(v.values()):.3f} "
                     f"over {len(v)} worlds" for a, v in measured.items())
    return Claim("RepAtt (N0-Q1 and N100-Q40) is faster than RW in every world", held, text)


def _noise_filtered_close(tab: Table, tolerance: float = 0.10) -> Claim:
    statement = f"N100-Q40 performs close to N0-Q1 (mean t_90 within {tolerance:.0%} in every world)"
    a = per_world_values(tab, "per_world", "n100q40", "mean_t90")
    b = per_world_values(tab, "per_world", "n0q1", "mean_t90")
    common = sorted(set(a) & set(b))
    if not common:
        return Claim.unmeasured(statement)
    ratios = [a[w] / b[w] for w in common]
    held = all(abs(q - 1.0) <= tolerance for q in ratios)
    return Claim(statement, held, f"t_90(N100-Q40)/t_90(N0-Q1) from {min(ratios):.3f} to {max(ratios):.3f} "
                                  f"over {len(common)} worlds")


def _alns_fastest(tab: Table) -> Claim:
    statement = "ALNS (centralised plan) is the fastest in every world"
    rows = tab.part("per_world").rows
    alns = per_world_values(tab, "per_world", "alns", "mean_t90")
    if not alns:
        return Claim.unmeasured(statement)
    wins = [w for w in alns if all(alns[w] <= r["mean_t90"] for r in rows if r["world"] == w)]
    return Claim(statement, len(wins) == len(alns), f"ALNS fastest in {len(wins)} of {len(alns)} worlds")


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
    claims=(_faster_than_rw, _noise_filtered_close, _alns_fastest),
)
