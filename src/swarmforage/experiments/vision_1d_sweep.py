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
import math

from .base import Experiment, GridPoint, QuickSettings, Resolved, canonical_json
from .claims import Claim
from .figures import panel_axes
from .stats import mean_ci, spearman
from .tables import Part, Table, group_runs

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
    return [GridPoint({"rate_hz": float(rate), "p_s2s": float(s2s), "p_u2s": float(u2s)},
                      {"p_s2s": float(s2s), "p_u2s": float(u2s), "rate_hz": float(rate), "seconds": seconds})
            for rate in vision_1d.RATES_HZ for s2s in probs for u2s in probs]


def table(runs) -> Table:
    from ..models.vision import stationary_p_s

    rows, per_run = [], []
    for labels, rs in group_runs(runs, KEYS):
        ci = mean_ci([r.result["forward_share"] for r in rs])
        seen = mean_ci([r.result["seen_share"] for r in rs])
        rows.append({**labels, "p_s": stationary_p_s(labels["p_s2s"], labels["p_u2s"]), "runs": ci.n,
                     "forward_share": ci.mean, "ci_low": ci.low, "ci_high": ci.high, "seen_share": seen.mean})
        per_run.extend({**r.result, "rep": r.rep} for r in rs)
    rows.sort(key=lambda r: (-r["rate_hz"], r["p_s"], r["p_s2s"], r["p_u2s"]))
    return Table("vision-1d", "vision-1d: share of forward moves of a listener against P_s (SPEC §8, Fig. 9)",
                 (Part("per_point", ("rate_hz", "p_s2s", "p_u2s", "p_s", "runs", "forward_share", "ci_low", "ci_high",
                                     "seen_share"), tuple(rows), "per vision rate and chain, mean over repetitions",
                       text_rows=60),
                  Part("runs", ("rate_hz", "p_s2s", "p_u2s", "p_s", "rep", "forward_share", "seen_share"),
                       tuple(per_run), "per run (simulate_1d output)", text_rows=0)),
                 ("forward_share = share of steps the listener moves toward the source; 95 % CI t-based over "
                  "repetitions",))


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


def _forward_rises(tab: Table) -> Claim:
    statement = "The listener moves toward the source more often as P_s grows (every vision rate)"
    rows = [r for r in tab.part("per_point").rows if math.isfinite(r["forward_share"])]
    corr = {rate: spearman([r["p_s"] for r in rows if r["rate_hz"] == rate],
                           [r["forward_share"] for r in rows if r["rate_hz"] == rate])
            for rate in dict.fromkeys(r["rate_hz"] for r in rows)}
    corr = {k: c for k, c in corr.items() if math.isfinite(c)}
    if not corr:
        return Claim.unmeasured(statement)
    return Claim(statement, all(c > 0 for c in corr.values()),
                 "Spearman correlation of forward share with P_s: " +
                 ", ".join(f"{rate:g} Hz {c:+.2f}" for rate, c in corr.items()))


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
    claims=(_forward_rises,),
)
