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

__all__ = ["CONFIDENCE", "MeanCI", "mean_ci", "TimeSummary", "summarise_times", "rank_average", "spearman"]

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


def mean_ci(values: Sequence[float], confidence: float = CONFIDENCE) -> MeanCI:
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


def summarise_times(times: Sequence[float], censored: Sequence[bool]) -> TimeSummary:
    """Summary of per-run times ``times`` (s; t_90, or the time limit where ``censored``)."""
    ci = mean_ci(times)
    return TimeSummary(runs=ci.n, censored=int(np.sum(np.asarray(censored, dtype=bool))),
                       mean=ci.mean, low=ci.low, high=ci.high)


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
