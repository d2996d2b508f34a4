"""Experiment ``scalability``: efficiency against swarm size (SPEC §6 and §8, the study's Fig. 8).

Grid: n ∈ {1, 9, 16, 25, 36, 49, 64, 81, 100} robots × RW, N0-Q1, N100-Q40 × the ten worlds ×
30 repetitions. With ``tp = 180`` targets and ``t_tp`` the time of the tp-th pick (read from
each run's pick times; a run that picked fewer is censored and enters at its time limit)::

    E_n = tp / (n · t̄_tp)          efficiency of n robots (targets per robot-second)
    E_r = E_n / E_1 = t̄_tp(1) / (n · t̄_tp(n))     relative efficiency (1 = linear speed-up)

with ``t̄_tp`` the mean over repetitions. The 95 % CI of ``t̄_tp`` (t-based, :mod:`.stats`)
maps through the decreasing function ``t ↦ tp/(n·t)`` to the CI of ``E_n``, and that,
divided by ``E_1`` (treated as a constant), to the CI of ``E_r``.

Figure 8: per world, ``E_r`` against n, one line per algorithm with its 95 % CI.
"""

from __future__ import annotations

import math

import numpy as np

from ..worlds import WORLDS
from .algorithms import display_name
from .base import Experiment, GridPoint, QuickSettings, Resolved
from .claims import Claim
from .configs import point_config
from .figures import panel_axes
from .stats import spearman, summarise_times
from .tables import CENSORING_NOTE, Part, Table, check_one_config, group_runs

__all__ = ["EXPERIMENT", "SIZES", "TP", "grid", "table", "plot", "pick_time"]

#: Swarm sizes of the study.
SIZES = (1, 9, 16, 25, 36, 49, 64, 81, 100)
QUICK_SIZES = (1, 4, 9, 16, 36)
#: Targets whose collection defines the efficiency.
TP = 180
ALGORITHMS = ("rw", "n0q1", "n100q40")
KEYS = ("world", "algorithm", "n_robots")


def grid(r: Resolved) -> list[GridPoint]:
    sizes = QUICK_SIZES if r.quick else SIZES
    return [GridPoint({"world": w, "algorithm": a, "n_robots": n},
                      point_config(w, a, r.max_time, swarm={"n_robots": n}).to_dict())
            for w in r.worlds for a in r.algorithms for n in sizes]


def pick_time(result: dict, tp: int = TP) -> float | None:
    """Time (s) of the tp-th pick of a stored result, ``None`` if fewer were picked."""
    times = sorted(t for t in result["pick_times"] if t is not None)
    return float(times[tp - 1]) if len(times) >= tp else None


def _efficiency(n: int, mean: float, low: float, high: float) -> tuple[float, float, float]:
    """``E_n = tp/(n·t̄)`` and its CI from the CI ``[low, high]`` of t̄ (s)."""
    def e(t):
        return TP / (n * t) if t > 0 else math.inf

    return e(mean), (e(high) if math.isfinite(high) else math.nan), (e(low) if math.isfinite(low) else math.nan)


def table(runs) -> Table:
    groups = group_runs(runs, KEYS)
    check_one_config(groups, "scalability")
    rows = []
    for labels, rs in groups:
        times, cens = [], []
        for r in rs:
            t = pick_time(r.result)
            times.append(t if t is not None else r.t_end)
            cens.append(t is None)
        s = summarise_times(times, cens)
        e_n, e_lo, e_hi = _efficiency(labels["n_robots"], s.mean, s.low, s.high)
        rows.append({**labels, "runs": s.runs, "censored": s.censored, "mean_t_tp": s.mean, "ci_low": s.low,
                     "ci_high": s.high, "E_n": e_n, "E_n_low": e_lo, "E_n_high": e_hi})
    single = {(r["world"], r["algorithm"]): r["E_n"] for r in rows if r["n_robots"] == 1}
    for r in rows:
        e1 = single.get((r["world"], r["algorithm"]), math.nan)
        for src, dst in (("E_n", "E_r"), ("E_n_low", "E_r_low"), ("E_n_high", "E_r_high")):
            r[dst] = r[src] / e1 if math.isfinite(e1) and e1 > 0 else math.nan
    columns = KEYS + ("runs", "censored", "mean_t_tp", "ci_low", "ci_high", "E_n", "E_r", "E_r_low", "E_r_high")
    return Table("scalability", f"scalability: relative efficiency E_r = E_n / E_1, E_n = tp/(n t_tp), tp = {TP} "
                                "(SPEC §6, Fig. 8)",
                 (Part("efficiency", columns, tuple(rows), "per world, algorithm and swarm size"),),
                 (CENSORING_NOTE.replace("t_90", f"the {TP}th pick") +
                  "; for E_n that makes the value an upper bound",
                  "E_n CI = tp/(n t) over the t-based 95 % CI of the mean t_tp; E_r CI = E_n CI / E_1 "
                  "(E_1's own error not propagated)"))


def plot(tab: Table, ax=None):
    """Fig. 8: one panel per world, ``E_r`` against n per algorithm with 95 % CI bars."""
    rows = tab.part("efficiency").rows
    worlds = list(dict.fromkeys(r["world"] for r in rows))
    fig, axes = panel_axes(ax, len(worlds), ncols=min(3, max(1, len(worlds))))
    for axis, w in zip(axes, worlds):
        for a in dict.fromkeys(r["algorithm"] for r in rows if r["world"] == w):
            sel = [r for r in rows if r["world"] == w and r["algorithm"] == a]
            n = np.array([r["n_robots"] for r in sel], dtype=float)
            y = np.array([r["E_r"] for r in sel], dtype=float)
            lo = np.array([r["E_r_low"] for r in sel], dtype=float)
            hi = np.array([r["E_r_high"] for r in sel], dtype=float)
            err = np.vstack([np.nan_to_num(y - lo, nan=0.0, posinf=0.0), np.nan_to_num(hi - y, nan=0.0, posinf=0.0)])
            axis.errorbar(n, y, yerr=np.clip(err, 0.0, None), marker="o", ms=3, capsize=2, label=display_name(a))
        axis.axhline(1.0, color="0.4", lw=0.8, ls="--")
        axis.set_xlabel("swarm size n")
        axis.set_ylabel("E_r = E_n / E_1")
        axis.set_title(f"Fig. 8: {w}")
        axis.legend(fontsize="small")
    return fig


def _efficiency_falls(tab: Table) -> Claim:
    statement = ("Relative efficiency E_r falls as the swarm grows (over the sizes n > 1; E_1 = 1 is the reference), "
                 "for every algorithm")
    rows = [r for r in tab.part("efficiency").rows if math.isfinite(r["E_r"]) and r["n_robots"] > 1]
    corr, last = {}, {}
    for a in dict.fromkeys(r["algorithm"] for r in rows):
        sel = sorted((r for r in rows if r["algorithm"] == a), key=lambda r: r["n_robots"])
        corr[a] = spearman([r["n_robots"] for r in sel], [r["E_r"] for r in sel])
        last[a] = sel[-1]
    if not corr or not all(math.isfinite(c) for c in corr.values()):
        return Claim.unmeasured(statement, "not measured (needs E_r at three or more swarm sizes above 1)")
    return Claim(statement, all(c < 0 for c in corr.values()),
                 "Spearman correlation of E_r with n: " +
                 ", ".join(f"{display_name(a)} {c:+.2f} (E_r = {last[a]['E_r']:.2f} at n = {last[a]['n_robots']})"
                           for a, c in corr.items()))


EXPERIMENT = Experiment(
    name="scalability",
    title="scalability: relative efficiency against swarm size",
    figure="8",
    grid=grid,
    table=table,
    plot=plot,
    worlds=tuple(WORLDS),
    algorithms=ALGORITHMS,
    quick=QuickSettings(reps=4, worlds=("One50m",),
                        note=f"swarm sizes {', '.join(map(str, QUICK_SIZES))}; 1 world (One50m)"),
    needs_results=True,
    claims=(_efficiency_falls,),
)
