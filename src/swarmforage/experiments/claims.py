"""The study's claims (its section IV), each with the study's number, ours with a 95 % CI and a verdict by a written rule.

A :class:`StudyClaim` holds the study's statement in its own terms and its number as the
study gives it, the experiment whose table measures it, the rule that decides the verdict,
and ``check(table) -> Finding``. A :class:`Finding` is our value (with its 95 % CI where it
has one; ``>=`` / ``<=`` where censored runs make it a bound), the verdict and a note where
they differ. Verdicts:

``agrees``        the rule holds for our measurement;
``differs``       it does not (the note says how, and where it can, why);
``not measured``  the table lacks the data (e.g. a ``--quick`` grid without that world or gain).

Rules used below (each claim names its own):

- *number inside the CI*: the study's number lies inside our 95 % CI, widened by the
  rounding of the study's number (a percentage given as a whole number is ±0.5 %, i.e. ±0.005
  on a ratio), or within a stated tolerance for numbers the study reads off a figure;
- *order*: an ordering of means (faster / slower / best) holds for our means; ties are not
  agreement;
- *every world*: the condition holds in every world measured (the note says how many of the
  study's ten that is).

Ratios of two means use :func:`.stats.ratio_ci` (both means' errors, log-scale delta method).
Where the study's text does not say whether a figure is N0-Q1 or N100-Q40, both are shown and
the claim agrees if either matches; the note says which. The list :data:`CLAIMS` is checked
against a fixture of the study's statements by ``tests/test_experiments_claims.py``, so a claim
cannot change silently.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Collection, Iterable, Sequence

import numpy as np

from ..worlds import WORLDS
from .algorithms import BEST_GAINS, display_name
from .stats import ratio_ci, spearman, wilson
from .tables import Table, ratio_bound, row_summary

__all__ = ["VERDICTS", "Finding", "StudyClaim", "ClaimResult", "CLAIMS", "claims_of", "check_claims"]

#: The three verdicts.
VERDICTS = ("agrees", "differs", "not measured")
WORLDS_50 = tuple(w for w in WORLDS if w.endswith("50m"))
WORLDS_100 = tuple(w for w in WORLDS if w.endswith("100m"))
#: Half a percentage point: the rounding of a percentage the study gives as a whole number, on a ratio.
ROUNDING = 0.005
#: Tolerance for a number the study reads off its figures (a bar or a curve), on a ratio of times.
FIGURE_TOLERANCE = 0.10


@dataclass(frozen=True)
class Finding:
    """What our table says about one claim."""

    verdict: str
    ours: str
    note: str = ""

    def __post_init__(self):
        if self.verdict not in VERDICTS:
            raise ValueError(f"verdict {self.verdict!r} must be one of {VERDICTS}")


def _unmeasured(why: str = "the table has no runs for it") -> Finding:
    return Finding("not measured", "-", why)


@dataclass(frozen=True)
class StudyClaim:
    """One claim of the study: its words and number, the rule of the verdict, and the check."""

    key: str
    experiment: str
    statement: str
    study: str
    rule: str
    check: Callable[[Table], Finding]


@dataclass(frozen=True)
class ClaimResult:
    claim: StudyClaim
    finding: Finding


# --------------------------------------------------------------------------- helpers
def _rows(tab: Table, part: str) -> tuple[dict, ...]:
    try:
        return tab.part(part).rows
    except KeyError:
        return ()


def _index(rows: Iterable[dict], *keys: str) -> dict[tuple, dict]:
    return {tuple(r.get(k) for k in keys): r for r in rows}


def _ratio(a: dict | None, b: dict | None) -> tuple[float, float, float, str | None] | None:
    """``mean(a)/mean(b)`` of two time rows with CI and bound, or ``None`` if either is missing."""
    if a is None or b is None or not (math.isfinite(a["mean_t90"]) and math.isfinite(b["mean_t90"])):
        return None
    r, lo, hi = ratio_ci(row_summary(a), row_summary(b))
    return r, lo, hi, ratio_bound(a["censored"] > 0, b["censored"] > 0)


def _fmt(value: float, low: float = math.nan, high: float = math.nan, bound: str | None = None, digits: int = 2) -> str:
    if not math.isfinite(value):
        return "-"
    text = ("" if bound in (None, "?") else bound) + f"{value:.{digits}f}"
    if math.isfinite(low) and math.isfinite(high):
        text += f" [{low:.{digits}f}, {high:.{digits}f}]"
    return text + (" (bound unknown: both censored)" if bound == "?" else "")


def _inside(value: float, low: float, high: float, tolerance: float = ROUNDING) -> bool:
    return math.isfinite(low) and math.isfinite(high) and low - tolerance <= value <= high + tolerance


def _coverage(worlds: Sequence[str], of: Collection[str] = WORLDS) -> str:
    return "" if len(worlds) == len(of) else f"over {len(worlds)} of the study's {len(of)} worlds"


def _join(*parts: str) -> str:
    return "; ".join(p for p in parts if p)


# --------------------------------------------------------------------------- gains
def _ranking(tab: Table, comm: str) -> tuple[dict, ...]:
    return _rows(tab, f"ranking_{comm}")


def _gains_best(tab: Table) -> Finding:
    ranking = _ranking(tab, "n100q40")
    place = next((r for r in ranking if r["gains"] == BEST_GAINS), None)
    if place is None:
        return _unmeasured("no N100-Q40 ranking with A4m100d-R1m10d")
    worlds = {r["world"] for r in _rows(tab, "per_world") if r["algorithm"] == "n100q40"}
    ours = f"rank {place['rank']} of {len(ranking)} (score {place['score']:g})"
    note = _join(_coverage(sorted(worlds)), "" if place["rank"] == 1 else f"our first: {ranking[0]['gains']}",
                 f"grid of {len(ranking)} combinations, not 900" if len(ranking) != 900 else "")
    return Finding("agrees" if place["rank"] == 1 else "differs", ours, note)


def _gain_parts(gains: str) -> tuple[float, float, float, float]:
    from ..config import parse_gains

    return parse_gains(gains)


def _clustered(tab: Table) -> Finding:
    rows = [r for r in _rows(tab, "per_world") if not r["world"].startswith("Uniform") and math.isfinite(r["rank"])]
    if len({r["gains"] for r in rows}) < 3:
        return _unmeasured("needs three or more gain combinations in a clustered world")
    a = [math.log(_gain_parts(r["gains"])[0] * _gain_parts(r["gains"])[1]) for r in rows]
    rep = [math.log(_gain_parts(r["gains"])[2] * _gain_parts(r["gains"])[3]) for r in rows]
    ranks = [r["rank"] for r in rows]
    rho_a, rho_r = spearman(a, ranks), spearman(rep, ranks)
    ok = rho_a < 0 and rho_r > 0
    return Finding("agrees" if ok else "differs",
                   f"Spearman ρ(rank, ln a_m·a_d) = {rho_a:+.2f}, ρ(rank, ln r_m·r_d) = {rho_r:+.2f}",
                   _coverage(sorted({r['world'] for r in rows}), tuple(w for w in WORLDS if not w.startswith("Uniform"))))


def _am4_vs_am10(tab: Table) -> Finding:
    rows = [r for r in _rows(tab, "per_world") if math.isfinite(r["rank"])]
    by = {m: [r["rank"] for r in rows if _gain_parts(r["gains"])[0] == m] for m in (4.0, 10.0)}
    if not by[4.0] or not by[10.0]:
        return _unmeasured("the grid has no a_m = 4 or no a_m = 10 combination (the --quick grid has a_m in {1, 4})")
    m4, m10 = float(np.mean(by[4.0])), float(np.mean(by[10.0]))
    return Finding("agrees" if m4 < m10 else "differs", f"mean per-world rank: a_m = 4 {m4:.1f}, a_m = 10 {m10:.1f}")


# --------------------------------------------------------------------------- queue
def _queue_means(tab: Table) -> dict[str, tuple[float, float, float, str | None]]:
    """Per algorithm: mean over worlds of t/t_RW with a CI from the per-world ratio CIs (independent worlds)."""
    rows = _rows(tab, "per_world")
    idx = _index(rows, "world", "algorithm")
    out = {}
    for a in dict.fromkeys(r["algorithm"] for r in rows):
        ratios = [x for w in dict.fromkeys(r["world"] for r in rows) if (x := _ratio(idx.get((w, a)), idx.get((w, "rw"))))]
        ratios = [x for x in ratios if math.isfinite(x[1])]
        if not ratios:
            continue
        # each world's CI half-width on the log scale gives its se; the mean's se is the root of the summed squares / W
        mean = float(np.mean([x[0] for x in ratios]))
        se = math.sqrt(sum(((x[2] - x[1]) / (2 * 1.959964)) ** 2 for x in ratios)) / len(ratios)
        bounds = {x[3] for x in ratios if x[3] is not None}
        out[a] = (mean, mean - 1.959964 * se, mean + 1.959964 * se,
                  None if not bounds else (bounds.pop() if len(bounds) == 1 else "?"))
    return out


def _queue_worlds(tab: Table) -> str:
    return _coverage(sorted({r["world"] for r in _rows(tab, "per_world")}))


def _q1_as_rw(tab: Table) -> Finding:
    m = _queue_means(tab).get("n100q1")
    if m is None:
        return _unmeasured()
    ok = abs(m[0] - 1.0) <= FIGURE_TOLERANCE or _inside(1.0, m[1], m[2], 0.0)
    return Finding("agrees" if ok else "differs", "t/RW " + _fmt(*m), _queue_worlds(tab))


def _q_improves(tab: Table) -> Finding:
    m = _queue_means(tab)
    queues = [f"n100q{q}" for q in (8, 20, 40, 80, 120)]
    if "n100q1" not in m or not any(q in m for q in queues):
        return _unmeasured()
    worse = [display_name(q) for q in queues if q in m and not m[q][0] < m["n100q1"][0]]
    ours = ", ".join(f"{display_name(q)} {m[q][0]:.2f}" for q in ["n100q1"] + queues if q in m)
    return Finding("differs" if worse else "agrees", "mean t/RW: " + ours,
                   _join(_queue_worlds(tab), f"not below Q1: {', '.join(worse)}" if worse else ""))


def _large_q_worse(tab: Table) -> Finding:
    m = _queue_means(tab)
    if not all(q in m for q in ("n100q40", "n100q80", "n100q120")):
        return _unmeasured()
    ok = m["n100q80"][0] > m["n100q40"][0] and m["n100q120"][0] > m["n100q40"][0]
    return Finding("agrees" if ok else "differs",
                   f"mean t/RW: Q40 {m['n100q40'][0]:.3f}, Q80 {m['n100q80'][0]:.3f}, Q120 {m['n100q120'][0]:.3f}",
                   _queue_worlds(tab))


def _q40_best(tab: Table) -> Finding:
    m = {a: v for a, v in _queue_means(tab).items() if a.startswith("n100q")}
    if "n100q40" not in m:
        return _unmeasured()
    best = min(m, key=lambda a: m[a][0])
    return Finding("agrees" if best == "n100q40" else "differs",
                   f"lowest mean t/RW: {display_name(best)} {m[best][0]:.3f} (Q40 {m['n100q40'][0]:.3f})",
                   _queue_worlds(tab))


# --------------------------------------------------------------------------- foraging
def _foraging_ratio(tab: Table, world: str, a: str):
    idx = _index(_rows(tab, "per_world"), "world", "algorithm")
    return _ratio(idx.get((world, a)), idx.get((world, "rw")))


def _repatt_faster(tab: Table) -> Finding:
    found = {a: {w: x for w in WORLDS if (x := _foraging_ratio(tab, w, a))} for a in ("n0q1", "n100q40")}
    if not any(found.values()):
        return _unmeasured()
    slower = [f"{display_name(a)} in {w}" for a, v in found.items() for w, x in v.items() if not x[0] < 1.0]
    certain = sum(x[2] < 1.0 for v in found.values() for x in v.values())
    total = sum(len(v) for v in found.values())
    ours = "; ".join(f"{display_name(a)} t/RW {min(x[0] for x in v.values()):.2f}–{max(x[0] for x in v.values()):.2f}"
                     for a, v in found.items() if v)
    worlds = sorted({w for v in found.values() for w in v})
    return Finding("differs" if slower else "agrees", ours,
                   _join(_coverage(worlds), f"95 % CI below 1 in {certain} of {total} cases",
                         f"not faster: {', '.join(slower)}" if slower else ""))


def _improvement_check(worlds: Sequence[str], study: Sequence[float], algorithms: Sequence[str]) -> Callable[[Table], Finding]:
    """The study's t/RW per world (from its % improvements) inside our CI, for any of ``algorithms``."""
    def check(tab: Table) -> Finding:
        parts, agree_with, seen = [], [], set()
        for a in algorithms:
            hits = 0
            texts = []
            for w, s in zip(worlds, study):
                x = _foraging_ratio(tab, w, a)
                if x is None:
                    continue
                seen.add(w)
                hits += _inside(s, x[1], x[2])
                texts.append(f"{w} {_fmt(*x)}")
            if texts:
                parts.append(f"{display_name(a)}: " + ", ".join(texts))
                if hits == len(texts):
                    agree_with.append(display_name(a))
        if not parts:
            return _unmeasured()
        both = len(algorithms) > 1
        note = _join("the study's text does not say whether N0-Q1 or N100-Q40; both shown" if both else "",
                     f"agrees for {', '.join(agree_with)}" if agree_with and both else "",
                     _coverage(sorted(seen), worlds) if len(worlds) > 1 else "")
        return Finding("agrees" if agree_with else "differs", "; ".join(parts), note)

    return check


def _weakest_50m(tab: Table) -> Finding:
    if _foraging_ratio(tab, "Uniform50m", "n0q1") is None and _foraging_ratio(tab, "Uniform50m", "n100q40") is None:
        return _unmeasured("Uniform50m (with RW and RepAtt) not run")
    parts, verdicts = [], []
    for a in ("n0q1", "n100q40"):
        vals = {w: x for w in WORLDS_50 if (x := _foraging_ratio(tab, w, a))}
        if not vals:
            continue
        weakest = max(vals, key=lambda w: vals[w][0])
        u = vals.get("Uniform50m")
        ok = weakest == "Uniform50m" and u is not None and _inside(0.67, u[1], u[2])
        verdicts.append(ok)
        parts.append(f"{display_name(a)}: weakest {weakest} ({_fmt(*vals[weakest])})")
    if not parts:
        return _unmeasured()
    return Finding("agrees" if any(verdicts) else "differs", "; ".join(parts),
                   "the study's text does not say whether N0-Q1 or N100-Q40; both shown")


def _noise_cost(tab: Table) -> Finding:
    """Improvement I = 1 − t/t_RW; the cost of noise in a world = 1 − I(N100-Q40) / I(N0-Q1)."""
    cost = {}
    for w in WORLDS:
        a, b = _foraging_ratio(tab, w, "n100q40"), _foraging_ratio(tab, w, "n0q1")
        if a and b and b[0] < 1.0:
            cost[w] = 1.0 - (1.0 - a[0]) / (1.0 - b[0])
    if not cost:
        return _unmeasured()
    lo_w, hi_w = min(cost, key=lambda w: cost[w]), max(cost, key=lambda w: cost[w])
    ok = (abs(cost[lo_w] - 0.08) <= FIGURE_TOLERANCE and abs(cost[hi_w] - 0.43) <= FIGURE_TOLERANCE)
    return Finding("agrees" if ok else "differs",
                   f"from {cost[lo_w]:.0%} ({lo_w}) to {cost[hi_w]:.0%} ({hi_w})",
                   _join(_coverage(sorted(cost)), "cost = 1 − (1 − t_N100-Q40/t_RW) / (1 − t_N0-Q1/t_RW)"))


def _range_check(algorithm: str, low: float, high: float) -> Callable[[Table], Finding]:
    def check(tab: Table) -> Finding:
        vals = {w: x for w in WORLDS if (x := _foraging_ratio(tab, w, algorithm))}
        if not vals:
            return _unmeasured()
        wmin, wmax = min(vals, key=lambda w: vals[w][0]), max(vals, key=lambda w: vals[w][0])
        ok = _inside(low, vals[wmin][1], vals[wmin][2]) and _inside(high, vals[wmax][1], vals[wmax][2])
        return Finding("agrees" if ok else "differs",
                       f"from {_fmt(*vals[wmin])} ({wmin}) to {_fmt(*vals[wmax])} ({wmax})", _coverage(sorted(vals)))

    return check


# --------------------------------------------------------------------------- robustness
_STUDY_VARIABILITY = {"rw": 7.91, "alns": 1.49, "n0q1": 1.90, "n100q40": 2.91}


def _variability(tab: Table) -> Finding:
    rows = {r["algorithm"]: r for r in _rows(tab, "variability")}
    if not rows:
        return _unmeasured()
    parts, misses = [], []
    for a, s in _STUDY_VARIABILITY.items():
        r = rows.get(a)
        if r is None:
            continue
        parts.append(f"{display_name(a)} {_fmt(r['variability'], r['var_ci_low'], r['var_ci_high'], r.get('bound'))}")
        if not _inside(s, r["var_ci_low"], r["var_ci_high"], 0.005):
            misses.append(display_name(a))
    worlds = max(r["worlds"] for r in rows.values())
    return Finding("differs" if misses else "agrees", "; ".join(parts),
                   _join("" if worlds == 10 else f"over {worlds} of the study's 10 worlds",
                         f"outside our CI: {', '.join(misses)}" if misses else ""))


def _uniform50_fastest(tab: Table) -> Finding:
    rows = _rows(tab, "variability")
    if not rows:
        return _unmeasured()
    if not any(r["world"] == "Uniform50m" for r in _rows(tab, "per_world")):
        return _unmeasured("Uniform50m not among the worlds run")
    others = [f"{display_name(r['algorithm'])}: {r['best_world']}" for r in rows if r["best_world"] != "Uniform50m"]
    return Finding("differs" if others else "agrees",
                   "fastest world: " + ", ".join(f"{display_name(r['algorithm'])} {r['best_world']}" for r in rows),
                   _coverage(sorted({r["world"] for r in _rows(tab, "per_world")})))


# --------------------------------------------------------------------------- scalability
def _eff(tab: Table, algorithm: str, world: str | None = None, n_min: int = 2) -> list[dict]:
    return [r for r in _rows(tab, "efficiency") if r["algorithm"] == algorithm and r["n_robots"] >= n_min
            and (world is None or r["world"] == world) and math.isfinite(r["E_r"])]


def _er(r: dict) -> str:
    return f"{_fmt(r['E_r'], r['E_r_low'], r['E_r_high'], r.get('E_r_bound'))} ({r['world']}, n = {r['n_robots']})"


def _scal_worlds(tab: Table) -> str:
    return _coverage(sorted({r["world"] for r in _rows(tab, "efficiency")}))


def _n0q1_peak(tab: Table) -> Finding:
    rows = _eff(tab, "n0q1")
    if not rows:
        return _unmeasured()
    best = max(rows, key=lambda r: r["E_r"])
    ok = _inside(5.82, best["E_r_low"], best["E_r_high"], 0.005)
    return Finding("agrees" if ok else "differs", "largest E_r " + _er(best),
                   _join(_scal_worlds(tab), "sizes " + ", ".join(map(str, sorted({r['n_robots'] for r in rows})))))


def _n100q40_above_2(tab: Table) -> Finding:
    rows = _eff(tab, "n100q40")
    if not rows:
        return _unmeasured()
    best = max(rows, key=lambda r: r["E_r"])
    share, lo, hi = wilson(sum(r["E_r"] > 2 for r in rows), len(rows))
    return Finding("agrees" if best["E_r"] > 2 else "differs", "largest E_r " + _er(best),
                   _join(_scal_worlds(tab), f"E_r > 2 in {share:.0%} [{lo:.0%}, {hi:.0%}] of (world, n > 1) cells",
                         "read as: N100-Q40's E_r rises above 2 (the study's words do not say at which n)"))


def _rw_holds(tab: Table) -> Finding:
    rows = _eff(tab, "rw")
    if not rows:
        return _unmeasured()
    best = max(rows, key=lambda r: r["E_r"])
    ok = best["E_r_low"] <= 1.0 + FIGURE_TOLERANCE
    return Finding("agrees" if ok else "differs", "largest E_r " + _er(best), _scal_worlds(tab))


def _uniform100m(tab: Table) -> Finding:
    rw = sorted(_eff(tab, "rw", "Uniform100m"), key=lambda r: r["n_robots"])
    rep = _eff(tab, "n0q1", "Uniform100m") + _eff(tab, "n100q40", "Uniform100m")
    if len(rw) < 3 or not rep:
        return _unmeasured("Uniform100m not run (the --quick grid runs One50m only)")
    rho = spearman([r["n_robots"] for r in rw], [r["E_r"] for r in rw])
    low = min(rep, key=lambda r: r["E_r"])
    ok = rho < 0 and low["E_r"] > 1.0
    return Finding("agrees" if ok else "differs",
                   f"RW: Spearman ρ(n, E_r) = {rho:+.2f}; RepAtt's smallest E_r {_er(low)}")


# --------------------------------------------------------------------------- vision-1d
def _v1d(tab: Table) -> list[dict]:
    return [r for r in _rows(tab, "per_point") if math.isfinite(r["forward_share"])]


def _v1d_rises(tab: Table) -> Finding:
    rows = _v1d(tab)
    rho = {rate: spearman([r["p_s"] for r in rows if r["rate_hz"] == rate],
                          [r["forward_share"] for r in rows if r["rate_hz"] == rate]) for rate in (1.0, 4.0)}
    rho = {k: v for k, v in rho.items() if math.isfinite(v)}
    if not rho:
        return _unmeasured()
    return Finding("agrees" if all(v > 0 for v in rho.values()) else "differs",
                   "Spearman ρ(P_s, forward share): " + ", ".join(f"{k:g} Hz {v:+.2f}" for k, v in rho.items()))


def _v1d_40hz(tab: Table) -> Finding:
    rows = _v1d(tab)
    idx = _index(rows, "rate_hz", "p_s2s", "p_u2s")
    diffs: dict[str, list[float]] = {"outer": [], "middle": []}
    for r in rows:
        if r["rate_hz"] != 40.0:
            continue
        slower = [idx.get((rate, r["p_s2s"], r["p_u2s"])) for rate in (1.0, 4.0)]
        slow = [s["forward_share"] for s in slower if s]
        if slow:
            band = "outer" if r["p_s"] < 0.2 or r["p_s"] > 0.9 else "middle"
            diffs[band].append(r["forward_share"] - float(np.mean(slow)))
    if not diffs["outer"] or not diffs["middle"]:
        return _unmeasured()
    outer, middle = float(np.mean(np.abs(diffs["outer"]))), float(np.mean(diffs["middle"]))
    ok = outer <= 0.02 and middle < -0.02
    return Finding("agrees" if ok else "differs",
                   f"40 Hz minus 1/4 Hz forward share: mean |difference| {outer:.3f} for P_s < 0.2 or > 0.9, "
                   f"mean difference {middle:+.3f} for 0.2 ≤ P_s ≤ 0.9")


def _v1d_s2s(tab: Table) -> Finding:
    rows = [r for r in _v1d(tab) if r["rate_hz"] == 40.0]
    idx = {(round(r["p_s2s"], 6), round(r["p_u2s"], 6)): r for r in rows}
    wins = pairs = 0
    for r in rows:
        mirror = idx.get((round(1.0 - r["p_u2s"], 6), round(1.0 - r["p_s2s"], 6)))  # same P_s (module docstring)
        if mirror is None or not r["p_s2s"] > mirror["p_s2s"]:
            continue
        pairs += 1
        wins += r["forward_share"] > mirror["forward_share"]
    if not pairs:
        return _unmeasured()
    share, lo, hi = wilson(wins, pairs)
    return Finding("agrees" if share > 0.5 else "differs",
                   f"high P_s2s ahead in {wins} of {pairs} pairs of equal P_s ({share:.0%} [{lo:.0%}, {hi:.0%}])",
                   "pairs (P_s2s, P_u2s) = (a, b) and (1 − b, 1 − a) have the same P_s")


# --------------------------------------------------------------------------- vision-foraging
def _vf(tab: Table) -> list[dict]:
    return [r for r in _rows(tab, "per_point") if math.isfinite(r["normalised"])]


def _vf_repatt_beats_rw(tab: Table) -> Finding:
    rows = _vf(tab)
    idx = _index(rows, "world", "algorithm", "rate_hz", "p_s2s", "p_u2s")
    wins = cells = 0
    for r in rows:
        if r["algorithm"] == "rw" or r["p_s"] < 0.1:
            continue
        rw = idx.get((r["world"], "rw", r["rate_hz"], r["p_s2s"], r["p_u2s"]))
        if rw is not None:
            cells += 1
            wins += r["mean_t90"] < rw["mean_t90"]
    if not cells:
        return _unmeasured()
    share, lo, hi = wilson(wins, cells)
    return Finding("agrees" if wins == cells else "differs",
                   f"RepAtt faster in {wins} of {cells} (world, rate, chain, algorithm) cells with P_s ≥ 0.1 "
                   f"({share:.0%} [{lo:.0%}, {hi:.0%}])", _coverage(sorted({r['world'] for r in rows}), _VF_WORLDS))


_VF_WORLDS = ("One50m", "One100m", "Uniform50m", "Uniform100m")


def _slowdown(rows: list[dict], algorithm: str, world: str, rate: float, p_max: float = 1.01,
              p_min: float = -1.0) -> float:
    vals = [r["normalised"] for r in rows if r["algorithm"] == algorithm and r["world"] == world
            and r["rate_hz"] == rate and p_min <= r["p_s"] < p_max]
    return float(np.mean(vals)) if vals else math.nan


def _vf_rw_hurt(tab: Table) -> Finding:
    rows = _vf(tab)
    cells = {(w, rate): _slowdown(rows, "rw", w, rate) for w in _VF_WORLDS for rate in (1.0, 4.0, 40.0)}
    cells = {k: v for k, v in cells.items() if math.isfinite(v)}
    if not cells:
        return _unmeasured()
    worst = max(cells, key=lambda c: cells[c])
    high = [(w, rate, _slowdown(rows, "rw", w, rate, p_min=0.2)) for w in ("One50m", "One100m") for rate in (4.0, 40.0)]
    high = [h for h in high if math.isfinite(h[2])]
    calm = all(h[2] <= 1.0 + FIGURE_TOLERANCE for h in high)
    ok = worst[0].startswith("Uniform") and worst[1] == 1.0 and calm
    return Finding("agrees" if ok else "differs",
                   f"RW slowest (mean t/t_ref over chains) in {worst[0]} at {worst[1]:g} Hz ({cells[worst]:.2f}); "
                   "single-cluster worlds at 4/40 Hz with P_s ≥ 0.2: " +
                   (", ".join(f"{w} {r:g} Hz {v:.2f}" for w, r, v in high) or "-"),
                   _coverage(sorted({w for w, _ in cells}), _VF_WORLDS))


def _vf_repatt_sensitive(tab: Table) -> Finding:
    rows = _vf(tab)
    out = {}
    for w in _VF_WORLDS:
        for a in ("n0q1", "n100q40"):
            perfect = _slowdown(rows, a, w, 40.0, p_min=0.999)
            small = _slowdown(rows, a, w, 40.0, p_max=0.999, p_min=0.8)
            if math.isfinite(perfect) and math.isfinite(small):
                out[(w, a)] = small / perfect
    if not out:
        return _unmeasured("needs chains with 0.8 ≤ P_s < 1 and perfect vision at 40 Hz")
    one = [v for (w, _), v in out.items() if w.startswith("One")]
    uni = [v for (w, _), v in out.items() if w.startswith("Uniform")]
    hurt = all(v > 1.0 for v in out.values())
    more = (float(np.mean(one)) > float(np.mean(uni))) if one and uni else None
    ok = hurt and more is not False
    return Finding("agrees" if ok else "differs",
                   "t(0.8 ≤ P_s < 1) / t(P_s = 1) at 40 Hz: " +
                   ", ".join(f"{display_name(a)} {w} {v:.2f}" for (w, a), v in out.items()),
                   _join("single-cluster vs uniform not compared (one kind of world run)" if more is None else "",
                         _coverage(sorted({w for w, _ in out}), _VF_WORLDS)))


def _vf_rate(tab: Table) -> Finding:
    rows = _vf(tab)
    texts, ok, any_ = [], True, False
    if not any(r["algorithm"] == "n0q1" and r["world"].startswith("One") for r in rows):
        return _unmeasured("no N0-Q1 runs in a single-cluster world")
    for w in ("One50m", "One100m"):
        for a in ("n0q1", "rw", "n100q40"):
            fast, slow = _slowdown(rows, a, w, 40.0), _slowdown(rows, a, w, 1.0)
            if not (math.isfinite(fast) and math.isfinite(slow)):
                continue
            any_ = True
            texts.append(f"{display_name(a)} {w} {fast / slow:.2f}")
            ok &= (fast > slow) if a == "n0q1" else (fast <= slow * (1.0 + FIGURE_TOLERANCE))
    if not any_:
        return _unmeasured()
    return Finding("agrees" if ok else "differs", "t(40 Hz) / t(1 Hz), mean over chains: " + ", ".join(texts))


# --------------------------------------------------------------------------- the list
_INSIDE = "agrees if the study's number is inside our 95 % CI (±0.005 for its rounding to whole %)"
_BOTH = " for N0-Q1 or N100-Q40 (the text does not say which)"

CLAIMS: tuple[StudyClaim, ...] = (
    StudyClaim("gains-best", "gains",
               "Summing per-world ranks of the N100-Q40 mean t_90 over the ten worlds, A4m100d-R1m10d ranks first of "
               "the 900 gain combinations", "rank 1 of 900",
               "agrees if A4m100d-R1m10d has the lowest rank sum in our N100-Q40 ranking", _gains_best),
    StudyClaim("gains-clustered", "gains",
               "In clustered worlds larger attraction gains and smaller repulsion gains do better",
               "qualitative (Fig. 5a/5b)",
               "agrees if, over the clustered worlds' per-world ranks, Spearman ρ with ln(a_m·a_d) < 0 and with "
               "ln(r_m·r_d) > 0", _clustered),
    StudyClaim("gains-am4", "gains", "a_m = 4 does better than a_m = 10", "qualitative (Fig. 5a/5b)",
               "agrees if the mean per-world rank of combinations with a_m = 4 is below that with a_m = 10",
               _am4_vs_am10),
    StudyClaim("queue-q1", "queue", "N100-Q1 performs about as Random Walk", "t/RW ≈ 1 (Fig. 5c)",
               "agrees if our mean over worlds of t/RW is within ±0.10 of 1 (read off a figure) or its CI holds 1",
               _q1_as_rw),
    StudyClaim("queue-improve", "queue", "Every queue size Q in {8, 20, 40, 80, 120} improves on Q1 under noise",
               "qualitative (Fig. 5c)", "agrees if each N100-Q's mean t/RW over worlds is below N100-Q1's",
               _q_improves),
    StudyClaim("queue-large", "queue", "Q80 and Q120 do worse than Q40", "qualitative (Fig. 5c)",
               "agrees if both have a larger mean t/RW over worlds than Q40", _large_q_worse),
    StudyClaim("queue-best", "queue", "Q40 is the best queue size over the ten worlds", "Q40 best (Fig. 5c)",
               "agrees if N100-Q40 has the lowest mean t/RW over worlds of the N100 settings", _q40_best),
    StudyClaim("foraging-faster", "foraging",
               "RepAtt (N0-Q1 and N100-Q40) is faster than RW in every world of both sizes", "t/RW < 1 in 10 of 10",
               "agrees if both RepAtt settings have mean t/RW < 1 in every world run", _repatt_faster),
    StudyClaim("foraging-one50m", "foraging", "One50m: RepAtt improves on RW by 77 %", "t/RW = 0.23",
               _INSIDE + _BOTH, _improvement_check(("One50m",), (0.23,), ("n0q1", "n100q40"))),
    StudyClaim("foraging-one50m-alns", "foraging", "One50m: ALNS improves on RW by 90 %", "t/RW = 0.10",
               _INSIDE, _improvement_check(("One50m",), (0.10,), ("alns",))),
    StudyClaim("foraging-weakest50m", "foraging",
               "The weakest RepAtt improvement among the 50 m worlds is Uniform50m, 33 %", "Uniform50m, t/RW = 0.67",
               "agrees if Uniform50m has the largest t/RW of the 50 m worlds and 0.67 is inside its CI" + _BOTH,
               _weakest_50m),
    StudyClaim("foraging-repatt100m", "foraging",
               "100 m worlds: RepAtt improves on RW by 83, 63, 37, 71 and 32 % (One, Two, Four, Half, Uniform)",
               "t/RW = 0.17, 0.37, 0.63, 0.29, 0.68", _INSIDE + " in all five worlds," + _BOTH,
               _improvement_check(WORLDS_100, (0.17, 0.37, 0.63, 0.29, 0.68), ("n0q1", "n100q40"))),
    StudyClaim("foraging-alns100m", "foraging",
               "100 m worlds: ALNS improves on RW by 94, 88, 79, 90 and 70 % (One, Two, Four, Half, Uniform)",
               "t/RW = 0.06, 0.12, 0.21, 0.10, 0.30", _INSIDE + " in all five worlds",
               _improvement_check(WORLDS_100, (0.06, 0.12, 0.21, 0.10, 0.30), ("alns",))),
    StudyClaim("foraging-noise", "foraging",
               "Noise (N100-Q40 against N0-Q1) reduces RepAtt's improvement by 8 % (Uniform100m) up to 43 % (One100m)",
               "8 % to 43 %",
               "agrees if our smallest and largest cost over the worlds are within ±10 points of 8 % and 43 % "
               "(read across figures)", _noise_cost),
    StudyClaim("foraging-n100-range", "foraging", "N100-Q40 takes 30 % to 77 % of RW's time over the worlds",
               "t/RW from 0.30 to 0.77",
               "agrees if 0.30 is inside the CI of our fastest world and 0.77 inside that of our slowest",
               _range_check("n100q40", 0.30, 0.77)),
    StudyClaim("foraging-alns-range", "foraging", "ALNS takes 6 % to 31 % of RW's time over the worlds",
               "t/RW from 0.06 to 0.31",
               "agrees if 0.06 is inside the CI of our fastest world and 0.31 inside that of our slowest",
               _range_check("alns", 0.06, 0.31)),
    StudyClaim("robustness-variability", "robustness",
               "Variability (largest over smallest mean t_90 across the ten worlds): RW 7.91, ALNS 1.49, N0-Q1 1.90, "
               "N100-Q40 2.91", "7.91, 1.49, 1.90, 2.91",
               "agrees if each study value is inside our 95 % CI of that algorithm's variability", _variability),
    StudyClaim("robustness-uniform50m", "robustness", "Uniform50m is the fastest world for every algorithm",
               "Uniform50m for all four", "agrees if Uniform50m has the smallest mean t_90 for every algorithm",
               _uniform50_fastest),
    StudyClaim("scalability-n0q1", "scalability", "N0-Q1 reaches a relative efficiency E_r of 5.82", "E_r = 5.82",
               "agrees if 5.82 is inside the 95 % CI of our largest N0-Q1 E_r", _n0q1_peak),
    StudyClaim("scalability-n100q40", "scalability", "N100-Q40 keeps E_r above 2", "E_r > 2",
               "agrees if N100-Q40's largest E_r is above 2", _n100q40_above_2),
    StudyClaim("scalability-rw", "scalability", "Random Walk at best holds E_r ≈ 1", "E_r ≈ 1 at best",
               "agrees if the lower CI bound of RW's largest E_r (n > 1) is at most 1.10", _rw_holds),
    StudyClaim("scalability-uniform100m", "scalability",
               "In Uniform100m RW's E_r falls steadily as n grows while RepAtt's stays above 1",
               "qualitative (Fig. 8)",
               "agrees if RW's E_r has Spearman ρ(n, E_r) < 0 in Uniform100m and every RepAtt E_r (n > 1) there is > 1",
               _uniform100m),
    StudyClaim("vision1d-rises", "vision-1d", "The share of forward moves rises with P_s at 1 and 4 Hz",
               "qualitative (Fig. 9)", "agrees if Spearman ρ(P_s, forward share) > 0 at 1 and at 4 Hz", _v1d_rises),
    StudyClaim("vision1d-40hz", "vision-1d",
               "At 40 Hz the share matches 1 and 4 Hz for P_s < 0.2 and P_s > 0.9 and is lower in between",
               "qualitative (Fig. 9)",
               "agrees if, chain by chain, 40 Hz minus the mean of 1 and 4 Hz averages within ±0.02 in absolute value "
               "outside 0.2–0.9 and below −0.02 inside", _v1d_40hz),
    StudyClaim("vision1d-s2s", "vision-1d",
               "At 40 Hz and equal P_s, high P_s2s with low P_u2s beats low P_s2s with high P_u2s",
               "qualitative (Fig. 9)",
               "agrees if the high-P_s2s chain has the larger forward share in more than half of the equal-P_s pairs",
               _v1d_s2s),
    StudyClaim("vision-foraging-beats", "vision-foraging",
               "RepAtt beats RW for P_s ≥ 0.1 in every world and vision rate", "qualitative (Fig. 10/11)",
               "agrees if both RepAtt settings have a smaller mean t_90 than RW with the same chain, rate and world in "
               "every cell with P_s ≥ 0.1", _vf_repatt_beats_rw),
    StudyClaim("vision-foraging-rw", "vision-foraging",
               "RW is hurt most in the uniform worlds at 1 Hz and, at higher rates and in the single-cluster worlds, "
               "not noticeably until P_s < 0.2", "qualitative (Fig. 10/11)",
               "agrees if RW's largest mean slowdown over chains is in a Uniform world at 1 Hz and, in One50m/One100m at "
               "4 and 40 Hz, its mean slowdown over chains with P_s ≥ 0.2 is at most 1.10", _vf_rw_hurt),
    StudyClaim("vision-foraging-repatt", "vision-foraging",
               "RepAtt is hurt by small drops of P_s, more in the single-cluster worlds", "qualitative (Fig. 10/11)",
               "agrees if, at 40 Hz, chains with 0.8 ≤ P_s < 1 are slower than P_s = 1 for both RepAtt settings in "
               "every world, and more so (on average) in the single-cluster worlds", _vf_repatt_sensitive),
    StudyClaim("vision-foraging-rate", "vision-foraging",
               "In the single-cluster worlds a higher vision rate slows N0-Q1 but not RW or N100-Q40",
               "qualitative (Fig. 10/11)",
               "agrees if, in One50m/One100m, N0-Q1's mean t over chains is larger at 40 Hz than at 1 Hz and RW's and "
               "N100-Q40's is at most 1.10 times their 1 Hz value", _vf_rate),
)


def claims_of(experiment: str) -> tuple[StudyClaim, ...]:
    """The study's claims an experiment's table measures (none for a user experiment)."""
    return tuple(c for c in CLAIMS if c.experiment == experiment)


def check_claims(experiment: str, table: Table) -> list[ClaimResult]:
    """Every claim of ``experiment`` checked against ``table``; a table that lacks a needed part is 'not measured'."""
    out = []
    for claim in claims_of(experiment):
        try:
            finding = claim.check(table)
        except (KeyError, ValueError, ZeroDivisionError, TypeError) as exc:
            finding = _unmeasured(f"could not be checked ({type(exc).__name__}: {exc})")
        out.append(ClaimResult(claim, finding))
    return out

