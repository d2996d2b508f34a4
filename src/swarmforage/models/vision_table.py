"""The detection probability ``P_s`` of the vision chain over the study's grid (SPEC §8 ``vision-mc``).

For each pair ``(P_s2s, P_u2s)`` an object is observed for ``n`` steps: it is seen at step 1
with probability ``P_u2s``, then by the chain of SPEC §3. Its *share* is the fraction of the
``n`` steps in which it was seen, and ``P_s`` is the mean share over objects. Three values
are reported per cell:

* the Monte Carlo mean share and its standard error (sample std over objects / √objects);
* the exact finite-horizon expectation. With ``p_t = P(seen at step t)``,
  ``p_1 = P_u2s`` and ``p_{t+1} = p_t·P_s2s + (1 − p_t)·P_u2s``, i.e.
  ``p_t = π + (p_1 − π)·λ^{t−1}`` with ``λ = P_s2s − P_u2s``, so

      E[share] = (1/n)·Σ_{t=1..n} p_t = π + (p_1 − π)·(1 − λ^n) / (n·(1 − λ)),

  and ``E[share] = p_1`` when ``λ = 1`` (``P_s2s = 1``, ``P_u2s = 0``: never seen);
* the stationary value ``π = P_u2s / (P_u2s + 1 − P_s2s)`` (SPEC §3).

The figure is the study's Fig. 3: a heat map of ``P_s`` with ``P_s2s`` on the rows and
``P_u2s`` on the columns.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from ..config import ConfigError
from .vision import stationary_p_s

__all__ = [
    "GRID",
    "VisionTable",
    "finite_horizon_p_s",
    "share_variance",
    "simulate_shares",
    "mc_table",
    "plot_table",
    "check_table_size",
    "MAX_DRAWS",
    "MAX_OBJECTS_HELD",
    "MAX_GRID",
]

#: The study's 14 values of P_s2s and P_u2s (SPEC §8 vision-foraging, vision-mc, vision-1d).
GRID: tuple[float, ...] = (0.001, 0.01, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.99, 0.999, 1.0)


#: Most random draws one table may take (cells × objects × steps): about ten seconds of one core.
MAX_DRAWS = 1_000_000_000
#: Most simulated objects held at once (cells × objects): each costs about 32 bytes while it runs.
MAX_OBJECTS_HELD = 10_000_000
#: Most values of a grid axis.
MAX_GRID = 1000


def check_table_size(cells: int, objects: int, steps: int) -> None:
    """Refuse a table larger than :data:`MAX_DRAWS` draws or :data:`MAX_OBJECTS_HELD` objects held, naming
    the option to lower (a huge request used to run for minutes with no word)."""
    if cells * objects > MAX_OBJECTS_HELD:
        raise ConfigError("objects", objects, f"× {cells} cells = {cells * objects:,} objects held at once, over the "
                                              f"limit of {MAX_OBJECTS_HELD:,}; use fewer objects or a smaller grid")
    if cells * objects * steps > MAX_DRAWS:
        raise ConfigError("steps", steps, f"× {objects} objects × {cells} cells = {cells * objects * steps:,} random "
                                          f"draws, over the limit of {MAX_DRAWS:,}; use fewer steps or objects")


def _check_probabilities(name: str, values: Sequence[float]) -> tuple[float, ...]:
    out = []
    for v in values:
        if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)) or not np.isfinite(v) or not 0.0 <= v <= 1.0:
            raise ConfigError(name, v, "must be a probability in [0, 1]")
        out.append(float(v))
    if not out:
        raise ConfigError(name, list(values), "must hold at least one probability")
    if len(out) > MAX_GRID:
        raise ConfigError(name, f"{len(out)} values", f"must hold at most {MAX_GRID} probabilities")
    return tuple(out)


def _check_positive_int(name: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ConfigError(name, value, "must be an integer >= 1")
    return int(value)


def finite_horizon_p_s(p_s2s, p_u2s, steps: int) -> np.ndarray:
    """Exact expected share of ``steps`` steps in which the object is seen.

    ``E = π + (p_1 − π)·(1 − λ^n) / (n·(1 − λ))`` with ``p_1 = P_u2s``, ``λ = P_s2s − P_u2s``,
    ``π = P_u2s / (1 − λ)``; ``E = p_1`` when ``λ = 1``. Broadcasts over array inputs.

    Parameters
    ----------
    p_s2s, p_u2s : float or array, probabilities per step.
    steps : n ≥ 1, number of observed steps.
    """
    n = _check_positive_int("steps", steps)
    s2s = np.asarray(p_s2s, dtype=float)
    u2s = np.asarray(p_u2s, dtype=float)
    lam = s2s - u2s
    one_minus = 1.0 - lam
    degenerate = one_minus == 0.0  # P_s2s = 1, P_u2s = 0: the state never changes
    safe = np.where(degenerate, 1.0, one_minus)
    pi = u2s / safe
    geometric = (1.0 - lam**n) / (n * safe)  # (1/n)·Σ_{t=1..n} λ^{t−1}
    out = np.where(degenerate, u2s, pi + (u2s - pi) * geometric)
    return out if out.ndim else out[()]


def share_variance(p_s2s, p_u2s, steps: int) -> np.ndarray:
    """Exact variance of one object's share ``S/n``, ``S = Σ_t X_t`` (X_t = 1 when seen at step t).

    ``Var S = Σ_t p_t(1 − p_t) + 2·Σ_{s<t} p_s(1 − p_s)·λ^{t−s}``, since for the two-state
    chain ``Cov(X_s, X_t) = p_s(1 − p_s)·λ^{t−s}``. Computed with the recursion
    ``c_1 = 0``, ``c_t = λ·(c_{t−1} + v_{t−1})``, ``v_t = p_t(1 − p_t)``; O(n) per cell.
    Broadcasts over array inputs. The standard error of a Monte Carlo mean over ``N``
    independent objects is ``sqrt(share_variance / N)``.
    """
    n = _check_positive_int("steps", steps)
    s2s = np.asarray(p_s2s, dtype=float)
    u2s = np.asarray(p_u2s, dtype=float)
    s2s, u2s = np.broadcast_arrays(s2s, u2s)
    if int(s2s.size) * n > MAX_DRAWS:  # O(n) per cell in Python: bounded like a table's draws
        raise ConfigError("steps", n, f"× {s2s.size} cells is over the limit of {MAX_DRAWS:,} steps of work")
    lam = s2s - u2s
    p = u2s.copy()
    var_sum = np.zeros_like(p)
    cov = np.zeros_like(p)
    v_prev = np.zeros_like(p)
    for t in range(n):
        if t:
            cov = lam * (cov + v_prev)
        v = p * (1.0 - p)
        var_sum += v + 2.0 * cov
        v_prev = v
        p = p * s2s + (1.0 - p) * u2s
    out = np.maximum(var_sum, 0.0) / (n * n)
    return out if out.ndim else out[()]


def simulate_shares(p_s2s, p_u2s, objects: int, steps: int, rng: np.random.Generator) -> np.ndarray:
    """Monte Carlo shares of seen steps, shape ``broadcast(p_s2s, p_u2s).shape + (objects,)``.

    Each object is seen at step 1 with probability ``P_u2s``, then with ``P_s2s`` after a
    seen step and ``P_u2s`` after an unseen one (SPEC §3). Vectorised over cells and
    objects; every draw comes from ``rng``.
    """
    objects = _check_positive_int("objects", objects)
    steps = _check_positive_int("steps", steps)
    if not isinstance(rng, np.random.Generator):
        raise ConfigError("rng", type(rng).__name__, "must be a numpy.random.Generator")
    s2s, u2s = np.broadcast_arrays(np.asarray(p_s2s, dtype=float), np.asarray(p_u2s, dtype=float))
    check_table_size(int(s2s.size), objects, steps)
    shape = s2s.shape + (objects,)
    s2s = s2s[..., None]
    u2s = u2s[..., None]
    seen = rng.random(shape) < u2s
    count = seen.astype(np.int64)
    for _ in range(steps - 1):
        seen = rng.random(shape) < np.where(seen, s2s, u2s)
        count += seen
    return count / steps


@dataclass(frozen=True, eq=False)
class VisionTable:
    """``P_s`` over a grid; arrays ``(k, k)`` with rows indexed by P_s2s and columns by P_u2s.

    Attributes
    ----------
    grid : the k probabilities used for both axes.
    objects, steps, seed : the Monte Carlo design.
    mc : mean share of seen steps over objects.
    se : its standard error, sample std over objects (ddof = 1) / √objects.
    exact : :func:`finite_horizon_p_s` for ``steps``.
    stationary : ``P_u2s / (P_u2s + 1 − P_s2s)`` (:func:`~swarmforage.models.vision.stationary_p_s`).
    """

    grid: tuple[float, ...]
    objects: int
    steps: int
    seed: int
    mc: np.ndarray
    se: np.ndarray
    exact: np.ndarray
    stationary: np.ndarray

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: ``grid``, ``mc``, ``se``, ``exact``, ``stationary`` (lists of rows) and the design."""
        return {
            "grid": list(self.grid),
            "mc": self.mc.tolist(),
            "se": self.se.tolist(),
            "exact": self.exact.tolist(),
            "stationary": self.stationary.tolist(),
            "objects": self.objects,
            "steps": self.steps,
            "seed": self.seed,
        }


def mc_table(grid: Sequence[float] = GRID, objects: int = 100, steps: int = 1000, seed: int = 0) -> VisionTable:
    """The SPEC §8 ``vision-mc`` table: Monte Carlo, standard error, exact and stationary ``P_s``.

    All cells are simulated together from one ``numpy.random.Generator(PCG64(seed))``, so
    the table depends only on ``(grid, objects, steps, seed)``.
    """
    grid = _check_probabilities("grid", grid)
    objects = _check_positive_int("objects", objects)
    steps = _check_positive_int("steps", steps)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ConfigError("seed", seed, "must be an integer >= 0")
    check_table_size(len(grid) ** 2, objects, steps)  # before anything is drawn
    g = np.asarray(grid)
    s2s, u2s = np.meshgrid(g, g, indexing="ij")  # rows: P_s2s, columns: P_u2s
    shares = simulate_shares(s2s, u2s, objects, steps, np.random.default_rng(int(seed)))
    mc = shares.mean(axis=-1)
    se = shares.std(axis=-1, ddof=1) / np.sqrt(objects) if objects > 1 else np.full(mc.shape, np.nan)
    stationary = np.vectorize(stationary_p_s, otypes=[float])(s2s, u2s)
    return VisionTable(grid, objects, steps, int(seed), mc, se, finite_horizon_p_s(s2s, u2s, steps), stationary)


def plot_table(table: VisionTable, ax=None, which: str = "mc", annotate: bool = True):
    """Heat map of one of the table's arrays (study Fig. 3); returns the Axes.

    Rows are P_s2s (bottom to top), columns P_u2s; ``which`` is ``mc``, ``exact`` or
    ``stationary``. Creates a new ``matplotlib.figure.Figure`` when ``ax`` is None
    (save it with ``ax.figure.savefig(path)``).
    """
    if which not in ("mc", "exact", "stationary"):
        raise ConfigError("which", which, "must be one of mc, exact, stationary")
    if ax is None:
        from matplotlib.figure import Figure  # no pyplot: no global backend state is touched

        ax = Figure(figsize=(8.0, 7.0)).subplots()
    values = getattr(table, which)
    k = len(table.grid)
    image = ax.imshow(values, origin="lower", cmap="viridis", vmin=0.0, vmax=1.0, aspect="equal")
    labels = [f"{v:g}" for v in table.grid]
    ax.set_xticks(range(k), labels, rotation=90)
    ax.set_yticks(range(k), labels)
    ax.set_xlabel("$P_{u2s}$")
    ax.set_ylabel("$P_{s2s}$")
    title = {"mc": f"$P_s$, Monte Carlo ({table.objects} objects × {table.steps} steps)",
             "exact": f"$P_s$, exact over {table.steps} steps",
             "stationary": "$P_s$, stationary"}[which]
    ax.set_title(title)
    if annotate:
        for i in range(k):
            for j in range(k):
                v = values[i, j]
                ax.text(j, i, f"{v:.2f}", ha="center", va="center", fontsize=6,
                        color="black" if v > 0.6 else "white")
    ax.figure.colorbar(image, ax=ax, fraction=0.046, pad=0.04, label="$P_s$")
    return ax
