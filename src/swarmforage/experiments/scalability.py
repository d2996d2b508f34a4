"""Experiment ``scalability``: efficiency against swarm size (SPEC §6 and §8, the study's Fig. 8).

Grid: n ∈ {1, 9, 16, 25, 36, 49, 64, 81, 100} robots × RW, N0-Q1, N100-Q40 × the ten worlds ×
30 repetitions. With ``tp = 180`` targets and ``t_tp`` the time of the tp-th pick (read from
each run's pick times; a run that picked fewer is censored and enters at its time limit)::

    E_n = tp / (n · t̄_tp)          efficiency of n robots (targets per robot-second)
    E_r = E_n / E_1 = t̄_tp(1) / (n · t̄_tp(n))     relative efficiency (1 = linear speed-up)

with ``t̄_tp`` the mean over repetitions.

Time limits: a swarm of n robots gets ``max_time(n) = T · max(1, 36/n)`` simulated seconds,
``T`` = ``run.max_time`` (36,000 s) or ``--max-time``. The study's 36,000 s is a limit for 36
robots; one robot needs about 36 times longer for the same 180 targets (E_r ≈ 1 at worst), so
a fixed limit censors the very runs every E_r is divided by (11–20 of 30 single-robot runs in
One50m hit 36,000 s). With ``36/n`` the single robot gets 1,296,000 s; runs still censored are
counted, and any E_r whose reference E_1 includes censored runs is marked as a bound. The 95 % CI of ``t̄_tp`` (t-based, :mod:`.stats`)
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
from .configs import point_config
from .figures import legend_outside, panel_axes
from .stats import ratio_ci, summarise_times
from .tables import Part, Table, check_one_config, group_runs, ratio_bound, result_of

__all__ = ["EXPERIMENT", "SIZES", "TP", "REFERENCE_SIZE", "size_limit", "grid", "table", "plot", "pick_time"]

#: Swarm sizes of the study.
SIZES = (1, 9, 16, 25, 36, 49, 64, 81, 100)
QUICK_SIZES = (1, 4, 9, 16, 36)
#: Targets whose collection defines the efficiency.
TP = 180
#: The swarm size the base time limit is meant for (the study's standard 36 robots).
REFERENCE_SIZE = 36
ALGORITHMS = ("rw", "n0q1", "n100q40")
KEYS = ("world", "algorithm", "n_robots")


def size_limit(n: int, max_time: float) -> float:
    """``max_time(n) = max_time · max(1, 36/n)`` (s): the time limit of a swarm of ``n`` robots (module docstring)."""
    return float(max_time) * max(1.0, REFERENCE_SIZE / n)


def grid(r: Resolved) -> list[GridPoint]:
    sizes = QUICK_SIZES if r.quick else SIZES
    points = []
    for w in r.worlds:
        for a in r.algorithms:
            base = point_config(w, a, r.max_time, profile=r.profile)
            for n in sizes:
                cfg = base.replace(swarm={"n_robots": n}, run={"max_time": size_limit(n, base.run.max_time)})
                points.append(GridPoint({"world": w, "algorithm": a, "n_robots": n}, cfg.to_dict()))
    return points


def pick_time(result: dict, tp: int = TP) -> float | None:
    """Time (s) of the tp-th pick of a stored result, ``None`` if fewer were picked."""
    times = sorted(t for t in result["pick_times"] if t is not None)
    return float(times[tp - 1]) if len(times) >= tp else None


def _efficiency(n: int, mean: float, low: float, high: float) -> tuple[float, float, float]:
    """``E_n = tp/(n·t̄)`` and its CI from the CI ``[low, high]`` of t̄ (s)."""
    def e(t):
        return TP / (n * t) if t > 0 else math.inf

    return e(mean), (e(high) if math.isfinite(high) else math.nan), (e(low) if math.isfinite(low) else math.nan)


def table(runs, limit: float | None = None) -> Table:
    """The Fig. 8 table (module docstring). ``limit`` (s), when given, reads every run as if it had
    been stopped at that time: a run whose tp-th pick comes later is censored at ``limit`` — how a
    fixed time limit for every swarm size (the study's 36,000 s) would give E_1 and every E_r."""
    groups = group_runs(runs, KEYS)
    check_one_config(groups, "scalability")
    rows = []
    summaries = {}
    for labels, rs in groups:
        times, cens = [], []
        for r in rs:
            t = pick_time(result_of(r))
            end = r.t_end
            if limit is not None and (t is None or t > limit):
                t, end = None, (limit if end is None else min(end, limit))
            times.append(t if t is not None else end)
            cens.append(t is None)
        s = summarise_times(times, cens)
        summaries[(labels["world"], labels["algorithm"], labels["n_robots"])] = s
        e_n, e_lo, e_hi = _efficiency(labels["n_robots"], s.mean, s.low, s.high)
        rows.append({**labels, "runs": s.runs, "censored": s.censored, "mean_t_tp": s.mean, "ci_low": s.low,
                     "ci_high": s.high, "E_n": e_n, "E_n_low": e_lo, "E_n_high": e_hi,
                     "E_bound": "<=" if s.censored else None})
    for row in rows:
        s1 = summaries.get((row["world"], row["algorithm"], 1))
        sn = summaries[(row["world"], row["algorithm"], row["n_robots"])]
        if s1 is None:
            row.update({"E_r": math.nan, "E_r_low": math.nan, "E_r_high": math.nan, "E_r_bound": None})
            continue
        n = row["n_robots"]
        ratio, low, high = ratio_ci(s1, sn) if n != 1 else (1.0, 1.0, 1.0)  # E_r = t_1 / (n t_n); E_1 = 1 exactly
        row.update({"E_r": ratio / n, "E_r_low": low / n, "E_r_high": high / n,
                    "E_r_bound": None if n == 1 else ratio_bound(s1.censored > 0, sn.censored > 0)})
    columns = KEYS + ("runs", "censored", "mean_t_tp", "ci_low", "ci_high", "E_n", "E_r", "E_r_low", "E_r_high",
                      "E_r_bound")
    return Table("scalability", f"scalability: relative efficiency E_r = E_n / E_1, E_n = tp/(n t_tp), tp = {TP} "
                                "(the study's Fig. 8)",
                 (Part("efficiency", columns, tuple(rows), "per world, algorithm and swarm size"),),
                 (f"censored runs (fewer than {TP} picks by the time limit) enter means at their time limit, so a "
                  "mean t_tp marked '>=' is a lower bound and its E_n an upper bound ('<='); E_r_bound: '>=' when E_1 "
                  "includes censored runs, '<=' when E_n does, '?' when both do",
                  "time limit of n robots: run.max_time x max(1, 36/n)",
                  "E_n CI = tp/(n t) over the t-based 95 % CI of the mean t_tp; E_r = t_1 / (n t_n) with a delta-method "
                  "95 % CI carrying the errors of both means"))


def plot(tab: Table, ax=None):
    """Fig. 8: one panel per world, ``E_r`` against n per algorithm with 95 % CI bars."""
    rows = tab.part("efficiency").rows
    worlds = list(dict.fromkeys(r["world"] for r in rows))
    fig, axes = panel_axes(ax, len(worlds), ncols=min(3, max(1, len(worlds))), panel_size=(5.6, 3.6))
    censored_any = False
    for axis, w in zip(axes, worlds):
        for a in dict.fromkeys(r["algorithm"] for r in rows if r["world"] == w):
            sel = [r for r in rows if r["world"] == w and r["algorithm"] == a]
            n = np.array([r["n_robots"] for r in sel], dtype=float)
            y = np.array([r["E_r"] for r in sel], dtype=float)
            lo = np.array([r["E_r_low"] for r in sel], dtype=float)
            hi = np.array([r["E_r_high"] for r in sel], dtype=float)
            err = np.vstack([np.nan_to_num(y - lo, nan=0.0, posinf=0.0), np.nan_to_num(hi - y, nan=0.0, posinf=0.0)])
            line = axis.errorbar(n, y, yerr=np.clip(err, 0.0, None), marker="o", ms=4, capsize=2, label=display_name(a))
            hollow = np.array([r["E_r_bound"] is not None for r in sel])
            if hollow.any():  # bounds: hollow markers over the line's own
                censored_any = True
                axis.plot(n[hollow], y[hollow], ls="none", marker="o", ms=7, markerfacecolor="white",
                          markeredgecolor=line[0].get_color(), gid=f"bound:{a}")
        axis.axhline(1.0, color="0.4", lw=0.8, ls="--")
        axis.set_xlabel("swarm size n")
        axis.set_ylabel("E_r = E_n / E_1")
        axis.set_title(f"Fig. 8: {w}")
    legend_outside(axes[-1], censored=censored_any)
    return fig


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
)
