"""The study's claims (its section IV and figure captions), each with the study's number, ours and a verdict by a written rule.

A :class:`StudyClaim` holds the study's statement in its own terms and its number as the
study gives it, the experiment whose table measures it, the rule that decides the verdict
(with its tolerance and why), and ``check(table) -> Finding``; a claim with no quantity this
simulator measures has ``check = None`` and its rule says "not testable here, because …".
The decisions (number inside the CI, direction, equivalence margin, "every", censoring) are
those of :mod:`.claim_rules`, whose docstring defines them; the verdicts are
:data:`.claim_rules.VERDICTS`.

Readings used where the study's words are ambiguous (each rule's note gives the reading, why,
and the alternative's verdict):

- *which RepAtt setting a number is for*: the section IV-D numbers 0.17, 0.23 and 0.29 lie
  below N100-Q40's own range (30–77 % of RW, the same paragraph), so they are N0-Q1's; the
  paragraph's other numbers (33 %, 63 %, 37 %, 32 %) are read as the same series;
- *"effectiveness" reduced by noise*: the relative loss of improvement,
  ``1 − (1 − t_N100/t_RW)/(1 − t_N0/t_RW)``; the other reading (``t_N100/t_N0 − 1``) would put
  N100-Q40 at 0.24 of RW in One100m, outside the study's own 30–77 % range;
- *which worlds are "clustered"* (gains-clustered, "clustered environments (for example One100m,
  Fig. 5a)"): every non-Uniform world, since the next paragraph contrasts them with "less
  clustered environments (for example Uniform100m)"; the note gives the study's example world
  alone and the One, Two and Half worlds (section IV-D calls Four "less clustered") as the other
  readings; gains-uniform-swim's note gives its example Uniform100m alone;
- *P_s*: the finite-horizon share of the study's Fig. 3 (:func:`.claim_rules.study_p_s`), which
  is what its figures put on the x-axis, not the chain's stationary value.

The list :data:`CLAIMS` is checked against a fixture of the study's statements by
``tests/test_experiments_claims.py`` (no claim changes silently), and every rule is fed data
that agrees and data that contradicts it there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Mapping, Sequence

import numpy as np

from ..worlds import WORLDS as _WORLD_SPECS
from .algorithms import BEST_GAINS, display_name
from .claim_rules import (VERDICTS, Estimate, Finding, above, below, best_of, covering, every, family_z, fmt, index, inside,
                          join, lin_quotient, log_mean, mean_of, one_minus, quotient, ratio, rows_of, spearman_ci,
                          study_p_s, unmeasured, widened, within)
from .stats import mean_ci, wilson
from .tables import Table

__all__ = ["VERDICTS", "Finding", "StudyClaim", "ClaimResult", "CLAIMS", "claims_of", "check_claims"]

WORLDS: tuple[str, ...] = tuple(_WORLD_SPECS)
WORLDS_50 = tuple(w for w in WORLDS if w.endswith("50m"))
WORLDS_100 = tuple(w for w in WORLDS if w.endswith("100m"))
REPATT = ("n0q1", "n100q40")
#: Half a percentage point: the rounding of a percentage (or two-decimal ratio) the study gives.
ROUNDING = 0.005
#: Equivalence margin of "about the same" / "no noticeable effect" on a ratio of times: ±10 %.
#: The study calls N100-Q40's weakest gain over RW (23 %, t/RW = 0.77) an improvement and
#: reads its Fig. 5c/10/11 by eye, whose bars and markers resolve about a tenth of the ratio,
#: so a difference under 10 % is one it could not have called noticeable.
SAME = (1.0 / 1.1, 1.1)


@dataclass(frozen=True)
class StudyClaim:
    """One claim of the study: its words and number, the rule of the verdict, and the check (None: not testable)."""

    key: str
    experiment: str
    statement: str
    study: str
    rule: str
    check: Callable[[Table], Finding] | None


@dataclass(frozen=True)
class ClaimResult:
    claim: StudyClaim
    finding: Finding


def _coverage(worlds: Sequence[str], of: Sequence[str] = WORLDS) -> str:
    return "" if set(of) <= set(worlds) else f"over {len(set(worlds) & set(of))} of the study's {len(of)} worlds"


# --------------------------------------------------------------------------- foraging
def _fr(tab: Table, part: str = "per_world") -> dict[tuple[str, str], Estimate]:
    """(world, algorithm) -> t/t_RW in that world (both means' errors)."""
    idx = index(rows_of(tab, part), "world", "algorithm")
    out = {}
    for (w, a), row in idx.items():
        if a != "rw" and (e := ratio(row, idx.get((w, "rw")))) is not None:
            out[(w, a)] = e
    return out


def _by_world(tab: Table, algorithm: str) -> dict[str, Estimate]:
    return {w: e for (w, a), e in _fr(tab).items() if a == algorithm}


def _repatt_faster(tab: Table) -> Finding:
    per = {a: _by_world(tab, a) for a in REPATT}
    if not any(per.values()):
        return unmeasured()
    verdicts = {(w, a): below(e, 1.0) for a, v in per.items() for w, e in v.items()}
    worlds = [w for w in WORLDS if all(w in per[a] for a in REPATT)]
    verdict, cover = covering(every(verdicts.values()), worlds, WORLDS)
    counts = {v: sum(x == v for x in verdicts.values()) for v in ("agrees", "undecided", "differs")}
    ours = "; ".join(f"{display_name(a)} t/RW {min(e.value for e in v.values()):.2f}–{max(e.value for e in v.values()):.2f}"
                     for a, v in per.items() if v)
    slower = [f"{display_name(a)} in {w}" for (w, a), v in verdicts.items() if v == "differs"]
    return Finding(verdict, ours, join(cover, f"95 % CI below 1 in {counts['agrees']} of {len(verdicts)} (world, setting) "
                                       f"cases, holds 1 in {counts['undecided']}",
                                       f"significantly slower: {', '.join(slower)}" if slower else ""))


def _numbers(worlds: Sequence[str], study: Sequence[float], algorithm: str, alternative: str | None = None
             ) -> Callable[[Table], Finding]:
    """The study's t/RW per world inside our CI (±ROUNDING) in every world it names, for ``algorithm``."""
    def one(tab: Table, a: str) -> tuple[str, str, str]:
        got = _by_world(tab, a)
        vs = {w: inside(s, got[w], ROUNDING) for w, s in zip(worlds, study) if w in got}
        verdict, cover = covering(every(vs.values()), got, worlds)
        text = ", ".join(f"{w} {fmt(got[w])}" for w in worlds if w in got)
        return verdict, text, cover

    def check(tab: Table) -> Finding:
        if not _by_world(tab, algorithm):
            return unmeasured()
        verdict, text, cover = one(tab, algorithm)
        alt = ""
        if alternative and _by_world(tab, alternative):
            v2, t2, _ = one(tab, alternative)
            alt = f"read as {display_name(alternative)} instead: {v2} ({t2})"
        return Finding(verdict, f"{display_name(algorithm)}: {text}", join(cover, alt))

    return check


def _half_of_alns(tab: Table) -> Finding:
    r0, ra = _by_world(tab, "n0q1").get("One50m"), _by_world(tab, "alns").get("One50m")
    if r0 is None or ra is None:
        return unmeasured("needs N0-Q1, ALNS and RW in One50m")
    q = lin_quotient(one_minus(r0), one_minus(ra))
    return Finding(above(q, 0.5), f"improvement N0-Q1 / ALNS in One50m {fmt(q)}",
                   "improvement = 1 − t/t_RW; the study's 0.77 / 0.90 = 0.86")


def _weakest_50m(algorithm: str, alternative: str) -> Callable[[Table], Finding]:
    def one(tab: Table, a: str) -> tuple[str, str, str] | None:
        got = {w: e for w, e in _by_world(tab, a).items() if w in WORLDS_50}
        u = got.get("Uniform50m")
        if u is None:
            return None
        order = best_of([quotient(u, e) for w, e in got.items() if w != "Uniform50m"])
        verdict, cover = covering(every([inside(0.67, u, ROUNDING), order]), got, WORLDS_50)
        weakest = max(got, key=lambda w: got[w].value)
        return verdict, f"{display_name(a)}: Uniform50m {fmt(u)}, weakest {weakest}", cover

    def check(tab: Table) -> Finding:
        main = one(tab, algorithm)
        if main is None:
            return unmeasured("Uniform50m (with RW and RepAtt) not run")
        alt = one(tab, alternative)
        return Finding(main[0], main[1], join(main[2], f"read as {display_name(alternative)}: {alt[0]}" if alt else ""))

    return check


_CLUSTERED_100 = ("One100m", "Two100m", "Half100m")
_SPREAD_100 = ("Four100m", "Uniform100m")


def _clustered_gap(algorithm: str, alternative: str | None = None) -> Callable[[Table], Finding]:
    """t/RW of every world of One/Two/Half100m below that of every world of Four/Uniform100m."""
    def one(tab: Table, a: str) -> tuple[str, str, str]:
        got = _by_world(tab, a)
        vs = [below(quotient(got[c], got[s]), 1.0) for c in _CLUSTERED_100 for s in _SPREAD_100 if c in got and s in got]
        verdict, cover = covering(every(vs), got, WORLDS_100)
        return verdict, ", ".join(f"{w} {got[w].value:.2f}" for w in WORLDS_100 if w in got), cover

    def check(tab: Table) -> Finding:
        if not _by_world(tab, algorithm):
            return unmeasured()
        v, text, cover = one(tab, algorithm)
        alt = ""
        if alternative and _by_world(tab, alternative):
            alt = f"for {display_name(alternative)}: {one(tab, alternative)[0]}"
        return Finding(v, f"{display_name(algorithm)} t/RW: {text}", join(cover, alt))

    return check


def _noise_costs(tab: Table) -> tuple[dict[str, Estimate], dict[str, Estimate]]:
    r100, r0 = _by_world(tab, "n100q40"), _by_world(tab, "n0q1")
    lost, slower = {}, {}
    for w in WORLDS:
        if w in r100 and w in r0:
            lost[w] = one_minus(lin_quotient(one_minus(r100[w]), one_minus(r0[w])))
            q = quotient(r100[w], r0[w])
            slower[w] = Estimate(q.value - 1.0, q.low - 1.0, q.high - 1.0, q.bound)
    return lost, slower


def _noise_cost(tab: Table) -> Finding:
    lost, slower = _noise_costs(tab)
    named = ("Uniform100m", "One100m")
    if not lost:
        return unmeasured()

    def verdict(costs):
        vs = [inside(s, costs[w], ROUNDING) for w, s in zip(named, (0.08, 0.43)) if w in costs]
        return covering(every(vs), costs, named)

    v, cover = verdict(lost)
    v2, _ = verdict(slower)
    lo_w, hi_w = min(lost, key=lambda w: lost[w].value), max(lost, key=lambda w: lost[w].value)
    ours = ", ".join(f"{w} {fmt(lost[w])}" for w in named if w in lost)
    return Finding(v, f"lost improvement {ours}" if ours else "-",
                   join(cover, f"our smallest {lo_w} {lost[lo_w].value:.0%}, largest {hi_w} {lost[hi_w].value:.0%}",
                        "lost = 1 − (1 − t_N100-Q40/t_RW)/(1 − t_N0-Q1/t_RW)",
                        f"read as t_N100-Q40/t_N0-Q1 − 1 instead: {v2}"))


def _range(algorithm: str, low: float, high: float, tolerance: float = ROUNDING) -> Callable[[Table], Finding]:
    """Over the ten worlds, t/RW from ``low`` (fastest world) to ``high`` (slowest); a world outside contradicts."""
    def check(tab: Table) -> Finding:
        got = _by_world(tab, algorithm)
        if not got:
            return unmeasured()
        wmin, wmax = min(got, key=lambda w: got[w].value), max(got, key=lambda w: got[w].value)
        outside = [w for w, e in got.items() if e.valid[1] < low - tolerance or e.valid[0] > high + tolerance]
        v = "differs" if outside else every([inside(low, got[wmin], tolerance), inside(high, got[wmax], tolerance)])
        verdict, cover = covering(v, got, WORLDS, each=bool(outside))
        return Finding(verdict, f"from {fmt(got[wmin])} ({wmin}) to {fmt(got[wmax])} ({wmax})",
                       join(cover, f"significantly outside {low:.2f}–{high:.2f}: {', '.join(outside)}" if outside else ""))

    return check


def _one_strongest(tab: Table) -> Finding:
    """For each RepAtt setting and world size, t/RW in the One world below every other world of that size
    (:func:`.claim_rules.best_of` over all those comparisons)."""
    others_over_one: list[Estimate] = []
    texts: list[str] = []
    seen: set[str] = set()
    for a in REPATT:
        got = _by_world(tab, a)
        seen |= set(got)
        for size in (WORLDS_50, WORLDS_100):
            one = size[0]
            if one not in got:
                continue
            others_over_one += [quotient(got[w], got[one]) for w in size[1:] if w in got]
            texts.append(f"{display_name(a)} {one} {got[one].value:.2f}")
    if not texts:
        return unmeasured("no One world with RW and RepAtt")
    verdict, cover = covering(best_of(others_over_one), seen, WORLDS)
    return Finding(verdict, "; ".join(texts), cover)


# --------------------------------------------------------------------------- queue
def _q(tab: Table, a: str, b: str) -> tuple[Estimate, list[str]]:
    """Geometric mean over worlds of t(a)/t(b), and the worlds it covers."""
    idx = index(rows_of(tab, "per_world"), "world", "algorithm")
    worlds = [w for w in WORLDS if (w, a) in idx and (w, b) in idx]
    return log_mean([e for w in worlds if (e := ratio(idx[(w, a)], idx[(w, b)]))]), worlds


def _each(decide: Callable[[Estimate], str]) -> Callable[[list[Estimate]], str]:
    """A rule over several estimates that holds when ``decide`` holds for each (:func:`.claim_rules.every`)."""
    return lambda estimates: every(decide(e) for e in estimates)


def _queue(pairs: Sequence[tuple[str, str]], decide: Callable[[list[Estimate]], str], label: str
           ) -> Callable[[Table], Finding]:
    """The ratios ``t(a)/t(b)`` of ``pairs``, decided together by ``decide``: :func:`_each` of a per-ratio rule,
    or a "best of" rule (:func:`.claim_rules.best_of`)."""
    def check(tab: Table) -> Finding:
        got = [(a, b, *_q(tab, a, b)) for a, b in pairs]
        got = [g for g in got if g[3]]
        if not got:
            return unmeasured()
        worlds = set.intersection(*(set(g[3]) for g in got))
        estimates = [g[2] for g in got]
        verdict, cover = covering(decide(estimates), worlds, WORLDS, each=False)
        return Finding(verdict, f"{label}: " + ", ".join(f"{display_name(a)}/{display_name(b)} {fmt(e)}"
                                                         for a, b, e, _ in got),
                       join(cover, "geometric mean over worlds of per-world ratios (delta-method CI)"))

    return check


def _queue_q1(tab: Table) -> Finding:
    return _queue([("n100q1", "rw")], _each(lambda e: within(e, *SAME)), "t/t_RW")(tab)


# --------------------------------------------------------------------------- gains
def _gains_rows(tab: Table, comm: str = "n100q40", world: str | None = None) -> list[dict]:
    return [r for r in rows_of(tab, "per_world") if r["algorithm"] == comm and (world is None or r["world"] == world)
            and math.isfinite(r["mean_t90"])]


def _parts(gains: str) -> tuple[float, float, float, float]:
    from ..config import parse_gains

    return parse_gains(gains)


_FULL_GRID = 900


def _subset_note(n: int) -> str:
    return "" if n >= _FULL_GRID else f"a grid of {n} combinations, not the study's {_FULL_GRID}"


def _none_faster(others_over_x: Mapping[str, Estimate | None]) -> tuple[str, str | None, Estimate, float]:
    """Claim "x ranks first": each entry is t_j / t_x for another candidate j. :func:`.claim_rules.best_of`,
    except that only a contradiction counts (x need not be significantly faster than every one of many
    near-ties: "undecided" reads as agreeing). Returns the verdict, the j closest to being faster than x,
    its estimate with the family-wise CI, and that z."""
    es = {j: e for j, e in others_over_x.items() if e is not None and e.finite}
    z = family_z(len(es))
    if not es:
        return "not measured", None, Estimate(math.nan), z
    verdict = best_of(list(es.values()))
    closest = min(es, key=lambda j: es[j].value)
    return ("agrees" if verdict == "undecided" else verdict), closest, widened(es[closest], z), z


def _family_note(count: int, z: float) -> str:
    return (f"the CI of each of the {count} comparisons is at z = {z:.2f} (Bonferroni), shown for the combination "
            "closest to being significantly faster")


def _gains_best(tab: Table) -> Finding:
    """A4m100d-R1m10d ranks first (over the worlds, by geometric mean of t/t_j): :func:`_none_faster`."""
    ranking = rows_of(tab, "ranking_n100q40")
    place = next((r for r in ranking if r["gains"] == BEST_GAINS), None)
    if place is None:
        return unmeasured("no N100-Q40 ranking with A4m100d-R1m10d")
    first = ranking[0]["gains"]
    rows = _gains_rows(tab)
    idx = index(rows, "world", "gains")
    worlds = sorted({r["world"] for r in rows})
    against = {r["gains"]: log_mean([x for w in worlds if (x := ratio(idx.get((w, r["gains"])), idx.get((w, BEST_GAINS))))])
               for r in ranking if r["gains"] != BEST_GAINS}
    verdict, closest, e, z = _none_faster(against)
    if first == BEST_GAINS:
        verdict = "agrees"
    subset = _subset_note(len(ranking))
    if subset and verdict != "differs":
        verdict, subset = "not measured", subset + f" (in it: {verdict})"
    verdict, cover = covering(verdict, worlds, WORLDS, each=True)
    ours = f"rank {place['rank']} of {len(ranking)}"
    if first != BEST_GAINS and closest is not None:
        ours += f"; t({closest}) / t {fmt(e)} over worlds (family-wise CI)"
    return Finding(verdict, ours, join(cover, subset, "" if first == BEST_GAINS else
                                       f"our first: {first}; " + _family_note(len(against), z)))


def _rho_check(worlds: Callable[[str], bool], signs: dict[int, int], comm: str = "n100q40",
               alternatives: Sequence[tuple[str, Callable[[str], bool]]] = ()) -> Callable[[Table], Finding]:
    """Spearman ρ(rank in world, ln gain k) with the sign ``signs[k]`` (+1: larger gain ranks worse) in the worlds chosen.

    ``alternatives`` are other readings of which worlds the statement means (label, world filter); the note gives
    each one's verdict, which does not change the claim's.
    """
    names = ("a_m", "a_d", "r_m", "r_d")

    def trends(tab: Table, chosen: Callable[[str], bool]) -> tuple[str, str, list[dict]] | None:
        rows = [r for r in _gains_rows(tab, comm) if chosen(r["world"]) and math.isfinite(r.get("rank", math.nan))]
        if len({r["gains"] for r in rows}) < 4:
            return None
        vs, texts = [], []
        for k, sign in signs.items():
            e = spearman_ci([math.log(_parts(r["gains"])[k]) for r in rows], [r["rank"] for r in rows])
            vs.append(above(e, 0.0) if sign > 0 else below(e, 0.0))
            texts.append(f"ρ(rank, ln {names[k]}) {fmt(e)}")
        return every(vs), ", ".join(texts), rows

    def check(tab: Table) -> Finding:
        main = trends(tab, worlds)
        if main is None:
            return unmeasured("needs four or more gain combinations in those worlds")
        verdict, text, rows = main
        others = [(label, trends(tab, chosen)) for label, chosen in alternatives]
        return Finding(verdict, text,
                       join(f"{display_name(comm)} over {len({r['world'] for r in rows})} worlds "
                            f"({', '.join(sorted({r['world'] for r in rows}))})",
                            "Fisher-z CI; the ranks of one world are not independent, so it is a little narrow",
                            *(f"read as {label}: {alt[0]} ({alt[1]})" for label, alt in others if alt is not None)))

    return check


def _am4(tab: Table) -> Finding:
    diffs = []
    for comm in REPATT:
        idx = {(r["world"], _parts(r["gains"])): r for r in _gains_rows(tab, comm)}
        for (w, (am, ad, rm, rd)), r in idx.items():
            other = idx.get((w, (10.0, ad, rm, rd)))
            if am == 4.0 and other is not None:
                diffs.append(math.log(r["mean_t90"] / other["mean_t90"]))
    if len(diffs) < 2:
        return unmeasured("the grid has no a_m = 4 and a_m = 10 pair (the --quick grid has a_m in {1, 4})")
    ci = mean_ci(diffs)
    e = Estimate(math.exp(ci.mean), math.exp(ci.low), math.exp(ci.high))
    return Finding(below(e, 1.0), f"t(a_m = 4) / t(a_m = 10), geometric mean over {len(diffs)} matched cells {fmt(e)}",
                   "cells matched on world, comm and the other three gains; t-based CI over cells")


def _uniform_best(tab: Table) -> Finding:
    """A1m10d-R1m100d is the best in Uniform100m: :func:`_none_faster` over the other combinations there."""
    rows = _gains_rows(tab, world="Uniform100m")
    mine = next((r for r in rows if r["gains"] == "A1m10d-R1m100d"), None)
    if not rows:
        return unmeasured("no N100-Q40 gain runs in Uniform100m")
    if mine is None:
        return unmeasured("no N100-Q40 run of A1m10d-R1m100d in Uniform100m (the --quick grid has r_d in {1, 10})")
    best = min(rows, key=lambda r: r["mean_t90"])
    against = {r["gains"]: ratio(r, mine) for r in rows if r is not mine}
    verdict, closest, e, z = _none_faster(against)
    if best is mine:
        verdict = "agrees"
    subset = _subset_note(len(rows))
    if subset and verdict != "differs":
        verdict, subset = "not measured", subset + f" (in it: {verdict})"
    ours = "our fastest" if best is mine else f"t({closest}) / t(A1m10d-R1m100d) {fmt(e)} (family-wise CI)"
    return Finding(verdict, ours, join(subset, "N100-Q40, the comm the study ranks by",
                                       "" if best is mine else f"our fastest: {best['gains']}; " +
                                       _family_note(len(against), z)))


def _main_effects(rows: list[dict]) -> dict[int, Estimate]:
    """Per gain k: range over its levels of the mean ln t (per-level mean over cells; se from the cells' CIs)."""
    out = {}
    for k in range(4):
        levels: dict[float, list[tuple[float, float]]] = {}
        for r in rows:
            se = math.log(r["ci_high"] / r["ci_low"]) / (2 * 1.959964) if r["ci_low"] > 0 else math.nan
            levels.setdefault(_parts(r["gains"])[k], []).append((math.log(r["mean_t90"]), se))
        if len(levels) < 2:
            continue
        means = {lv: (float(np.mean([x for x, _ in v])), math.sqrt(sum(s * s for _, s in v)) / len(v))
                 for lv, v in levels.items()}
        hi, lo = max(means.values()), min(means.values())
        d, s = hi[0] - lo[0], math.hypot(hi[1], lo[1])
        out[k] = Estimate(d, d - 1.959964 * s, d + 1.959964 * s)
    return out


def _uniform_rd(tab: Table) -> Finding:
    rows = [r for r in _gains_rows(tab) if r["world"].startswith("Uniform")]
    eff = _main_effects(rows)
    if 3 not in eff or len(eff) < 2:
        return unmeasured("needs two or more levels of r_d and of another gain in a Uniform world")
    vs = []
    for k, e in eff.items():
        if k != 3:
            d = Estimate(eff[3].value - e.value, eff[3].value - e.value - math.hypot(eff[3].high - eff[3].value,
                                                                                    e.high - e.value),
                         eff[3].value - e.value + math.hypot(eff[3].high - eff[3].value, e.high - e.value))
            vs.append(above(d, 0.0))
    names = ("a_m", "a_d", "r_m", "r_d")
    return Finding(every(vs), "range of mean ln t over levels: " + ", ".join(f"{names[k]} {e.value:.2f}" for k, e in eff.items()),
                   "read as: r_d's main effect is the largest of the four (\"only r_d played a major role\"); "
                   "N100-Q40 in the Uniform worlds")


def _extremes(tab: Table, world: str) -> tuple[Estimate, Estimate, int] | None:
    rows = _gains_rows(tab, world=world)
    rw = next((r for r in rows if r["gains"] == "A1m1d-R1m1d"), None)
    if rw is None or len(rows) < 2:
        return None
    best, worst = min(rows, key=lambda r: r["mean_t90"]), max(rows, key=lambda r: r["mean_t90"])
    b, w = ratio(best, rw), ratio(worst, rw)
    return (b, w, len(rows)) if b and w else None


def _spread(world: str, best: float, worst: float) -> Callable[[Table], Finding]:
    def check(tab: Table) -> Finding:
        got = _extremes(tab, world)
        if got is None:
            return unmeasured(f"no N100-Q40 gain runs (with A1m1d-R1m1d) in {world}")
        b, w, n = got
        verdict = every([inside(best, b, ROUNDING), inside(worst, w, ROUNDING)])
        subset = _subset_note(n)
        if subset:
            verdict, subset = "not measured", subset + f" (in it: {verdict})"
        return Finding(verdict, f"best {fmt(b)}, worst {fmt(w)} (t/RW)",
                       join(subset, "N100-Q40 (Fig. 5a/5b are sorted by it); the extremes of many noisy means "
                                    "are biased outward"))

    return check


def _spread_clustered(tab: Table) -> Finding:
    one, uni = _extremes(tab, "One100m"), _extremes(tab, "Uniform100m")
    if one is None or uni is None:
        return unmeasured("needs N100-Q40 gain runs in One100m and Uniform100m")
    e = quotient(quotient(one[1], one[0]), quotient(uni[1], uni[0]))
    verdict = above(e, 1.0)
    subset = _subset_note(min(one[2], uni[2]))
    if subset:
        verdict, subset = "not measured", subset + f" (in it: {verdict})"
    return Finding(verdict, f"(worst/best in One100m) / (worst/best in Uniform100m) {fmt(e)}",
                   join(subset, "the study's 6.5 / 2.0 = 3.3"))


# --------------------------------------------------------------------------- robustness
_STUDY_VARIABILITY = {"rw": 7.91, "alns": 1.49, "n0q1": 1.90, "n100q40": 2.91}


def _var(tab: Table) -> tuple[dict[str, Estimate], list[str]]:
    """Variability per algorithm; over fewer than ten worlds it is a lower bound of the ten's (``>=``)."""
    worlds = sorted({r["world"] for r in rows_of(tab, "per_world")})
    out = {}
    for r in rows_of(tab, "variability"):
        bound = r.get("bound")
        if len(worlds) < len(WORLDS):
            bound = ">=" if bound in (None, ">=") else "?"
        out[r["algorithm"]] = Estimate(r["variability"], r["var_ci_low"], r["var_ci_high"], bound)
    return out, worlds


def _variability(tab: Table) -> Finding:
    v, worlds = _var(tab)
    if not v:
        return unmeasured()
    vs = {a: inside(s, v[a], ROUNDING) for a, s in _STUDY_VARIABILITY.items() if a in v}
    missing = [display_name(a) for a in _STUDY_VARIABILITY if a not in v]
    verdict = every(vs.values()) if not missing or "differs" in vs.values() else "not measured"
    return Finding(verdict, "; ".join(f"{display_name(a)} {fmt(v[a])}" for a in _STUDY_VARIABILITY if a in v),
                   join(_coverage(worlds) + (" (a subset's variability is a lower bound: '>=')" if _coverage(worlds) else ""),
                        f"not run: {', '.join(missing)}" if missing else "",
                        "differs for " + ", ".join(display_name(a) for a, x in vs.items() if x == "differs")
                        if "differs" in vs.values() else ""))


def _var_order(subject: str, largest: bool) -> Callable[[Table], Finding]:
    """``subject`` has the largest (or smallest) variability of the algorithms: :func:`.claim_rules.best_of`."""
    def check(tab: Table) -> Finding:
        v, worlds = _var(tab)
        if subject not in v or len(v) < 2:
            return unmeasured(f"needs {display_name(subject)} and another algorithm")
        es = {a: quotient(v[subject], e) for a, e in v.items() if a != subject}
        claimed = [e if largest else quotient(v[a], v[subject]) for a, e in es.items()]
        verdict, cover = covering(best_of(claimed), worlds, WORLDS, each=False)
        return Finding(verdict, ", ".join(f"{display_name(subject)}/{display_name(a)} {fmt(e)}" for a, e in es.items()),
                       join(cover, "ratios of variabilities"))

    return check


def _var_number(a: str, b: str, study: float, tolerance: float, improvement: bool) -> Callable[[Table], Finding]:
    def check(tab: Table) -> Finding:
        v, worlds = _var(tab)
        if a not in v or b not in v:
            return unmeasured(f"needs {display_name(a)} and {display_name(b)}")
        q = quotient(v[a], v[b])
        e = one_minus(q) if improvement else q
        verdict, cover = covering(inside(study, e, tolerance), worlds, WORLDS, each=False)
        what = f"1 − var({display_name(a)})/var({display_name(b)})" if improvement else \
            f"var({display_name(a)})/var({display_name(b)})"
        return Finding(verdict, f"{what} {fmt(e, 3)}", cover)

    return check


def _uniform50_fastest(tab: Table) -> Finding:
    rows = rows_of(tab, "per_world")
    idx = index(rows, "world", "algorithm")
    algorithms = list(dict.fromkeys(r["algorithm"] for r in rows))
    if not any(("Uniform50m", a) in idx for a in algorithms):
        return unmeasured("Uniform50m not among the worlds run")
    others_over_u: list[Estimate] = []
    texts: list[str] = []
    for a in algorithms:
        u = idx.get(("Uniform50m", a))
        if u is None:
            continue
        es = {w: e for w in WORLDS if w != "Uniform50m" and (w, a) in idx and (e := ratio(idx[(w, a)], u))}
        others_over_u += list(es.values())
        if es:
            near = min(es, key=lambda w: es[w].value)
            texts.append(f"{display_name(a)}: t({near})/t(Uniform50m) {fmt(es[near])}")
    verdict, cover = covering(best_of(others_over_u), {r["world"] for r in rows}, WORLDS)
    return Finding(verdict, "; ".join(texts), join(cover, "against each algorithm's next fastest world shown"))


def _no_outlier(tab: Table) -> Finding:
    rows = rows_of(tab, "per_world")
    vs: list[str] = []
    texts: list[str] = []
    for a in REPATT:
        es = {r["world"]: Estimate(r["normalised"], r["norm_ci_low"], r["norm_ci_high"], r.get("bound"))
              for r in rows if r["algorithm"] == a and math.isfinite(r["normalised"])}
        if len(es) < 4:
            continue
        q1, q3 = np.percentile([e.value for e in es.values()], [25, 75])
        fence = (q1 - 1.5 * (q3 - q1), q3 + 1.5 * (q3 - q1))
        out = {w: within(e, *fence) for w, e in es.items()}
        vs += out.values()
        flagged = [w for w, v in out.items() if v == "differs"]
        texts.append(f"{display_name(a)}: Tukey fences {fence[0]:.2f}–{fence[1]:.2f}" +
                     (f", outside: {', '.join(flagged)}" if flagged else ", none outside"))
    if not texts:
        return unmeasured("needs four or more worlds of a RepAtt setting")
    verdict, cover = covering(every(vs), {r["world"] for r in rows}, WORLDS, each=False)
    return Finding(verdict, "; ".join(texts),
                   join(cover, "read as: no world's mean (t / best world) lies beyond 1.5 IQR of the ten; the "
                               "alternative (single runs beyond a box's whiskers) is a property of runs, not tested"))


# --------------------------------------------------------------------------- scalability
def _eff(tab: Table, algorithm: str, world: str | None = None) -> list[dict]:
    return [r for r in rows_of(tab, "efficiency") if r["algorithm"] == algorithm and r["n_robots"] > 1
            and (world is None or r["world"] == world) and math.isfinite(r["E_r"])]


def _er(r: dict) -> Estimate:
    return Estimate(r["E_r"], r["E_r_low"], r["E_r_high"], r.get("E_r_bound"))


def _where(r: dict) -> str:
    return f"{fmt(_er(r))} ({r['world']}, n = {r['n_robots']})"


def _scal_worlds(tab: Table) -> list[str]:
    return sorted({r["world"] for r in rows_of(tab, "efficiency")})


def _n0q1_peak(tab: Table) -> Finding:
    rows = _eff(tab, "n0q1")
    if not rows:
        return unmeasured()
    best = max(rows, key=lambda r: r["E_r"])
    e = _er(best)
    worlds = _scal_worlds(tab)
    if len(worlds) < len(WORLDS):  # the peak over fewer worlds is a lower bound of the peak over all
        e = Estimate(e.value, e.low, e.high, ">=" if e.bound in (None, ">=") else "?")
    return Finding(inside(5.82, e, ROUNDING), "largest E_r " + _where(best),
                   join(_coverage(worlds) + (" (so our peak is a lower bound)" if _coverage(worlds) else ""),
                        "sizes " + ", ".join(map(str, sorted({r['n_robots'] for r in rows}))),
                        "the largest of many noisy E_r is biased upward"))


def _n100q40_always(tab: Table) -> Finding:
    rows = _eff(tab, "n100q40")
    if not rows:
        return unmeasured()
    vs = [above(_er(r), 2.0) for r in rows]
    low = min(rows, key=lambda r: r["E_r"])
    best = max(rows, key=lambda r: r["E_r"])
    return Finding(every(vs), "smallest E_r " + _where(low),
                   join(_coverage(_scal_worlds(tab)),
                        f"above 2 at 95 % in {vs.count('agrees')} of {len(vs)} (world, n > 1) cells",
                        "read as: every swarm size above 1 in every world run (the study does not name Fig. 8a/8b's "
                        f"worlds); read as 'its largest E_r is above 2': {above(_er(best), 2.0)}"))


def _rw_at_best(tab: Table) -> Finding:
    rows = _eff(tab, "rw")
    if not rows:
        return unmeasured()
    over = [r for r in rows if _er(r).valid[0] > 1.0]
    best = max(rows, key=lambda r: r["E_r"])
    if any(not _er(r).finite for r in rows):
        verdict = "not measured"
    else:
        verdict = "differs" if over else "agrees"
    return Finding(verdict, "largest E_r " + _where(best),
                   join(_coverage(_scal_worlds(tab)),
                        f"significantly above 1: {', '.join(_where(r) for r in over)}" if over else "",
                        "an upper limit (E_r ≤ 1) is contradicted only by a cell whose CI lies above 1"))


def _rw_degrades(tab: Table) -> Finding:
    rows = sorted(_eff(tab, "rw", "Uniform100m"), key=lambda r: r["n_robots"])
    if len(rows) < 3:
        return unmeasured("Uniform100m not run at three or more sizes (the --quick grid runs One50m only)")
    rho = spearman_ci([r["n_robots"] for r in rows], [r["E_r"] for r in rows])
    rises = [f"n = {a['n_robots']}→{b['n_robots']}" for a, b in zip(rows, rows[1:])
             if above(quotient(_er(b), _er(a)), 1.0) == "agrees"]
    verdict = "differs" if rises else below(rho, 0.0)
    return Finding(verdict, f"RW in Uniform100m: Spearman ρ(n, E_r) {fmt(rho)}",
                   join(f"significant rises: {', '.join(rises)}" if rises else "",
                        "read as: falls with n and never rises significantly from one size to the next; the study "
                        "names Uniform100m only of Fig. 8c/8d"))


def _repatt_uniform100m(tab: Table) -> Finding:
    rows = _eff(tab, "n0q1", "Uniform100m") + _eff(tab, "n100q40", "Uniform100m")
    if not rows:
        return unmeasured("Uniform100m not run (the --quick grid runs One50m only)")
    low = min(rows, key=lambda r: r["E_r"])
    return Finding(every(above(_er(r), 1.0) for r in rows), "smallest RepAtt E_r " + _where(low),
                   "every RepAtt setting and size n > 1 in Uniform100m")


# --------------------------------------------------------------------------- vision-1d
def _v1d(tab: Table) -> list[dict]:
    return [r for r in rows_of(tab, "per_point") if math.isfinite(r["forward_share"])]


def _share(r: dict) -> Estimate:
    return Estimate(r["forward_share"], r["ci_low"], r["ci_high"])


def _v1d_rises(tab: Table) -> Finding:
    rows = _v1d(tab)
    rho = {rate: spearman_ci([study_p_s(r["p_s2s"], r["p_u2s"]) for r in rows if r["rate_hz"] == rate],
                             [r["forward_share"] for r in rows if r["rate_hz"] == rate]) for rate in (1.0, 4.0)}
    rho = {k: v for k, v in rho.items() if math.isfinite(v.value)}
    if not rho:
        return unmeasured("needs four or more chains at 1 or 4 Hz")
    verdict = every(above(v, 0.0) for v in rho.values())
    if len(rho) < 2 and verdict != "differs":
        verdict = "not measured"
    return Finding(verdict, "Spearman ρ(P_s, forward share): " + ", ".join(f"{k:g} Hz {fmt(v)}" for k, v in rho.items()),
                   "P_s: the study's finite-horizon value (Fig. 3); Fisher-z CI")


def _v1d_diffs(tab: Table, band: Callable[[float], bool]) -> Estimate:
    rows = _v1d(tab)
    idx = index(rows, "rate_hz", "p_s2s", "p_u2s")
    ds = []
    for r in rows:
        if r["rate_hz"] != 40.0 or not band(study_p_s(r["p_s2s"], r["p_u2s"])):
            continue
        one, four = (idx.get((rate, r["p_s2s"], r["p_u2s"])) for rate in (1.0, 4.0))
        if one is not None and four is not None:
            a, b, c = _share(r), _share(one), _share(four)
            if a.finite and b.finite and c.finite:
                d = a.value - (b.value + c.value) / 2
                s = math.hypot(a.high - a.value, (b.high - b.value) / 2, (c.high - c.value) / 2)
                ds.append(Estimate(d, d - s, d + s))
    return mean_of(ds)


#: "The same" forward share: ±0.02 (Fig. 9a's y-axis runs over 0–1; 0.02 is about one marker's height).
SAME_SHARE = 0.02


def _v1d_outer(tab: Table) -> Finding:
    e = _v1d_diffs(tab, lambda p: p < 0.2 or p > 0.9)
    if not e.finite:
        return unmeasured("needs chains with P_s < 0.2 or > 0.9 at 40 Hz and at 1 and 4 Hz")
    return Finding(within(e, -SAME_SHARE, SAME_SHARE), f"mean (40 Hz − mean of 1 and 4 Hz) {fmt(e, 3)}",
                   "chains with P_s < 0.2 or > 0.9 (finite-horizon P_s); margin ±0.02")


def _v1d_middle(tab: Table) -> Finding:
    e = _v1d_diffs(tab, lambda p: 0.2 < p < 0.9)
    if not e.finite:
        return unmeasured("needs chains with 0.2 < P_s < 0.9 at 40 Hz and at 1 and 4 Hz")
    return Finding(below(e, 0.0), f"mean (40 Hz − mean of 1 and 4 Hz) {fmt(e, 3)}", "chains with 0.2 < P_s < 0.9")


#: Two chains have "a specific P_s" when their finite-horizon P_s differ by at most this (half a
#: marker's width on Fig. 9b/9c's 0–1 axis).
EQUAL_P_S = 0.01


def _v1d_s2s(tab: Table) -> Finding:
    rows = [(study_p_s(r["p_s2s"], r["p_u2s"]), r) for r in _v1d(tab) if r["rate_hz"] == 40.0]
    wins = pairs = 0
    for i, (pa, a) in enumerate(rows):
        for pb, b in rows[i + 1:]:
            if abs(pa - pb) > EQUAL_P_S or a["p_s2s"] == b["p_s2s"]:
                continue
            hi, lo = (a, b) if a["p_s2s"] > b["p_s2s"] else (b, a)
            pairs += 1
            wins += hi["forward_share"] > lo["forward_share"]
    if not pairs:
        return unmeasured("no two 40 Hz chains with equal P_s")
    share, lo_, hi_ = wilson(wins, pairs)
    return Finding(above(Estimate(share, lo_, hi_), 0.5),
                   f"high P_s2s ahead in {wins} of {pairs} pairs of equal P_s ({share:.0%} [{lo_:.0%}, {hi_:.0%}])",
                   f"pairs of 40 Hz chains whose finite-horizon P_s differ by ≤ {EQUAL_P_S}; Wilson CI of the share")


def _v1d_alternating(tab: Table) -> Finding:
    idx = index(_v1d(tab), "rate_hz", "p_s2s", "p_u2s")
    fast = idx.get((40.0, 0.001, 1.0))
    slow = {rate: idx.get((rate, 0.001, 1.0)) for rate in (1.0, 4.0)}
    if fast is None or not any(slow.values()):
        return unmeasured("needs the chain P_s2s = 0.001, P_u2s = 1 at 40 Hz and at 1 or 4 Hz")
    es = {rate: Estimate(_share(fast).value - _share(r).value,
                         _share(fast).value - _share(r).value - math.hypot(_share(fast).high - _share(fast).value,
                                                                            _share(r).high - _share(r).value),
                         _share(fast).value - _share(r).value + math.hypot(_share(fast).high - _share(fast).value,
                                                                            _share(r).high - _share(r).value))
          for rate, r in slow.items() if r is not None}
    return Finding(every(below(e, 0.0) for e in es.values()),
                   f"40 Hz share {fmt(_share(fast))}; minus " + ", ".join(f"{k:g} Hz: {fmt(e, 3)}" for k, e in es.items()),
                   "P_s2s = 0 is not on the grid: its nearest chain (0.001, 1) stands for it")


# --------------------------------------------------------------------------- vision-foraging
_VF_WORLDS = ("One50m", "One100m", "Uniform50m", "Uniform100m")
_ONE = ("One50m", "One100m")


def _vf(tab: Table) -> dict[tuple, dict]:
    return index([r for r in rows_of(tab, "per_point") if math.isfinite(r["mean_t90"])],
                 "world", "algorithm", "rate_hz", "p_s2s", "p_u2s")


def _slowdown(idx: dict, world: str, algorithm: str, rate: float, band: Callable[[float], bool]) -> Estimate:
    """Geometric mean over the chains in ``band`` (study P_s) of t(chain) / t(perfect vision), same world, algorithm, rate."""
    perfect = idx.get((world, algorithm, rate, 1.0, 1.0))
    es = [e for (w, a, r, s2s, u2s), row in idx.items()
          if w == world and a == algorithm and r == rate and (s2s, u2s) != (1.0, 1.0) and band(study_p_s(s2s, u2s))
          and (e := ratio(row, perfect)) is not None and e.bound != "?"]
    return log_mean(es)


def _vf_worlds(idx: dict) -> set[str]:
    return {k[0] for k in idx}


def _vf_beats(tab: Table) -> Finding:
    idx = _vf(tab)
    lost: list[str] = []
    open_ = cells = 0
    groups: dict[tuple, list[Estimate]] = {}
    for (w, a, rate, s2s, u2s), row in idx.items():
        if a == "rw" or study_p_s(s2s, u2s) < 0.1:
            continue
        e = ratio(row, idx.get((w, "rw", rate, s2s, u2s)))
        if e is None:
            continue
        cells += 1
        if e.bound == "?":
            open_ += 1
            continue
        if above(e, 1.0) == "agrees":
            lost.append(f"{display_name(a)} {w} {rate:g} Hz ({s2s:g}, {u2s:g})")
        groups.setdefault((w, a, rate), []).append(e)
    if not cells:
        return unmeasured()
    vs = ["differs" if lost else "agrees"] + [below(log_mean(es), 1.0) for es in groups.values()]
    verdict, cover = covering(every(vs), _vf_worlds(idx), _VF_WORLDS)
    gm = {k: log_mean(es).value for k, es in groups.items()}
    worst = max(gm, key=lambda k: gm[k]) if gm else None
    return Finding(verdict, f"{cells} cells with P_s ≥ 0.1; largest (world, setting, rate) mean t/t_RW " +
                   (f"{gm[worst]:.2f} ({worst[0]}, {display_name(worst[1])}, {worst[2]:g} Hz)" if worst else "-"),
                   join(cover, f"significantly slower than RW: {', '.join(lost[:5])}" +
                        (f" and {len(lost) - 5} more" if len(lost) > 5 else "") if lost else "",
                        f"{open_} cells with both censored left out (no bound)" if open_ else "",
                        "read as: per world, setting and rate the mean over chains is below 1 and no chain is "
                        "significantly slower than RW with the same chain"))


def _vf_rw_uniform(tab: Table) -> Finding:
    idx = _vf(tab)
    imperfect = (lambda p: p < 1.0)
    s = {(w, rate): _slowdown(idx, w, "rw", rate, imperfect) for w in _VF_WORLDS for rate in (1.0, 4.0, 40.0)}
    s = {k: v for k, v in s.items() if v.finite}
    vs = []
    for size in ("50m", "100m"):
        for rate in (1.0, 4.0, 40.0):
            u, o = s.get((f"Uniform{size}", rate)), s.get((f"One{size}", rate))
            if u and o:
                vs.append(above(quotient(u, o), 1.0))
    for w in _VF_WORLDS:
        for rate in (4.0, 40.0):
            if (w, 1.0) in s and (w, rate) in s:
                vs.append(above(quotient(s[(w, 1.0)], s[(w, rate)]), 1.0))
    if not vs:
        return unmeasured("needs RW in a One and a Uniform world, or at 1 Hz and a higher rate")
    verdict, cover = covering(every(vs), {w for w, _ in s}, _VF_WORLDS, each=False)
    return Finding(verdict, "RW slowdown (mean t / t(perfect vision) over imperfect chains): " +
                   ", ".join(f"{w} {r:g} Hz {v.value:.2f}" for (w, r), v in s.items()),
                   join(cover, "read as: larger in Uniform than One (same size, rate) and at 1 Hz than at 4 or 40 Hz "
                               "(same world)"))


def _vf_rw_threshold(worlds: Sequence[str], rates: Sequence[float]) -> Callable[[Table], tuple[str, list[str]]]:
    def decide(tab: Table) -> tuple[str, list[str]]:
        idx = _vf(tab)
        vs, texts = [], []
        for w in worlds:
            for rate in rates:
                hi = _slowdown(idx, w, "rw", rate, lambda p: p >= 0.2)
                lo = _slowdown(idx, w, "rw", rate, lambda p: p < 0.2)
                if hi.finite:
                    vs.append(within(hi, *SAME))
                    texts.append(f"{w} {rate:g} Hz P_s ≥ 0.2 {hi.value:.2f}")
                if lo.finite:
                    vs.append(above(lo, SAME[1]))
                    texts.append(f"P_s < 0.2 {lo.value:.2f}")
        return every(vs), texts

    return decide


def _vf_rw_flat(tab: Table) -> Finding:
    verdict, texts = _vf_rw_threshold(_ONE, (4.0, 40.0))(tab)
    if not texts:
        return unmeasured("needs RW in One50m or One100m at 4 or 40 Hz")
    alt, _ = _vf_rw_threshold(_VF_WORLDS, (4.0, 40.0))(tab)
    verdict, cover = covering(verdict, _vf_worlds(_vf(tab)), _ONE)
    return Finding(verdict, "RW t / t(perfect vision): " + ", ".join(texts),
                   join(cover, "read as: in the single-cluster worlds at 4 and 40 Hz, mean slowdown within ±10 % for "
                               "P_s ≥ 0.2 and above 1.1 for P_s < 0.2", f"read as all four worlds at 4/40 Hz: {alt}"))


_SLIGHT = (lambda p: 0.8 <= p < 1.0)


def _vf_repatt_hurt(tab: Table) -> Finding:
    idx = _vf(tab)
    s = {(w, a, rate): _slowdown(idx, w, a, rate, _SLIGHT) for w in _VF_WORLDS for a in REPATT for rate in (1.0, 4.0, 40.0)}
    s = {k: v for k, v in s.items() if v.finite}
    if not s:
        return unmeasured("needs RepAtt chains with 0.8 ≤ P_s < 1 and perfect vision")
    verdict, cover = covering(every(above(v, 1.0) for v in s.values()), {k[0] for k in s}, _VF_WORLDS)
    return Finding(verdict, "t(0.8 ≤ P_s < 1) / t(P_s = 1): " +
                   ", ".join(f"{display_name(a)} {w} {r:g} Hz {v.value:.2f}" for (w, a, r), v in s.items()),
                   join(cover, "every world, setting and rate run"))


def _vf_repatt_one(tab: Table) -> Finding:
    idx = _vf(tab)
    vs, texts = [], []
    for a in REPATT:
        for size in ("50m", "100m"):
            for rate in (1.0, 4.0, 40.0):
                o = _slowdown(idx, f"One{size}", a, rate, _SLIGHT)
                u = _slowdown(idx, f"Uniform{size}", a, rate, _SLIGHT)
                if o.finite and u.finite:
                    e = quotient(o, u)
                    vs.append(above(e, 1.0))
                    texts.append(f"{display_name(a)} {size} {rate:g} Hz {e.value:.2f}")
    if not vs:
        return unmeasured("needs a One and a Uniform world of one size (the --quick grid runs One50m only)")
    return Finding(every(vs), "slowdown One / Uniform (0.8 ≤ P_s < 1): " + ", ".join(texts),
                   "per setting, size and rate")


def _vf_rate(algorithms: Sequence[str], decide: Callable[[Estimate], str]) -> Callable[[Table], Finding]:
    def check(tab: Table) -> Finding:
        idx = _vf(tab)
        es = {}
        for w in _ONE:
            for a in algorithms:
                cells = [e for (w2, a2, rate, s2s, u2s), row in idx.items()
                         if w2 == w and a2 == a and rate == 40.0 and (s2s, u2s) != (1.0, 1.0)
                         and (e := ratio(row, idx.get((w, a, 1.0, s2s, u2s)))) is not None and e.bound != "?"]
                if cells:
                    es[(w, a)] = log_mean(cells)
        if not es:
            return unmeasured("needs single-cluster runs at 40 and 1 Hz")
        verdict, cover = covering(every(decide(e) for e in es.values()), {w for w, _ in es}, _ONE)
        return Finding(verdict, "t(40 Hz) / t(1 Hz), mean over imperfect chains: " +
                       ", ".join(f"{display_name(a)} {w} {fmt(e)}" for (w, a), e in es.items()), cover)

    return check


# --------------------------------------------------------------------------- the list
_IN = "agrees if the study's number is inside our 95 % CI (±0.005, its rounding)"
_N0 = ("; N0-Q1: these numbers lie below N100-Q40's own 30–77 % range, so they are N0-Q1's "
       "(the note gives N100-Q40's verdict)")
_DIR = "; undecided when the CI holds the threshold"
_BEST = ("; differs only if another is significantly on the other side at the family-wise 95 % level "
         "(claim_rules.best_of: Bonferroni over the comparisons); undecided otherwise")
_NT = "not testable here, because "
#: other readings of gains-clustered's "clustered environments (for example One100m, Fig. 5a)": the study's example
#: world alone, and the worlds its section IV-D calls highly clustered (One, Two, Half; Four is "less clustered" there)
_CLUSTERED_READINGS = (("the study's example One100m alone", lambda w: w == "One100m"),
                       ("One, Two and Half only (IV-D's highly clustered worlds)",
                        lambda w: w.startswith(("One", "Two", "Half"))))

CLAIMS: tuple[StudyClaim, ...] = (
    # IV-B, gains
    StudyClaim("gains-best", "gains",
               "Summing per-world ranks of the N100-Q40 mean t_90 over the ten worlds, A4m100d-R1m10d ranks first of "
               "the 900 gain combinations", "rank 1 of 900",
               "agrees if A4m100d-R1m10d ranks first or no combination is significantly faster than it at the "
               "family-wise 95 % level (geometric mean over worlds of t/t_j; Bonferroni over the other m − 1, z = 4.03 "
               "for m = 900); differs if one is; on a smaller grid only a contradiction counts", _gains_best),
    StudyClaim("gains-clustered", "gains",
               "In clustered worlds larger attraction gains and smaller repulsion gains do better",
               "qualitative (Fig. 5a/5b)",
               "agrees if, over the non-Uniform worlds' N100-Q40 per-world ranks, Spearman ρ(rank, ln a_m) and "
               "ρ(rank, ln a_d) are below 0 and ρ(rank, ln r_m), ρ(rank, ln r_d) above 0 at 95 %" + _DIR,
               _rho_check(lambda w: not w.startswith("Uniform"), {0: -1, 1: -1, 2: +1, 3: +1},
                          alternatives=_CLUSTERED_READINGS)),
    StudyClaim("gains-am4", "gains", "a_m = 4 does better than a_m = 10", "qualitative (Fig. 5a/5b)",
               "agrees if t(a_m = 4)/t(a_m = 10) over cells matched on world, comm and the other gains has a 95 % CI "
               "below 1" + _DIR, _am4),
    StudyClaim("gains-uniform-best", "gains",
               "In less clustered worlds (e.g. Uniform100m) the best combination was A1m10d-R1m100d",
               "A1m10d-R1m100d best in Uniform100m",
               "agrees if, for N100-Q40 in Uniform100m, A1m10d-R1m100d is our fastest or no combination is "
               "significantly faster than it at the family-wise 95 % level (ratio CIs; Bonferroni over the other "
               "899, z = 4.03); on a smaller grid only a contradiction counts", _uniform_best),
    StudyClaim("gains-uniform-rd", "gains", "In less clustered worlds only r_d played a major role",
               "qualitative (Fig. 5b)",
               "agrees if r_d's main effect (range over its levels of the mean ln t_90, N100-Q40, Uniform worlds) exceeds "
               "each other gain's at 95 %" + _DIR, _uniform_rd),
    StudyClaim("gains-uniform-swim", "gains",
               "In less clustered worlds a_m and r_m (more tumbles) hurt RepAtt while a_d and r_d (swimming) help",
               "qualitative (Fig. 5b)",
               "agrees if, over the Uniform worlds' N100-Q40 per-world ranks, Spearman ρ(rank, ln a_m) and "
               "ρ(rank, ln r_m) are above 0 and ρ(rank, ln a_d), ρ(rank, ln r_d) below 0 at 95 %" + _DIR,
               _rho_check(lambda w: w.startswith("Uniform"), {0: +1, 1: -1, 2: +1, 3: -1},
                          alternatives=(("the study's example Uniform100m alone", lambda w: w == "Uniform100m"),))),
    StudyClaim("gains-spread-one100m", "gains", "In One100m the best and worst combinations take 0.30 and 1.95 of RW's time",
               "t/RW = 0.30 and 1.95",
               _IN + " for our fastest and our slowest N100-Q40 combination in One100m; full grid only", _spread("One100m", 0.30, 1.95)),
    StudyClaim("gains-spread-uniform100m", "gains",
               "In Uniform100m the best and worst combinations take 0.74 and 1.48 of RW's time", "t/RW = 0.74 and 1.48",
               _IN + " for our fastest and our slowest N100-Q40 combination in Uniform100m; full grid only",
               _spread("Uniform100m", 0.74, 1.48)),
    StudyClaim("gains-spread-clustered", "gains",
               "Communication matters more in clustered worlds: the best-to-worst spread is larger in One100m than in "
               "Uniform100m", "1.95/0.30 against 1.48/0.74",
               "agrees if (worst/best in One100m) / (worst/best in Uniform100m) has a 95 % CI above 1" + _DIR +
               "; full grid only", _spread_clustered),
    StudyClaim("gains-am4-cause", "gains",
               "With a_m too large robots make too many turns and explore only a limited area", "qualitative (cause)",
               _NT + "it explains the a_m result by turn counts and explored area, which the gain search does not "
                     "store (gains-am4 tests the result itself)", None),
    # IV-C, queue
    StudyClaim("queue-noise-hurts", "queue", "Moving from N0-Q1 to N100-Q1 is extremely detrimental",
               "qualitative (Fig. 5c)",
               "agrees if t(N100-Q1)/t(N0-Q1), geometric mean over the ten worlds, has a 95 % CI above 1" + _DIR,
               _queue([("n100q1", "n0q1")], _each(lambda e: above(e, 1.0)), "t ratio")),
    StudyClaim("queue-q1", "queue", "N100-Q1 performs about as Random Walk", "t/RW ≈ 1 (Fig. 5c)",
               "agrees if the geometric mean over the ten worlds of t(N100-Q1)/t_RW has its 95 % CI inside 1/1.1–1.1 "
               "(equivalence margin: SAME in claims.py), differs if wholly outside", _queue_q1),
    StudyClaim("queue-improve", "queue", "Every queue size Q in {8, 20, 40, 80, 120} improves on Q1 under noise",
               "qualitative (Fig. 5c)",
               "agrees if, for every Q, t(N100-Q)/t(N100-Q1) (geometric mean over the ten worlds) has a 95 % CI below 1"
               + _DIR, _queue([(f"n100q{q}", "n100q1") for q in (8, 20, 40, 80, 120)],
                             _each(lambda e: below(e, 1.0)), "t ratio")),
    StudyClaim("queue-large", "queue", "Q80 and Q120 do worse than Q40", "qualitative (Fig. 5c)",
               "agrees if t(Q80)/t(Q40) and t(Q120)/t(Q40) (geometric means over the ten worlds) have 95 % CIs above 1"
               + _DIR, _queue([("n100q80", "n100q40"), ("n100q120", "n100q40")], _each(lambda e: above(e, 1.0)),
                             "t ratio")),
    StudyClaim("queue-best", "queue", "Q40 is the best queue size over the ten worlds", "Q40 best (Fig. 5c)",
               "agrees if t(N100-Q)/t(N100-Q40) for every other Q (geometric mean over the ten worlds) has a 95 % CI "
               "above 1; differs if one lies below 1 at the family-wise 95 % level (Bonferroni over the 5, z = 2.58); "
               "undecided otherwise",
               _queue([(f"n100q{q}", "n100q40") for q in (1, 8, 20, 80, 120)], best_of, "t ratio")),
    StudyClaim("queue-large-cause", "queue",
               "Large queues lose too much information to make the gradient useful for the current location",
               "qualitative (cause)", _NT + "the gradient's information is not a quantity the runs record "
                                           "(queue-large tests the result)", None),
    # IV-D, foraging
    StudyClaim("foraging-faster", "foraging",
               "RepAtt (N0-Q1 and N100-Q40) is faster than RW in every world of both sizes", "t/RW < 1 in 10 of 10",
               "agrees if t/RW has a 95 % CI below 1 for both settings in all ten worlds; differs if one lies above 1"
               + _DIR, _repatt_faster),
    StudyClaim("foraging-one50m", "foraging", "One50m: RepAtt improves on RW by 77 %", "t/RW = 0.23",
               _IN + _N0, _numbers(("One50m",), (0.23,), "n0q1", "n100q40")),
    StudyClaim("foraging-one50m-alns", "foraging", "One50m: ALNS improves on RW by 90 %", "t/RW = 0.10",
               _IN, _numbers(("One50m",), (0.10,), "alns")),
    StudyClaim("foraging-half-of-alns", "foraging",
               "In One50m RepAtt's improvement (77 %) is more than half of ALNS's (90 %)", "0.77/0.90 > 0.5",
               "agrees if (1 − t_N0-Q1/t_RW)/(1 − t_ALNS/t_RW) in One50m has a 95 % CI above 0.5" + _DIR, _half_of_alns),
    StudyClaim("foraging-weakest50m", "foraging",
               "The weakest RepAtt improvement among the 50 m worlds is Uniform50m, 33 %", "Uniform50m, t/RW = 0.67",
               "agrees if 0.67 is inside the CI of N0-Q1's t/RW in Uniform50m (±0.005) and it is significantly larger than "
               "in each other 50 m world" + _BEST + "; N0-Q1: the same paragraph as 77 %", _weakest_50m("n0q1", "n100q40")),
    StudyClaim("foraging-repatt100m", "foraging",
               "100 m worlds: RepAtt improves on RW by 83, 63, 37, 71 and 32 % (One, Two, Four, Half, Uniform)",
               "t/RW = 0.17, 0.37, 0.63, 0.29, 0.68", _IN + " in all five worlds" + _N0,
               _numbers(WORLDS_100, (0.17, 0.37, 0.63, 0.29, 0.68), "n0q1", "n100q40")),
    StudyClaim("foraging-alns100m", "foraging",
               "100 m worlds: ALNS improves on RW by 94, 88, 79, 90 and 70 % (One, Two, Four, Half, Uniform)",
               "t/RW = 0.06, 0.12, 0.21, 0.10, 0.30", _IN + " in all five worlds",
               _numbers(WORLDS_100, (0.06, 0.12, 0.21, 0.10, 0.30), "alns")),
    StudyClaim("foraging-alns-clustered", "foraging",
               "The RW–ALNS gap is large in the One, Two and Half worlds and smaller in Four and Uniform",
               "0.06, 0.12, 0.10 against 0.21, 0.30 (100 m)",
               "agrees if ALNS's t/RW in each of One/Two/Half100m is significantly below that in each of "
               "Four/Uniform100m (ratio CI below 1)" + _DIR, _clustered_gap("alns")),
    StudyClaim("foraging-repatt-clustered", "foraging",
               "RepAtt also gains most over RW in the One, Two and Half worlds",
               "0.17, 0.37, 0.29 against 0.63, 0.68 (100 m)",
               "agrees if N0-Q1's t/RW in each of One/Two/Half100m is significantly below that in each of "
               "Four/Uniform100m" + _DIR + "; N0-Q1 as the numbers it refers to", _clustered_gap("n0q1", "n100q40")),
    StudyClaim("foraging-noise", "foraging",
               "Noise (N100-Q40 against N0-Q1) reduces RepAtt's improvement by 8 % (Uniform100m) up to 43 % (One100m)",
               "8 % in Uniform100m, 43 % in One100m",
               "agrees if 0.08 is inside the 95 % CI (±0.005) of the lost improvement 1 − I_N100-Q40/I_N0-Q1 "
               "(I = 1 − t/t_RW, delta method) in Uniform100m and 0.43 inside it in One100m", _noise_cost),
    StudyClaim("foraging-n100-range", "foraging", "N100-Q40 takes 30 % to 77 % of RW's time over the worlds",
               "t/RW from 0.30 to 0.77",
               "agrees if, over the ten worlds, 0.30 is inside the CI of our fastest world's t/RW and 0.77 inside our "
               "slowest's (±0.005); differs if a world lies significantly outside 0.30–0.77", _range("n100q40", 0.30, 0.77)),
    StudyClaim("foraging-alns-range", "foraging", "ALNS takes 6 % to 31 % of RW's time over the worlds",
               "t/RW from 0.06 to 0.31",
               "agrees if, as foraging-n100-range, 0.06 and 0.31 are inside the CIs of our fastest and slowest worlds, ±0.01 (the study gives Uniform100m as 70 %, i.e. 0.30, "
               "in the same section: its rounding is a point either way)", _range("alns", 0.06, 0.31, 0.01)),
    StudyClaim("foraging-one-strongest", "foraging",
               "RepAtt's effectiveness is more pronounced when targets are clustered in smaller regions",
               "qualitative",
               "agrees if, for both settings and both sizes, t/RW in the One world is significantly below every other "
               "world of that size" + _BEST + " (read as: the single small cluster is where RepAtt gains most)",
               _one_strongest),
    StudyClaim("foraging-fig6-gains", "foraging",
               "Fig. 6's caption gives the gains a_d = 10 (A4m10d-R1m10d) where the text gives a_d = 100",
               "a_d = 10 (caption) / 100 (text)",
               _NT + "the caption and the text disagree; SPEC and the runs follow the text (A4m100d-R1m10d), and the "
                     "study's figures cannot tell which was run", None),
    # IV-E, robustness
    StudyClaim("robustness-uniform50m", "robustness", "Uniform50m is the fastest world for every algorithm",
               "Uniform50m for all four",
               "agrees if, for every algorithm, t(world)/t(Uniform50m) has a 95 % CI above 1 for each other world; "
               "differs if one lies below 1 at the family-wise 95 % level (Bonferroni over the algorithms × worlds, "
               "z = 3.20 for 36); undecided otherwise", _uniform50_fastest),
    StudyClaim("robustness-variability", "robustness",
               "Variability (largest over smallest mean t_90 across the ten worlds): RW 7.91, ALNS 1.49, N0-Q1 1.90, "
               "N100-Q40 2.91", "7.91, 1.49, 1.90, 2.91",
               _IN + " for each algorithm (over fewer worlds ours is a lower bound)", _variability),
    StudyClaim("robustness-rw-least", "robustness", "RW has the highest variability (the least robust)",
               "RW 7.91 highest",
               "agrees if var(RW)/var(other) has a 95 % CI above 1 for every other algorithm" + _BEST,
               _var_order("rw", largest=True)),
    StudyClaim("robustness-alns-most", "robustness", "ALNS has the least variability", "ALNS 1.49 lowest",
               "agrees if var(ALNS)/var(other) has a 95 % CI below 1 for every other algorithm" + _BEST,
               _var_order("alns", largest=False)),
    StudyClaim("robustness-no-outlier", "robustness", "RepAtt gives no outlier across the ten worlds",
               "no outlier (Fig. 7)",
               "agrees if every world's t / t(best world) of N0-Q1 and N100-Q40 has its CI inside the Tukey fences of "
               "the ten (1.5 IQR); differs if one lies wholly outside", _no_outlier),
    StudyClaim("robustness-noise", "robustness", "N100-Q40 has 53 % less robustness than N0-Q1 (2.91 against 1.90)",
               "var ratio 1.53", _IN + " of var(N100-Q40)/var(N0-Q1)",
               _var_number("n100q40", "n0q1", 1.53, ROUNDING, improvement=False)),
    StudyClaim("robustness-vs-rw", "robustness", "N100-Q40 improves the swarm's robustness over RW by 63.21 %",
               "1 − 2.91/7.91 = 0.6321", "agrees if 0.6321 is inside our 95 % CI of 1 − var(N100-Q40)/var(RW) (±0.00005)",
               _var_number("n100q40", "rw", 0.6321, 0.00005, improvement=True)),
    # IV-F, scalability
    StudyClaim("scalability-n0q1", "scalability", "N0-Q1 reaches a relative efficiency E_r of 5.82", "E_r = 5.82",
               _IN + " of our largest N0-Q1 E_r (over fewer worlds than ten, a lower bound)", _n0q1_peak),
    StudyClaim("scalability-n100q40", "scalability", "N100-Q40 always keeps E_r above 2", "E_r > 2 always",
               "agrees if N100-Q40's E_r has a 95 % CI above 2 at every swarm size n > 1 in every world run; differs if "
               "one lies below 2" + _DIR, _n100q40_always),
    StudyClaim("scalability-rw", "scalability", "Random Walk at best holds E_r ≈ 1", "E_r ≤ 1",
               "agrees if no RW E_r (n > 1) has a 95 % CI wholly above 1 (an upper limit is contradicted only so)", _rw_at_best),
    StudyClaim("scalability-rw-degrades", "scalability",
               "In Fig. 8c/8d RW's efficiency degrades continuously as the swarm grows", "qualitative (Fig. 8c/8d)",
               "agrees if, in Uniform100m, Spearman ρ(n, E_r) of RW has a 95 % CI below 0 and no step to the next size "
               "raises E_r significantly" + _DIR, _rw_degrades),
    StudyClaim("scalability-uniform100m", "scalability", "RepAtt keeps E_r above 1, especially in Uniform100m",
               "E_r > 1 (Fig. 8c/8d)",
               "agrees if every RepAtt E_r (n > 1) in Uniform100m has a 95 % CI above 1" + _DIR, _repatt_uniform100m),
    StudyClaim("scalability-drop", "scalability",
               "Efficiency is expected to drop beyond some swarm size through interference and limited resources",
               "qualitative (expectation)",
               _NT + "it names no size, world or amount: an expectation, not a result of the study", None),
    # IV-G, vision-1d
    StudyClaim("vision1d-rises", "vision-1d", "The share of forward moves rises with P_s at 1 and 4 Hz",
               "qualitative (Fig. 9)",
               "agrees if Spearman ρ(P_s, forward share) has a 95 % CI above 0 at 1 Hz and at 4 Hz (P_s: the study's "
               "finite-horizon value)" + _DIR, _v1d_rises),
    StudyClaim("vision1d-40hz-outer", "vision-1d",
               "At 40 Hz the share matches 1 and 4 Hz for P_s < 0.2 and P_s > 0.9", "qualitative (Fig. 9)",
               "agrees if the mean over those chains of (40 Hz share − mean of 1 and 4 Hz) has its 95 % CI inside ±0.02 "
               "(SAME_SHARE in claims.py), differs if wholly outside", _v1d_outer),
    StudyClaim("vision1d-40hz-middle", "vision-1d", "At 40 Hz the share is lower than at 1 and 4 Hz for 0.2 < P_s < 0.9",
               "qualitative (Fig. 9)",
               "agrees if the mean over those chains of (40 Hz share − mean of 1 and 4 Hz) has a 95 % CI below 0" + _DIR,
               _v1d_middle),
    StudyClaim("vision1d-s2s", "vision-1d",
               "At 40 Hz and equal P_s, high P_s2s with low P_u2s beats low P_s2s with high P_u2s",
               "qualitative (Fig. 9b/9c)",
               "agrees if, over pairs of 40 Hz chains with equal P_s (within 0.01, finite-horizon) and different P_s2s, "
               "the share of pairs where the higher P_s2s moves forward more has a Wilson 95 % CI above 0.5" + _DIR,
               _v1d_s2s),
    StudyClaim("vision1d-alternating", "vision-1d",
               "With P_s2s → 0 and P_u2s = 1 the signal alternates and is useless at 40 Hz, which 1 and 4 Hz do not suffer",
               "qualitative", "agrees if the 40 Hz share of the chain (0.001, 1) is significantly below its 1 Hz and 4 Hz "
                              "shares" + _DIR, _v1d_alternating),
    # IV-H, vision-foraging
    StudyClaim("vision-foraging-beats", "vision-foraging",
               "RepAtt beats RW for P_s ≥ 0.1 in every world and vision rate", "qualitative (Fig. 10/11)",
               "agrees if, in each of the four worlds, each rate and each RepAtt setting, the geometric mean over chains "
               "with P_s ≥ 0.1 of t/t_RW (same chain) has a 95 % CI below 1 and no chain is significantly slower than RW"
               + _DIR, _vf_beats),
    StudyClaim("vision-foraging-rw", "vision-foraging",
               "RW is hurt by imperfect vision most in the uniform worlds and at 1 Hz", "qualitative (Fig. 10)",
               "agrees if RW's slowdown (t / t(perfect vision), mean over imperfect chains) is significantly larger in "
               "Uniform than One (same size, rate) and at 1 Hz than at 4 and 40 Hz (same world)" + _DIR, _vf_rw_uniform),
    StudyClaim("vision-foraging-rw-flat", "vision-foraging",
               "At higher rates and in the single-cluster worlds RW is not noticeably hurt until P_s < 0.2",
               "qualitative (Fig. 10)",
               "agrees if, in One50m/One100m at 4 and 40 Hz, RW's mean slowdown over chains with P_s ≥ 0.2 has its 95 % "
               "CI inside 1/1.1–1.1 (SAME) and that over P_s < 0.2 a CI above 1.1", _vf_rw_flat),
    StudyClaim("vision-foraging-repatt", "vision-foraging",
               "RepAtt is noticeably hurt by slight reductions of P_s", "qualitative (Fig. 10)",
               "agrees if, for both settings in every world and rate, the mean slowdown of chains with 0.8 ≤ P_s < 1 has "
               "a 95 % CI above 1" + _DIR, _vf_repatt_hurt),
    StudyClaim("vision-foraging-repatt-one", "vision-foraging",
               "RepAtt's loss from imperfect vision is stronger in the single-cluster worlds", "qualitative (Fig. 10)",
               "agrees if the slowdown (0.8 ≤ P_s < 1) in One is significantly larger than in Uniform of the same size, "
               "for both settings and every rate" + _DIR, _vf_repatt_one),
    StudyClaim("vision-foraging-rate", "vision-foraging",
               "In the single-cluster worlds a higher vision rate slows N0-Q1", "qualitative (Fig. 11)",
               "agrees if N0-Q1's t(40 Hz)/t(1 Hz), geometric mean over imperfect chains, has a 95 % CI above 1 in "
               "One50m and One100m" + _DIR, _vf_rate(("n0q1",), lambda e: above(e, 1.0))),
    StudyClaim("vision-foraging-rate-others", "vision-foraging",
               "…but not noticeably RW or N100-Q40", "qualitative (Fig. 11)",
               "agrees if RW's and N100-Q40's t(40 Hz)/t(1 Hz) in One50m and One100m have 95 % CIs inside 1/1.1–1.1 "
               "(SAME), differs if wholly outside", _vf_rate(("rw", "n100q40"), lambda e: within(e, *SAME))),
)


def claims_of(experiment: str) -> tuple[StudyClaim, ...]:
    """The study's claims an experiment's table measures (none for a user experiment)."""
    return tuple(c for c in CLAIMS if c.experiment == experiment)


def check(claim: StudyClaim, table: Table) -> Finding:
    """One claim's finding; a claim with no check is 'not testable' (its rule says why)."""
    if claim.check is None:
        return Finding("not testable", "-", claim.rule)
    try:
        return claim.check(table)
    except (KeyError, ValueError, ZeroDivisionError, TypeError) as exc:
        return unmeasured(f"could not be checked ({type(exc).__name__}: {exc})")


def check_claims(experiment: str, table: Table) -> list[ClaimResult]:
    """Every claim of ``experiment`` checked against ``table``; a table that lacks a needed part is 'not measured'."""
    return [ClaimResult(c, check(c, table)) for c in claims_of(experiment)]
