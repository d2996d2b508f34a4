"""Experiment ``vision-1d`` as a sweep: the 1-D signal-consistency model of :mod:`.vision_1d` (SPEC §8).

Its runs are not foraging simulations: the run function is
:func:`run_vision_1d`, ``simulate_1d(p_s2s, p_u2s, rate_hz, seconds, seed)`` returned as
canonical JSON, and the "configuration" of a run is the JSON of those inputs. Grid:
P_s2s × P_u2s over :data:`.vision_1d.GRID` (14 × 14) × the rates :data:`.vision_1d.RATES_HZ`
(40, 4, 1 Hz) × 30 repetitions of 5,000 s (``--max-time`` sets the seconds).

Table: per (rate, P_s2s, P_u2s) the mean share of forward moves over the repetitions with
its t-based 95 % CI, and ``P_s = P_u2s / (P_u2s + 1 − P_s2s)``. Figure (the study's
Fig. 9): :func:`.vision_1d.plot` of the per-run rows.
"""

from __future__ import annotations

import json
from typing import Any

from .base import Experiment, GridPoint, QuickSettings, Resolved, canonical_json
from .figures import panel_axes
from .stats import mean_ci
from .tables import Part, Table, group_runs, result_of

__all__ = ["EXPERIMENT", "run_vision_1d", "warm_vision_1d", "grid", "table", "plot", "SECONDS"]

#: Simulated seconds per run in the study.
SECONDS = 5000.0
KEYS = ("rate_hz", "p_s2s", "p_u2s")


def run_vision_1d(config_json: str, seed: int) -> str:
    """Run function: ``simulate_1d(**inputs, seed=seed)`` as canonical JSON."""
    from . import vision_1d

    return canonical_json(vision_1d.simulate_1d(**json.loads(config_json), seed=int(seed)))


def warm_vision_1d() -> None:
    """Load the compiled 1-D kernel once per worker."""
    from . import vision_1d

    vision_1d.simulate_1d(1.0, 1.0, 40, seconds=1.0, seed=0)


def grid(r: Resolved) -> list[GridPoint]:
    from . import vision_1d

    probs = tuple(vision_1d.GRID)
    seconds = float(r.max_time) if r.max_time is not None else SECONDS
    rule = {} if r.profile == "paper" else {"rule": r.profile}  # the paper rule is simulate_1d's default
    return [GridPoint({"rate_hz": float(rate), "p_s2s": float(s2s), "p_u2s": float(u2s)},
                      {"p_s2s": float(s2s), "p_u2s": float(u2s), "rate_hz": float(rate), "seconds": seconds, **rule})
            for rate in vision_1d.RATES_HZ for s2s in probs for u2s in probs]


def table(runs) -> Table:
    from ..models.vision import stationary_p_s

    rows: list[dict[str, Any]] = []
    per_run: list[dict[str, Any]] = []
    for labels, rs in group_runs(runs, KEYS):
        results = [result_of(r) for r in rs]
        ci = mean_ci([res["forward_share"] for res in results])
        # a share lies in [0, 1]: the t-interval of the mean share is cut to it
        ci = type(ci)(ci.n, ci.mean, max(0.0, ci.low), min(1.0, ci.high)) if ci.n >= 2 else ci
        seen = mean_ci([res["seen_share"] for res in results])
        rows.append({**labels, "p_s": stationary_p_s(labels["p_s2s"], labels["p_u2s"]), "runs": ci.n,
                     "forward_share": ci.mean, "ci_low": ci.low, "ci_high": ci.high, "seen_share": seen.mean})
        per_run.extend({**res, "rep": r.rep} for res, r in zip(results, rs))
    rows.sort(key=lambda r: (-r["rate_hz"], r["p_s"], r["p_s2s"], r["p_u2s"]))
    return Table("vision-1d", "vision-1d: share of forward moves of a listener against P_s (the study's Fig. 9)",
                 (Part("per_point", ("rate_hz", "p_s2s", "p_u2s", "p_s", "runs", "forward_share", "ci_low", "ci_high",
                                     "seen_share"), tuple(rows), "per vision rate and chain, mean over repetitions",
                       text_rows=60),
                  Part("runs", ("rate_hz", "p_s2s", "p_u2s", "p_s", "rep", "forward_share", "seen_share"),
                       tuple(per_run), "per run (simulate_1d output)", text_rows=0)),
                 ("forward_share = share of steps the listener moves toward the source; 95 % CI t-based over "
                  "repetitions, cut to [0, 1]",))


def plot(tab: Table, ax=None):
    """Fig. 9 by :func:`.vision_1d.plot` (three panels; one Axes draws the first)."""
    from . import vision_1d

    rows = list(tab.part("runs").rows)
    if ax is not None and not isinstance(ax, (list, tuple)):
        vision_1d.plot(rows, ax)
        return ax.figure
    fig, axes = panel_axes(ax, 3, ncols=3, panel_size=(5.3, 4.4))
    vision_1d.plot(rows, tuple(axes))
    return fig


EXPERIMENT = Experiment(
    name="vision-1d",
    title="signal consistency in 1-D: a listener following a source whose vision flips its signal",
    figure="9",
    grid=grid,
    table=table,
    plot=plot,
    run=run_vision_1d,
    warm=warm_vision_1d,
    quick=QuickSettings(reps=3, max_time=2000.0),
    needs_results=True,
)
