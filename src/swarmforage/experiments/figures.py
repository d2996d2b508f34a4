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

__all__ = ["FIGURE_FORMATS", "panel_axes", "grouped_bars", "save_figure"]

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


def grouped_bars(ax, groups: Sequence[str], series: Sequence[tuple[str, Sequence[float], Sequence[float], Sequence[float]]],
                 reference_line: float | None = 1.0):
    """Bars of several series side by side per group, with error bars ``[low, high]``.

    ``series = [(label, heights, lows, highs), ...]``, each sequence aligned with ``groups``;
    NaN heights are drawn as empty slots. Each series is one labelled bar container.
    """
    k = max(1, len(series))
    width = 0.8 / k
    x = np.arange(len(groups), dtype=float)
    for i, (label, h, lo, hi) in enumerate(series):
        h = np.asarray(h, dtype=float)
        lo = np.asarray(lo, dtype=float)
        hi = np.asarray(hi, dtype=float)
        err = np.vstack([np.where(np.isfinite(lo), h - lo, 0.0), np.where(np.isfinite(hi), hi - h, 0.0)])
        err = np.where(np.isfinite(err), err, 0.0)
        ax.bar(x + (i - (k - 1) / 2) * width, np.nan_to_num(h, nan=0.0), width, yerr=err, capsize=2, label=label)
    ax.set_xticks(x, list(groups), rotation=45, ha="right")
    if reference_line is not None:
        ax.axhline(reference_line, color="0.4", lw=0.8, ls="--")
    return ax


def save_figure(fig, path: str | Path) -> Path:
    """Write ``fig`` to ``path`` (.png, .pdf or .svg); the folder must exist."""
    p = Path(path)
    if p.suffix.lower() not in FIGURE_FORMATS:
        raise ConfigError("--out", str(path), "must end in " + ", ".join(FIGURE_FORMATS))
    if not p.parent.exists():
        raise ConfigError("--out", str(path), f"folder {p.parent} does not exist")
    fig.savefig(p, dpi=120)
    return p
