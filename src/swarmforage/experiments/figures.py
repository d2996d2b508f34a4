"""Shared figure helpers: axes for one or several panels, grouped bars with CIs, saving.

Plot functions take data (a :class:`~.tables.Table`) and an optional ``ax`` (one Axes, or a
sequence with one Axes per panel); without ``ax`` they create a
:class:`matplotlib.figure.Figure` (no pyplot, no global state). Bars, lines and medians carry
labels / gids so tests can read the plotted numbers back.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ..config import ConfigError

__all__ = ["FIGURE_FORMATS", "CENSORED_NOTE", "HATCH", "panel_axes", "grouped_bars", "mark_bounds", "world_dots",
           "censored_handle", "legend_outside", "save_figure"]

#: Legend text of the mark every figure gives values that censoring makes bounds.
CENSORED_NOTE = "hatched / hollow: includes censored runs (a bound, see table)"
#: Hatch of bars whose value is a bound.
HATCH = "////"

#: File types ``swarmforage plot --out`` writes.
FIGURE_FORMATS = (".png", ".pdf", ".svg")


def panel_axes(ax: Any, n: int, ncols: int | None = None, panel_size: tuple[float, float] = (4.5, 3.4)):
    """``(figure, [Axes] * n)``: the given Axes (one, or one per panel), or a new figure with a grid of panels."""
    if ax is not None:
        axes = list(ax) if isinstance(ax, (list, tuple, np.ndarray)) else [ax]
        axes = list(np.ravel(axes))
        if len(axes) < n:
            raise ConfigError("ax", f"{len(axes)} Axes", f"this figure needs {n} panels")
        return axes[0].figure, axes[:n]
    from matplotlib.figure import Figure

    n = max(1, n)
    ncols = ncols or min(n, 3)
    nrows = math.ceil(n / ncols)
    fig = Figure(figsize=(panel_size[0] * ncols, panel_size[1] * nrows), layout="constrained")
    grid = fig.subplots(nrows, ncols, squeeze=False)
    axes = list(grid.ravel())
    for extra in axes[n:]:
        extra.set_visible(False)
    return fig, axes[:n]


def censored_handle():
    """A legend entry for hatched (bars) / hollow (markers) values: :data:`CENSORED_NOTE`."""
    from matplotlib.patches import Patch

    return Patch(facecolor="white", edgecolor="0.3", hatch=HATCH, label=CENSORED_NOTE)


def legend_outside(ax, handles=None, censored: bool = False, **kw):
    """The legend to the right of the axes (never over the data), with the censored entry when any value is a bound."""
    h, labels = ax.get_legend_handles_labels()
    h = list(handles) if handles is not None else h
    if censored:
        h.append(censored_handle())
    return ax.legend(handles=h, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0,
                     fontsize=kw.pop("fontsize", "small"), **kw)


def mark_bounds(bars, bounds: Sequence[str | None]) -> bool:
    """Hatch the bars whose value is a bound; returns whether any is."""
    marked = False
    for bar, bound in zip(bars, bounds):
        if bound is not None:
            bar.set_hatch(HATCH)
            bar.set_edgecolor("0.2")
            bar.set_gid(f"bound:{bound}")
            marked = True
    return marked


def world_dots(ax, x: Sequence[float] | np.ndarray, groups: Sequence[Sequence[dict]], value: str = "normalised") -> None:
    """One dot per world over each bar (``groups[i]`` = the rows of bar ``i``), hollow where censoring makes it a bound."""
    labelled = False
    for xi, rows in zip(x, groups):
        for filled in (True, False):
            ys = [r[value] for r in rows if (r.get("bound") is None) == filled]
            if not ys:
                continue
            label = None if labelled else "dots: single worlds"
            labelled = True
            ax.plot(np.full(len(ys), xi), ys, ls="none", marker="o", ms=3.5, color="k", alpha=0.7,
                    markerfacecolor="k" if filled else "none", label=label)


def grouped_bars(ax, groups: Sequence[str], series: Sequence[tuple], reference_line: float | None = 1.0) -> bool:
    """Bars of several series side by side per group, with error bars ``[low, high]``.

    ``series = [(label, heights, lows, highs[, bounds]), ...]``, each sequence aligned with
    ``groups``; NaN heights are drawn as empty slots; a bar whose bound is not ``None``
    (censoring makes it a bound) is hatched. Each series is one labelled bar container.
    Returns whether any bar is hatched.
    """
    k = max(1, len(series))
    width = 0.8 / k
    x = np.arange(len(groups), dtype=float)
    any_bound = False
    for i, item in enumerate(series):
        label, h, lo, hi = item[:4]
        bounds = list(item[4]) if len(item) > 4 else [None] * len(groups)
        h = np.asarray(h, dtype=float)
        lo = np.asarray(lo, dtype=float)
        hi = np.asarray(hi, dtype=float)
        err = np.vstack([np.where(np.isfinite(lo), h - lo, 0.0), np.where(np.isfinite(hi), hi - h, 0.0)])
        err = np.where(np.isfinite(err), err, 0.0)
        bars = ax.bar(x + (i - (k - 1) / 2) * width, np.nan_to_num(h, nan=0.0), width, yerr=err, capsize=2,
                      label=label)
        any_bound = mark_bounds(bars, bounds) or any_bound
    ax.set_xticks(x, list(groups), rotation=45, ha="right")
    if reference_line is not None:
        ax.axhline(reference_line, color="0.4", lw=0.8, ls="--")
    return any_bound


def save_figure(fig, path: str | Path) -> Path:
    """Write ``fig`` to ``path`` (.png, .pdf or .svg); the folder must exist."""
    p = Path(path)
    if p.suffix.lower() not in FIGURE_FORMATS:
        raise ConfigError("--out", str(path), "must end in " + ", ".join(FIGURE_FORMATS))
    if not p.parent.exists():
        raise ConfigError("--out", str(path), f"folder {p.parent} does not exist")
    fig.savefig(p, dpi=120)
    return p
