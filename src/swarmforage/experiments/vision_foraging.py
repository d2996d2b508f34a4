"""Experiment ``vision-foraging``: foraging with imperfect vision (SPEC §8, the study's Fig. 10/11).

Grid: P_s2s × P_u2s over {0.001, 0.01, 0.1, 0.2, …, 0.9, 0.99, 0.999, 1.0} (14 × 14) ×
vision at 40, 4 and 1 Hz × worlds One50m, One100m, Uniform50m, Uniform100m × RW, N0-Q1,
N100-Q40 × 30 repetitions, 36 robots. Each point's long-run detection probability is
``P_s = P_u2s / (P_u2s + 1 − P_s2s)`` (SPEC §3; 1 for the always-seen chain). Table: the
time summary per point, normalised by RW with perfect vision (P_s2s = P_u2s = 1) at 40 Hz in
the same world::

    normalised = mean t_90(point) / mean t_90(world, RW, P_s2s = P_u2s = 1, 40 Hz)

Figures 10/11: one panel per (rate, world), normalised t_90 against P_s, one marker series
per algorithm (points sorted by P_s).
"""

from __future__ import annotations

from ..models.vision import stationary_p_s
from .algorithms import display_name
from .base import Experiment, GridPoint, QuickSettings, Resolved
from .configs import point_config
from .figures import legend_outside, panel_axes
from .tables import CENSORING_NOTE, NORM_COLUMNS, normalisation_note, TIME_COLUMNS, Part, Table, normalise, time_rows

__all__ = ["EXPERIMENT", "PROBABILITIES", "RATES_HZ", "WORLDS", "grid", "table", "plot"]

#: The 14 values of P_s2s and of P_u2s.
PROBABILITIES = (0.001, 0.01, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.99, 0.999, 1.0)
QUICK_PROBABILITIES = (0.1, 0.9, 1.0)
#: Vision update rates (Hz).
RATES_HZ = (40.0, 4.0, 1.0)
QUICK_RATES_HZ = (40.0, 1.0)
WORLDS = ("One50m", "One100m", "Uniform50m", "Uniform100m")
ALGORITHMS = ("rw", "n0q1", "n100q40")
KEYS = ("world", "algorithm", "rate_hz", "p_s2s", "p_u2s")
#: The reference of the normalisation: RW with perfect vision at 40 Hz.
REFERENCE = {"algorithm": "rw", "rate_hz": 40.0, "p_s2s": 1.0, "p_u2s": 1.0}


def grid(r: Resolved) -> list[GridPoint]:
    probs = QUICK_PROBABILITIES if r.quick else PROBABILITIES
    rates = QUICK_RATES_HZ if r.quick else RATES_HZ
    pts = []
    for w in r.worlds:
        for a in r.algorithms:
            for rate in rates:
                for s2s in probs:
                    for u2s in probs:
                        labels = {"world": w, "algorithm": a, "rate_hz": rate, "p_s2s": s2s, "p_u2s": u2s}
                        cfg = point_config(w, a, r.max_time, profile=r.profile,
                                           vision={"p_s2s": s2s, "p_u2s": u2s, "rate_hz": rate})
                        pts.append(GridPoint(labels, cfg.to_dict()))
    if "rw" not in r.algorithms:  # the normalisation needs the reference in every world
        for w in r.worlds:
            pts.append(GridPoint({"world": w, **REFERENCE}, point_config(w, "rw", r.max_time, profile=r.profile).to_dict()))
    return pts


def table(runs) -> Table:
    rows = time_rows(runs, KEYS, "vision-foraging")
    for row in rows:
        row["p_s"] = stationary_p_s(row["p_s2s"], row["p_u2s"])
    rows = normalise(rows, lambda row: {"world": row["world"], **REFERENCE}, KEYS)
    return Table("vision-foraging", "vision-foraging: t_90 against detection probability, normalised by RW with "
                                    "perfect vision at 40 Hz (the study's Fig. 10/11)",
                 (Part("per_point", KEYS + ("p_s",) + TIME_COLUMNS + NORM_COLUMNS, tuple(rows),
                       "per world, algorithm, vision rate and chain", text_rows=60),),
                 (CENSORING_NOTE, normalisation_note("RW with perfect vision at 40 Hz in the same world"),
                  "P_s = P_u2s / (P_u2s + 1 - P_s2s), the chain's stationary detection probability"))


def plot(tab: Table, ax=None):
    """Fig. 10/11: panels rows = vision rates, columns = worlds; normalised t_90 against P_s."""
    rows = tab.part("per_point").rows
    rates = sorted(dict.fromkeys(r["rate_hz"] for r in rows), reverse=True)
    worlds = list(dict.fromkeys(r["world"] for r in rows))
    fig, axes = panel_axes(ax, len(rates) * len(worlds), ncols=max(1, len(worlds)), panel_size=(4.8, 3.4))
    colours = {a: f"C{k}" for k, a in enumerate(dict.fromkeys(r["algorithm"] for r in rows))}
    censored = False
    for i, rate in enumerate(rates):
        for j, w in enumerate(worlds):
            axis = axes[i * len(worlds) + j]
            for a, colour in colours.items():
                sel = sorted((r for r in rows if r["world"] == w and r["rate_hz"] == rate and r["algorithm"] == a),
                             key=lambda r: (r["p_s"], r["p_s2s"], r["p_u2s"]))
                if not sel:
                    continue
                axis.plot([r["p_s"] for r in sel], [r["normalised"] for r in sel], ls="none", marker="o", ms=3.5,
                          alpha=0.8, color=colour, label=display_name(a))
                bounded = [r for r in sel if r.get("bound") is not None]
                if bounded:  # white-filled over the dot: hollow
                    censored = True
                    axis.plot([r["p_s"] for r in bounded], [r["normalised"] for r in bounded], ls="none", marker="o",
                              ms=5, markerfacecolor="white", color=colour, gid=f"bound:{a}", label="_bound")
            axis.axhline(1.0, color="0.4", lw=0.8, ls="--")
            axis.set_xlabel("P_s")
            axis.set_ylabel("t_90 / t_90 of RW\n(perfect vision, 40 Hz)")
            axis.set_title(f"{w}, vision {rate:g} Hz", fontsize="medium")
    legend_outside(axes[len(worlds) - 1], fontsize="x-small", censored=censored)
    # a short title that fits one panel's width: the clipped one named the figure twice
    fig.suptitle("Fig. 10/11: t_90 against detection probability P_s", fontsize="medium")
    return fig


EXPERIMENT = Experiment(
    name="vision-foraging",
    title="imperfect vision: 14 x 14 chains x 3 rates x 4 worlds x RW, N0-Q1, N100-Q40",
    figure="10/11",
    grid=grid,
    table=table,
    plot=plot,
    worlds=WORLDS,
    algorithms=ALGORITHMS,
    quick=QuickSettings(reps=3, max_time=2000.0, worlds=("One50m",),
                        note="P_s2s, P_u2s in {0.1, 0.9, 1.0}; rates 40 and 1 Hz; 1 world (One50m)"),
)
