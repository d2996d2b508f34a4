"""Summary statistics of repeated runs: means with t-based 95 % confidence intervals, ranks.

Confidence interval of a mean (Student t, two-sided): for ``k`` values with sample mean
``x̄`` and sample standard deviation ``s`` (divisor ``k − 1``)::

    x̄ ± t_{0.975, k−1} · s / √k

It assumes the runs are independent and their mean roughly normal (30 repetitions). With
fewer than two values the interval is undefined (NaN).

Censored runs (SPEC §6) are never averaged as if they had finished: a censored run enters a
mean at its time limit, which is a lower bound on its unknown t_90, and every summary counts
its censored runs, so a mean with ``censored > 0`` is itself a lower bound and is flagged
(``lower_bound``). Excluding censored runs instead would drop the slowest runs and bias the
mean down more.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

__all__ = ["CONFIDENCE", "MeanCI", "mean_ci", "TimeSummary", "summarise_times", "rank_average", "spearman",
           "wilson", "ratio_ci"]

#: Two-sided confidence level of every interval.
CONFIDENCE = 0.95


@dataclass(frozen=True)
class MeanCI:
    """Mean of ``n`` values with the t-based interval ``[low, high]`` (NaN when ``n < 2``)."""

    n: int
    mean: float
    low: float
    high: float

    @property
    def half_width(self) -> float:
        return (self.high - self.low) / 2.0


def mean_ci(values: Sequence[float | None], confidence: float = CONFIDENCE) -> MeanCI:
    """``x̄ ± t_{(1+c)/2, k−1} · s/√k`` (see the module docstring)."""
    from scipy.stats import t as student_t

    x = np.asarray(values, dtype=float)
    k = x.size
    if k == 0:
        return MeanCI(0, math.nan, math.nan, math.nan)
    mean = float(x.mean())
    if k < 2:
        return MeanCI(k, mean, math.nan, math.nan)
    half = float(student_t.ppf((1.0 + confidence) / 2.0, k - 1) * x.std(ddof=1) / math.sqrt(k))
    return MeanCI(k, mean, mean - half, mean + half)


@dataclass(frozen=True)
class TimeSummary:
    """Foraging times of one group of runs.

    ``mean``, ``low``, ``high`` (s) are over all ``runs``, censored ones at their time limit;
    ``lower_bound`` is true when any run was censored (the true mean is at least ``mean``).
    """

    runs: int
    censored: int
    mean: float
    low: float
    high: float

    @property
    def lower_bound(self) -> bool:
        return self.censored > 0


def summarise_times(times: Sequence[float | None], censored: Sequence[bool]) -> TimeSummary:
    """Summary of per-run times ``times`` (s; t_90, or the time limit where ``censored``; ``None`` counts as NaN)."""
    ci = mean_ci(times)
    return TimeSummary(runs=ci.n, censored=int(np.sum(np.asarray(censored, dtype=bool))),
                       mean=ci.mean, low=ci.low, high=ci.high)


def wilson(k: int, n: int, confidence: float = CONFIDENCE) -> tuple[float, float, float]:
    """Share ``k/n`` with its Wilson score interval, always inside [0, 1].

    With ``z = Φ⁻¹((1+c)/2)`` and ``p̂ = k/n``::

        centre = (p̂ + z²/2n) / (1 + z²/n),   half = z/(1 + z²/n) · √(p̂(1−p̂)/n + z²/4n²)

    Returns ``(p̂, low, high)``; NaN for ``n = 0``.
    """
    from scipy.stats import norm

    if n <= 0:
        return math.nan, math.nan, math.nan
    z = float(norm.ppf((1.0 + confidence) / 2.0))
    p = k / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z / denom * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return p, max(0.0, centre - half), min(1.0, centre + half)


def ratio_ci(a: MeanCI | TimeSummary, b: MeanCI | TimeSummary, confidence: float = CONFIDENCE) -> tuple[float, float, float]:
    """``a.mean / b.mean`` with a 95 % CI that carries both means' sampling errors (delta method, log scale).

    Each mean's standard error is recovered from its t-interval, ``se = half-width /
    t_{(1+c)/2, k−1}``; on the log scale ``se(ln r) = √((se_a/a)² + (se_b/b)²)`` and the
    interval is ``r · exp(± z · se(ln r))``, which stays positive like the ratio itself.
    Returns ``(r, low, high)`` (NaN where a mean or interval is missing).
    """
    from scipy.stats import norm
    from scipy.stats import t as student_t

    def se(s):
        if s.runs < 2 if isinstance(s, TimeSummary) else s.n < 2:
            return math.nan
        k = s.runs if isinstance(s, TimeSummary) else s.n
        return (s.high - s.low) / 2.0 / float(student_t.ppf((1.0 + confidence) / 2.0, k - 1))

    if not (math.isfinite(a.mean) and math.isfinite(b.mean)) or b.mean == 0:
        return math.nan, math.nan, math.nan
    r = a.mean / b.mean
    rel = math.hypot(se(a) / a.mean if a.mean else 0.0, se(b) / b.mean)
    if not math.isfinite(rel):
        return r, math.nan, math.nan
    spread = math.exp(float(norm.ppf((1.0 + confidence) / 2.0)) * rel)
    return r, r / spread, r * spread


def rank_average(values: Sequence[float]) -> np.ndarray:
    """Ranks 1 … k, smallest value = 1; tied values share the mean of their ranks; NaN ranks last."""
    from scipy.stats import rankdata

    x = np.asarray(values, dtype=float)
    x = np.where(np.isnan(x), np.inf, x)
    return rankdata(x, method="average")


def spearman(x: Sequence[float], y: Sequence[float]) -> float:
    """Spearman rank correlation of paired values (NaN pairs dropped; NaN if fewer than 3 pairs or constant)."""
    a = np.asarray(x, dtype=float)
    b = np.asarray(y, dtype=float)
    ok = np.isfinite(a) & np.isfinite(b)
    a, b = a[ok], b[ok]
    if a.size < 3 or np.ptp(a) == 0 or np.ptp(b) == 0:
        return math.nan
    ra, rb = rank_average(a), rank_average(b)
    return float(np.corrcoef(ra, rb)[0, 1])
