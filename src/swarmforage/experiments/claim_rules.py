"""How a claim's verdict is decided: estimates with their 95 % CI and censoring bound, and the decisions on them.

Every rule of :mod:`.claims` reduces our measurement to an :class:`Estimate` (a value with a
95 % CI and, where censored runs make it so, a bound) and decides with one of:

- :func:`inside` — *a number the study gives*: the study's number ``s`` lies in our CI widened
  by the rounding of ``s`` (a percentage given as a whole number is ±0.5 %, i.e. ±0.005 on a
  ratio; a ratio given with two decimals is ±0.005). Outside: ``differs``.
- :func:`above` / :func:`below` — *a direction* ("faster", "rises", "more than 2"): ``agrees``
  when the whole CI lies on the claimed side of the threshold, ``differs`` when the whole CI
  lies on the other side, ``undecided`` when the CI holds the threshold (the data cannot tell at
  95 %: more repetitions would). An order of two means (``A`` worse than ``B``) is a direction of
  their ratio against 1, so 0.610 against 0.612 with overlapping errors is ``undecided``, never
  ``differs``.
- :func:`within` — *"about the same"*: an equivalence margin written beside the rule; ``agrees``
  when the whole CI lies inside the margin, ``differs`` when it lies wholly outside.

Censoring (SPEC §6): a mean with censored runs is a lower bound, so a ratio is ``>=`` (the
true value is at least ours), ``<=`` or ``?`` (both censored: no bound). The decisions use only
the side of the CI that remains valid (``>=`` keeps the lower end, ``<=`` the upper end, ``?``
neither): a bound that still decides the verdict decides it; one that cannot gives ``not
measured`` ("censored runs leave it open"), never a guess.

Quantifiers: :func:`every` combines per-item verdicts ("in all worlds": one ``differs`` makes
the claim differ; all must agree), and :func:`covering` turns a claim over named worlds into
``not measured`` when some were not run and the measured ones do not already contradict it.

Verdicts: ``agrees``, ``differs``, ``undecided``, ``not measured`` (the table lacks the data, or
censoring leaves it open) and ``not testable`` (the statement has no quantity this simulator
measures; the note says why).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, Mapping, Sequence

import numpy as np

from .stats import CONFIDENCE, ratio_ci
from .tables import Table, ratio_bound, row_summary

__all__ = ["VERDICTS", "Z", "Finding", "Estimate", "unmeasured", "rows_of", "index", "ratio", "quotient",
           "lin_quotient", "one_minus", "log_mean", "family_z", "widened", "best_of", "mean_of", "spearman_ci", "inside", "above", "below", "within",
           "every", "covering", "fmt", "join", "study_p_s"]

#: The five verdicts.
VERDICTS = ("agrees", "differs", "undecided", "not measured", "not testable")
#: Two-sided 95 % normal quantile.
Z = 1.959963984540054
#: Steps of the study's Fig. 3 Monte Carlo (100 objects x 1,000 steps = its "100,000 time steps"; SPEC vision-mc).
FIG3_STEPS = 1000


@dataclass(frozen=True)
class Finding:
    """What our table says about one claim."""

    verdict: str
    ours: str
    note: str = ""

    def __post_init__(self):
        if self.verdict not in VERDICTS:
            raise ValueError(f"verdict {self.verdict!r} must be one of {VERDICTS}")


def unmeasured(why: str = "the table has no runs for it") -> Finding:
    return Finding("not measured", "-", why)


@dataclass(frozen=True)
class Estimate:
    """A measured value with its 95 % CI ``[low, high]`` and censoring ``bound`` (None, ``>=``, ``<=``, ``?``)."""

    value: float
    low: float = math.nan
    high: float = math.nan
    bound: str | None = None

    @property
    def valid(self) -> tuple[float, float]:
        """The part of the CI that censoring leaves valid: ``>=`` keeps ``low``, ``<=`` keeps ``high``."""
        lo = self.low if self.bound in (None, ">=") else -math.inf
        hi = self.high if self.bound in (None, "<=") else math.inf
        return lo, hi

    @property
    def finite(self) -> bool:
        return all(math.isfinite(x) for x in (self.value, self.low, self.high))

    def __str__(self) -> str:
        return fmt(self)


def fmt(e: Estimate, digits: int = 2) -> str:
    if not math.isfinite(e.value):
        return "-"
    text = ("" if e.bound in (None, "?") else e.bound) + f"{e.value:.{digits}f}"
    if math.isfinite(e.low) and math.isfinite(e.high):
        text += f" [{e.low:.{digits}f}, {e.high:.{digits}f}]"
    return text + (" (no bound: both sides censored or subsets)" if e.bound == "?" else "")


def join(*parts: str) -> str:
    return "; ".join(p for p in parts if p)


# --------------------------------------------------------------------------- reading tables
def rows_of(tab: Table, part: str) -> tuple[dict, ...]:
    try:
        return tab.part(part).rows
    except KeyError:
        return ()


def index(rows: Iterable[dict], *keys: str) -> dict[tuple, dict]:
    return {tuple(r.get(k) for k in keys): r for r in rows}


def ratio(a: Mapping | None, b: Mapping | None) -> Estimate | None:
    """``mean t(a) / mean t(b)`` of two time rows (:func:`.stats.ratio_ci`, both errors), ``None`` if either is missing."""
    if a is None or b is None or not (math.isfinite(a["mean_t90"]) and math.isfinite(b["mean_t90"])):
        return None
    r, lo, hi = ratio_ci(row_summary(a), row_summary(b))
    return Estimate(r, lo, hi, ratio_bound(a["censored"] > 0, b["censored"] > 0))


_FLIP = {None: None, ">=": "<=", "<=": ">=", "?": "?"}


def _bounds(*bounds: str | None) -> str | None:
    kinds = {b for b in bounds if b is not None}
    return None if not kinds else (kinds.pop() if len(kinds) == 1 else "?")


def _se_log(e: Estimate) -> float:
    return math.log(e.high / e.low) / (2 * Z) if e.low > 0 and e.high > 0 else math.nan


def _se(e: Estimate) -> float:
    return (e.high - e.low) / (2 * Z)


def quotient(a: Estimate, b: Estimate) -> Estimate:
    """``a / b`` of two positive independent estimates on the log scale: ``se(ln q) = √(se_a² + se_b²)``."""
    if not (a.value > 0 and b.value > 0):
        return Estimate(math.nan)
    q = a.value / b.value
    s = math.hypot(_se_log(a), _se_log(b))
    return Estimate(q, q * math.exp(-Z * s), q * math.exp(Z * s), _bounds(a.bound, _FLIP[b.bound]))


def lin_quotient(a: Estimate, b: Estimate) -> Estimate:
    """``a / b`` by the linear delta method, ``se(q) = |q|·√((se_a/a)² + (se_b/b)²)`` (``b`` > 0; ``a`` of any sign)."""
    if not (b.value > 0) or not math.isfinite(a.value):
        return Estimate(math.nan)
    q = a.value / b.value
    s = math.hypot(_se(a) / b.value, q * _se(b) / b.value)
    return Estimate(q, q - Z * s, q + Z * s, _bounds(a.bound, _FLIP[b.bound]))


def one_minus(e: Estimate) -> Estimate:
    """``1 − e`` (an improvement from a time ratio); a bound flips."""
    return Estimate(1.0 - e.value, 1.0 - e.high, 1.0 - e.low, _FLIP[e.bound])


def log_mean(items: Sequence[Estimate]) -> Estimate:
    """Geometric mean of independent positive estimates: ``exp(mean ln x)``, ``se = √(Σ se_i²) / k`` on the log scale."""
    items = [e for e in items if e.finite and e.value > 0 and e.low > 0]
    if not items:
        return Estimate(math.nan)
    m = float(np.mean([math.log(e.value) for e in items]))
    s = math.sqrt(sum(_se_log(e) ** 2 for e in items)) / len(items)
    return Estimate(math.exp(m), math.exp(m - Z * s), math.exp(m + Z * s), _bounds(*(e.bound for e in items)))


def family_z(comparisons: int) -> float:
    """The normal quantile that makes ``comparisons`` one-sided 2.5 % tests family-wise (Bonferroni):
    ``z = Φ⁻¹(1 − 0.025 / m)`` — 1.96 for m = 1, 4.03 for m = 899."""
    from statistics import NormalDist

    return NormalDist().inv_cdf(1.0 - (1.0 - CONFIDENCE) / 2 / max(1, comparisons))


def widened(e: Estimate, z: float) -> Estimate:
    """``e`` (a positive estimate with a 95 % CI on the log scale) with its CI at quantile ``z``: ``v·exp(±z·se_ln)``."""
    s = _se_log(e)
    if not (e.value > 0 and math.isfinite(s)):
        return Estimate(e.value, math.nan, math.nan, e.bound)
    return Estimate(e.value, e.value * math.exp(-z * s), e.value * math.exp(z * s), e.bound)


def mean_of(items: Sequence[Estimate]) -> Estimate:
    """Arithmetic mean of independent estimates, ``se = √(Σ se_i²) / k``."""
    items = [e for e in items if e.finite]
    if not items:
        return Estimate(math.nan)
    m = float(np.mean([e.value for e in items]))
    s = math.sqrt(sum(_se(e) ** 2 for e in items)) / len(items)
    return Estimate(m, m - Z * s, m + Z * s, _bounds(*(e.bound for e in items)))


def spearman_ci(x: Sequence[float], y: Sequence[float]) -> Estimate:
    """Spearman's ρ with the Fisher-z 95 % CI, ``tanh(atanh ρ ± z·1.06/√(n − 3))`` (Fieller, Hartley & Pearson 1957)."""
    from .stats import spearman

    pairs = [(a, b) for a, b in zip(x, y) if math.isfinite(a) and math.isfinite(b)]
    rho = spearman([p[0] for p in pairs], [p[1] for p in pairs])
    if len(pairs) < 4 or not math.isfinite(rho):
        return Estimate(rho)
    z = math.atanh(max(-0.999999, min(0.999999, rho)))
    s = 1.06 / math.sqrt(len(pairs) - 3)
    return Estimate(rho, math.tanh(z - Z * s), math.tanh(z + Z * s))


def study_p_s(p_s2s: float, p_u2s: float) -> float:
    """The study's P_s of a chain: the finite-horizon share of its Fig. 3 (1,000 steps), not the stationary value.

    ``E = π + (p_1 − π)(1 − λ^n)/(n(1 − λ))`` with ``p_1 = P_u2s``, ``λ = P_s2s − P_u2s``, ``n = 1000``
    (:func:`..models.vision_table.finite_horizon_p_s`): 0.368 for ``P_s2s = 1, P_u2s = 0.001``,
    where the stationary value is 1 and the study's 100-object Monte Carlo gave 0.3304 (one
    object's share there has an SE of about 0.3, so 0.3304 is within 1.3 SE of 0.368).
    """
    from ..models.vision_table import finite_horizon_p_s

    return float(finite_horizon_p_s(p_s2s, p_u2s, FIG3_STEPS))


# --------------------------------------------------------------------------- decisions
def _open(e: Estimate, verdict: str) -> str:
    """``undecided`` becomes ``not measured`` where censoring removed the side that would decide."""
    return "not measured" if verdict == "undecided" and e.bound is not None else verdict


def inside(s: float, e: Estimate, tolerance: float = 0.005) -> str:
    """The study's number ``s`` inside our CI widened by ``tolerance`` (its rounding)."""
    if not e.finite or e.bound == "?":
        return "not measured"
    lo, hi = e.valid
    if s < lo - tolerance or s > hi + tolerance:
        return "differs"
    if e.low - tolerance <= s <= e.high + tolerance:
        return "agrees"
    return "not measured"  # only inside the half a bound leaves open


def above(e: Estimate, threshold: float) -> str:
    """Claim: the true value is above ``threshold``."""
    if not (math.isfinite(e.low) and math.isfinite(e.high)):
        return "not measured"
    lo, hi = e.valid
    if lo > threshold:
        return "agrees"
    if hi < threshold:
        return "differs"
    return _open(e, "undecided")


def below(e: Estimate, threshold: float) -> str:
    """Claim: the true value is below ``threshold``."""
    v = above(e, threshold)
    return {"agrees": "differs", "differs": "agrees"}.get(v, v)


def within(e: Estimate, low: float, high: float) -> str:
    """Claim: the true value lies in ``[low, high]`` (an equivalence margin)."""
    if not (math.isfinite(e.low) and math.isfinite(e.high)):
        return "not measured"
    lo, hi = e.valid
    if low <= lo and hi <= high:
        return "agrees"
    if hi < low or lo > high:
        return "differs"
    return _open(e, "undecided")


def every(verdicts: Iterable[str]) -> str:
    """All items must agree: any ``differs`` → differs; all ``agrees`` → agrees; else undecided / not measured."""
    vs = list(verdicts)
    if not vs:
        return "not measured"
    if "differs" in vs:
        return "differs"
    if all(v == "agrees" for v in vs):
        return "agrees"
    return "undecided" if "undecided" in vs else "not measured"


def best_of(others_over_x: Sequence[Estimate]) -> str:
    """Claim: x is the best (fastest) of the candidates, each ``e`` = t_j / t_x for another candidate j.

    ``agrees`` when every CI lies above 1, each at 95 % (all must hold: an intersection–union test
    needs no correction); ``differs`` when some j is significantly faster than x at the family-wise
    95 % level (its CI, widened to :func:`family_z` of the number of candidates, lies below 1 — one
    significant result among many happens by chance, and the fastest other is the minimum of noisy
    means); otherwise ``undecided`` (``not measured`` where censoring leaves it open).
    """
    es = list(others_over_x)
    if not es:
        return "not measured"
    single = every(above(e, 1.0) for e in es)
    if single == "agrees":
        return "agrees"
    z = family_z(len(es))
    if any(below(widened(e, z), 1.0) == "agrees" for e in es):
        return "differs"
    return "undecided" if single == "differs" else single


def covering(verdict: str, measured: Iterable[str], named: Sequence[str], each: bool = True) -> tuple[str, str]:
    """A claim over the worlds ``named`` with some not run: its verdict on those run becomes ``not measured``.

    ``each``: the claim holds world by world ("in every world"), so a contradiction found in the
    worlds run stands; otherwise (a mean or an extreme over all of them) it does not either.
    """
    seen = set(measured)
    got = [w for w in named if w in seen]
    missing = [w for w in named if w not in seen]
    if not missing:
        return verdict, ""
    note = f"measured in {len(got)} of the {len(named)} worlds it names (missing {', '.join(missing)})"
    if verdict == "differs" and each:
        return verdict, note
    return "not measured", note + f"; in those: {verdict}"
