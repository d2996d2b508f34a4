"""Figures of a tune: candidates alive vs runs spent, the elites' per-instance normalised scores,
and the leader's score vs runs spent (to compare searches at equal budget).

Both take data (a :class:`~.tuner.TuneResult`'s ``trace`` / ``validation``, or several named
ones) and an optional ``ax``, and return the matplotlib ``Figure`` (``save_figure`` writes a PNG).
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from ..experiments.figures import panel_axes, save_figure

__all__ = ["plot_alive", "plot_elites", "plot_progress", "save_figure"]


def plot_alive(traces: Any | Mapping[str, Any], ax: Any = None):
    """Candidates alive after each block against the runs spent (a step per block).

    ``traces``: one trace frame (columns ``runs``, ``alive``, ``iteration``), or ``{name: trace}``
    drawn together. The start of each race iteration is marked with a dotted line (one trace).
    """
    named = traces if isinstance(traces, Mapping) else {"race": traces}
    fig, (axis,) = panel_axes(ax, 1, panel_size=(6.5, 3.6))
    for name, trace in named.items():
        if len(trace) == 0:
            continue
        axis.step(trace["runs"], trace["alive"], where="post", label=name)
        if len(named) == 1:
            starts = trace[trace["iteration"].diff().fillna(1) != 0]
            for runs in starts["runs"]:
                axis.axvline(runs, color="0.7", linestyle=":", linewidth=0.8)
    axis.set_xlabel("runs spent (reference runs included)")
    axis.set_ylabel("candidates alive")
    from matplotlib.ticker import MaxNLocator

    axis.yaxis.set_major_locator(MaxNLocator(integer=True))
    axis.set_ylim(bottom=0)
    axis.set_title("racing: candidates alive vs runs spent")
    if len(named) > 1:
        axis.legend()
    return fig


def plot_elites(validation: Any, ax: Any = None, reference_line: float | None = 1.0):
    """Each validated candidate's score per instance (dots) and over instances (bar, 95 % CI).

    ``validation``: a :class:`~.tuner.TuneResult` ``validation`` frame (rows per candidate and
    instance, plus ``instance == "all"``). Scores are normalised by the reference (1 = as good
    as it) unless the tune ran on raw values.
    """
    fig, (axis,) = panel_axes(ax, 1, panel_size=(max(7.0, 1.3 * validation["name"].nunique() + 4), 4.5))
    names = list(dict.fromkeys(validation["name"]))
    overall = validation[validation["instance"] == "all"].set_index("name")
    per = validation[validation["instance"] != "all"]
    x = np.arange(len(names))
    heights = [overall.loc[n, "score"] for n in names]
    low = [overall.loc[n, "score"] - overall.loc[n, "ci_low"] for n in names]
    high = [overall.loc[n, "ci_high"] - overall.loc[n, "score"] for n in names]
    axis.bar(x, heights, color="0.8", yerr=[low, high], capsize=3, label="over instances (95 % CI)")
    instances = list(dict.fromkeys(per["instance"]))
    for j, inst in enumerate(instances):
        rows = per[per["instance"] == inst].set_index("name")
        offset = (j - (len(instances) - 1) / 2) * min(0.6 / max(1, len(instances)), 0.08)
        axis.plot(x + offset, [rows.loc[n, "score"] for n in names], "o", markersize=4, label=inst)
    if reference_line is not None:
        axis.axhline(reference_line, color="0.3", linestyle="--", linewidth=0.8)
    axis.set_xticks(x, names, rotation=20, ha="right", fontsize=8)
    axis.set_ylabel("score (metric / reference's)")
    axis.set_title("validation on fresh seeds")
    axis.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return fig


def plot_progress(traces: Mapping[str, Any], ax: Any = None):
    """The leader's mean score (over the blocks it has seen) against the runs spent, one line per search.

    ``traces``: ``{name: trace}`` of :class:`~.tuner.TuneResult` ``trace`` frames (race or TPE).
    The leader's score is the search's own estimate, on its blocks so far, not a validation.
    """
    fig, (axis,) = panel_axes(ax, 1, panel_size=(6.5, 3.6))
    for name, trace in traces.items():
        if len(trace):
            axis.plot(trace["runs"], trace["leader_score"], label=name, linewidth=1.2)
    axis.set_xlabel("runs spent (reference runs included)")
    axis.set_ylabel("leader's mean score")
    axis.set_title("search progress at equal budget")
    axis.legend()
    return fig
