"""The figure of an evolution: fitness over generations (PNG, PDF or SVG).

Per generation: the best and the median fitness of the population (each vector's mean score
``t_90 / t_90(reference)`` over its runs, lower is better), the best so far, and the line 1 of
the reference (Random Walk by default). Drawn from :attr:`EvolveResult.generations
<swarmforage.design.evolve.EvolveResult>`.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["fitness_figure"]


def fitness_figure(generations, path: str | Path, title: str = "evolution") -> Path:
    """Write the fitness-over-generations figure of ``generations`` (a frame with ``generation``,
    ``best``, ``median``, ``best_so_far``) to ``path``, atomically; returns the path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    from ..atomic import atomic_path

    fig, ax = plt.subplots(figsize=(6.0, 3.6))
    g = generations["generation"].to_numpy() + 1
    ax.plot(g, generations["median"], "o-", ms=3, label="population median")
    ax.plot(g, generations["best"], "s-", ms=3, label="population best")
    ax.plot(g, generations["best_so_far"], "k--", lw=1, label="best so far")
    ax.axhline(1.0, color="0.5", lw=0.8, ls=":", label="reference")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("generation")
    ax.set_ylabel("fitness: mean t_90 / reference t_90")
    ax.set_title(title)
    ax.legend(fontsize=8)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=120, format=Path(path).suffix.lstrip(".").lower() or "png")
    plt.close(fig)
    return Path(path)
