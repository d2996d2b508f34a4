"""Every claim rule can fail: on synthetic data that follows the study it agrees, on a mutation that contradicts it it differs.

Each experiment has one synthetic data set built to match the study's statements (its numbers,
orders and quantifiers), stored as ledger rows and tabulated by the experiment's own table
function. Every testable claim has an entry in :data:`MUTATIONS`: a change to that data set
that contradicts just what the claim says. The test is parametrised over the claim list, so a
new claim without a mutation fails here.

Spreads are deterministic: the ``k`` repetitions of a group are ``m·(1 + sd·z_i)`` with ``z``
fixed, mean 0 and standard deviation 1, so each group's mean is exactly ``m`` and its CI
half-width is ``t_{0.975,k−1}·sd·m/√k`` — with the sizes used below (sd 2 %, k = 10 or 30;
sd 0.5 %, k = 3 for the 9,000 gain cells) every CI is within ±2 % of its mean, far narrower
than the differences the mutations make (≥ 10 %), and wide enough that the study's own
numbers (given to ±0.005) fall inside.
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import Callable

import numpy as np
import pytest

from .experiments_fakes import stored
from swarmforage.config import format_gains, parse_gains
from swarmforage.experiments import registry
from swarmforage.experiments.claim_rules import study_p_s
from swarmforage.experiments.claims import CLAIMS, check_claims
from swarmforage.experiments.gains import DIVISORS, MULTIPLIERS
from swarmforage.worlds import WORLDS

W10 = tuple(WORLDS)


def _z(k: int) -> np.ndarray:
    z = np.linspace(-1.0, 1.0, k)
    return z / z.std(ddof=1)


def _runs(means: dict[tuple, float], keys: tuple[str, ...], k: int = 30, sd: float = 0.02, result=None) -> list:
    z = _z(k)
    out = []
    for labels, m in means.items():
        lab = dict(zip(keys, labels))
        for rep, t in enumerate(m * (1.0 + sd * z)):
            out.append(stored(lab, float(t), rep, result=result(lab, float(t)) if result else None))
    return out


# --------------------------------------------------------------------------- foraging (study's Fig. 6 numbers)
RW_TIME = {"Uniform50m": 100.0, "One50m": 300.0, "Two50m": 250.0, "Four50m": 150.0, "Half50m": 200.0,
           "One100m": 791.0, "Two100m": 600.0, "Four100m": 400.0, "Half100m": 500.0, "Uniform100m": 350.0}
N0 = {"One50m": 0.23, "Two50m": 0.35, "Four50m": 0.55, "Half50m": 0.40, "Uniform50m": 0.67,
      "One100m": 0.17, "Two100m": 0.37, "Four100m": 0.63, "Half100m": 0.29, "Uniform100m": 0.68}
#: lost improvement 1 − I_N100/I_N0 per world: 8 % (Uniform100m) to 43 % (One100m), N100-Q40 from 0.30 to 0.77
LOST = {"One50m": None, "Two50m": 0.2, "Four50m": 0.2, "Half50m": 0.2, "Uniform50m": None,
        "One100m": 0.43, "Two100m": 0.286, "Four100m": 0.2, "Half100m": 0.38, "Uniform100m": 0.08}
N100 = {w: (1 - (1 - c) * (1 - N0[w]) if c is not None else None) for w, c in LOST.items()}
N100.update({"One50m": 0.30, "Uniform50m": 0.77})
ALNS = {"One50m": 0.10, "Two50m": 0.15, "Four50m": 0.25, "Half50m": 0.14, "Uniform50m": 0.31,
        "One100m": 0.06, "Two100m": 0.12, "Four100m": 0.21, "Half100m": 0.10, "Uniform100m": 0.30}


def foraging_ratios() -> dict[tuple[str, str], float]:
    out = {}
    for w in W10:
        out.update({(w, "rw"): 1.0, (w, "n0q1"): N0[w], (w, "n100q40"): N100[w], (w, "alns"): ALNS[w]})
    return out


def foraging_table(ratios):
    return registry.get("foraging").table(_runs({k: RW_TIME[k[0]] * r for k, r in ratios.items()}, ("world", "algorithm")))


# --------------------------------------------------------------------------- robustness (Fig. 7's variabilities)
def robustness_times() -> dict[tuple[str, str], float]:
    order = ("Uniform50m", "Four50m", "Half50m", "Two50m", "One50m", "Uniform100m", "Four100m", "Half100m", "Two100m",
             "One100m")
    spans = {"rw": [1, 1.5, 2, 2.5, 3, 3.5, 4, 5, 6, 7.91], "alns": list(np.linspace(1.0, 1.49, 10)),
             "n0q1": list(np.linspace(1.0, 1.90, 10)), "n100q40": list(np.linspace(1.0, 2.91, 10))}
    return {(w, a): 100.0 * v[i] for a, v in spans.items() for i, w in enumerate(order)}


def robustness_table(times):
    return registry.get("robustness").table(_runs(times, ("world", "algorithm")))


# --------------------------------------------------------------------------- queue (Fig. 5c)
QUEUE = {"rw": 1.0, "n0q1": 0.4, "n100q1": 1.0, "n100q8": 0.8, "n100q20": 0.7, "n100q40": 0.5, "n100q80": 0.6,
         "n100q120": 0.65}


def queue_ratios():
    return {(w, a): r for w in W10 for a, r in QUEUE.items()}


def queue_table(ratios):
    return registry.get("queue").table(_runs({k: RW_TIME[k[0]] * r for k, r in ratios.items()}, ("world", "algorithm")))


# --------------------------------------------------------------------------- gains (Fig. 5a/5b, all 900 combinations)
def _f_clustered(am, ad, rm, rd):
    fam = -0.3 * math.log(am) if am <= 4 else -0.3 * math.log(4) + 0.1 * math.log(am / 4)
    fad = -0.1 * math.log(min(ad, 100)) + 0.02 * max(0.0, math.log(ad / 100))
    frd = 0.05 if rd == 1 else 0.1 * math.log(rd / 10)
    return fam + fad + 0.1 * math.log(rm) + frd


def _f_uniform(am, ad, rm, rd):
    frd = -0.3 * math.log(min(rd, 100)) + (0.05 if rd == 1000 else 0.0)
    return 0.03 * math.log(am) - 0.05 * math.log(min(ad, 10)) - 0.001 * math.log(ad) + 0.03 * math.log(rm) + frd


#: (best, worst) t/RW the study gives for One100m and Uniform100m; other worlds alike
SPREAD = {"One100m": (0.30, 1.95), "Uniform100m": (0.74, 1.48), "Uniform50m": (0.74, 1.5)}


def gains_log_times(f_clustered=_f_clustered, f_uniform=_f_uniform) -> dict[tuple[str, str], float]:
    """(world, gains) -> ln(t/t_RW), each world's f scaled piecewise so best and worst are SPREAD's (ranks kept)."""
    combos = [(am, ad, rm, rd) for am in MULTIPLIERS for ad in DIVISORS for rm in MULTIPLIERS for rd in DIVISORS]
    out = {}
    for w in W10:
        f = f_uniform if w.startswith("Uniform") else f_clustered
        raw = {c: f(*map(float, c)) - f(1.0, 1.0, 1.0, 1.0) for c in combos}
        lo, hi = min(raw.values()), max(raw.values())
        best, worst = SPREAD.get(w, (0.30, 1.9))
        for c, v in raw.items():
            out[(w, format_gains(*c))] = v / lo * math.log(best) if v < 0 else (v / hi * math.log(worst) if hi > 0 else 0.0)
    return out


def gains_table(log_times: dict[tuple[str, str], float]):
    means = {(w, "n100q40", g): 1000.0 * math.exp(v) for (w, g), v in log_times.items()}
    return registry.get("gains").table(_runs(means, ("world", "algorithm", "gains"), k=3, sd=0.005))


# --------------------------------------------------------------------------- scalability (Fig. 8)
SIZES = (1, 9, 16, 36, 64, 100)
E_R = {("One50m", "n0q1"): [1, 3, 4.5, 5.82, 5, 4], ("Uniform100m", "n0q1"): [1, 2, 2.5, 3, 3, 2.8],
       ("One50m", "n100q40"): [1, 2.5, 3, 3.5, 3.2, 3], ("Uniform100m", "n100q40"): [1, 2.2, 2.5, 2.6, 2.5, 2.4],
       ("One50m", "rw"): [1, 0.98, 0.95, 0.9, 0.85, 0.8], ("Uniform100m", "rw"): [1, 0.9, 0.8, 0.7, 0.6, 0.5]}


def scal_table(er):
    # E_r = t_1 / (n t_n), so t_n = t_1 / (n E_r); the 180th pick comes at t
    means = {(w, a, n): 10000.0 / (n * e) for (w, a), es in er.items() for n, e in zip(SIZES, es)}
    runs = _runs(means, ("world", "algorithm", "n_robots"),
                 result=lambda lab, t: {"pick_times": [t * (k + 1) / 180 for k in range(180)] + [None] * 20})
    return registry.get("scalability").table(runs)


# --------------------------------------------------------------------------- vision-1d (Fig. 9)
GRID = (0.001, 0.01, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.99, 0.999, 1.0)


def v1d_share(rate, s2s, u2s):
    p = study_p_s(s2s, u2s)
    base = 0.5 + 0.4 * p
    if rate != 40.0:
        return base
    return base - 0.005 * (1 - s2s) - (0.1 * (1 - s2s) if 0.2 < p < 0.9 else 0.0)


def v1d_table(share: Callable[[float, float, float], float] = v1d_share):
    z = _z(10)
    runs = []
    for rate in (40.0, 4.0, 1.0):
        for s2s in GRID:
            for u2s in GRID:
                m = share(rate, s2s, u2s)
                for rep, f in enumerate(m + 0.01 * z):
                    runs.append(stored({"rate_hz": rate, "p_s2s": s2s, "p_u2s": u2s}, 0.0, rep,
                                       result={"forward_share": float(f), "seen_share": 0.5}))
    return registry.get("vision-1d").table(runs)


# --------------------------------------------------------------------------- vision-foraging (Fig. 10/11)
VF_GRID = (0.01, 0.1, 0.5, 0.9, 1.0)
VF_WORLDS = ("One50m", "One100m", "Uniform50m", "Uniform100m")


def vf_factor(world, a, rate, s2s, u2s, rw_u=None, k=None, base=None, rate_gain=0.3):
    """t / t(RW, perfect vision) of a vision-foraging cell (see the module docstring)."""
    p = study_p_s(s2s, u2s)
    one = world.startswith("One")
    if a == "rw":
        u = (rw_u or {})
        u = u.get((one, rate), {(True, 1.0): 0.1, (False, 1.0): 0.6}.get((one, rate), 0.0 if one else 0.3))
        return (1.5 if p < 0.2 else 1.0) * (1 + u * (1 - p))
    kk = (k or {}).get((world, a), 1.0 if one else 0.5)
    r0 = (base or {}).get((world, a, rate), 0.4 if one else 0.7)
    f = r0 * (1 + kk * (1 - p))
    if a == "n0q1" and one and rate == 40.0:
        f *= 1 + rate_gain * (1 - p)
    return f


def vf_table(factor=vf_factor):
    means = {(w, a, rate, s2s, u2s): 1000.0 * factor(w, a, rate, s2s, u2s)
             for w in VF_WORLDS for a in ("rw", "n0q1", "n100q40") for rate in (40.0, 4.0, 1.0)
             for s2s in VF_GRID for u2s in VF_GRID}
    return registry.get("vision-foraging").table(_runs(means, ("world", "algorithm", "rate_hz", "p_s2s", "p_u2s"), k=10))


# --------------------------------------------------------------------------- the base tables and the mutations
def _set(d: dict, changes: dict) -> dict:
    return {**d, **changes}


def _gains_mut(which: str):
    if which == "best":  # the study's best 50 % slower everywhere
        lt = gains_log_times()
        return {k: v + (math.log(1.5) if k[1] == "A4m100d-R1m10d" else 0.0) for k, v in lt.items()}
    if which == "clustered":  # a_m and a_d hurt, r_m helps, in clustered worlds
        return gains_log_times(f_clustered=lambda am, ad, rm, rd: 0.3 * math.log(am) + 0.1 * math.log(ad)
                               - 0.1 * math.log(rm) - 0.1 * math.log(rd))
    if which == "am4":  # a_m = 10 best
        return gains_log_times(f_clustered=lambda am, ad, rm, rd: _f_clustered(am, ad, rm, rd)
                               + (-0.6 if am == 10 else 0.0))
    if which == "uniform-best":
        lt = gains_log_times()
        return {k: v + (math.log(1.1) if k == ("Uniform100m", "A1m10d-R1m100d") else 0.0) for k, v in lt.items()}
    if which == "uniform-rd":  # a_m dominates in the uniform worlds
        return gains_log_times(f_uniform=lambda am, ad, rm, rd: 0.5 * math.log(am) - 0.01 * math.log(rd)
                               - 0.01 * math.log(min(ad, 10)) + 0.01 * math.log(rm))
    if which == "uniform-swim":  # a_m helps, r_d hurts
        return gains_log_times(f_uniform=lambda am, ad, rm, rd: -0.1 * math.log(am) + 0.1 * math.log(rd)
                               - 0.05 * math.log(ad) + 0.03 * math.log(rm))
    lt = gains_log_times()
    if which == "spread-one":  # worst 3.0 of RW in One100m
        hi = max(v for (w, _), v in lt.items() if w == "One100m")
        return {k: (v / hi * math.log(3.0) if k[0] == "One100m" and v > 0 else v) for k, v in lt.items()}
    if which == "spread-uniform":  # best 0.5 of RW in Uniform100m
        lo = min(v for (w, _), v in lt.items() if w == "Uniform100m")
        return {k: (v / lo * math.log(0.5) if k[0] == "Uniform100m" and v < 0 else v) for k, v in lt.items()}
    assert which == "spread-clustered"  # One100m only 0.9–1.1, less than Uniform100m's 0.74–1.48
    return {k: (v * math.log(1.1) / math.log(1.95) if k[0] == "One100m" and v > 0 else
                v * math.log(0.9) / math.log(0.30) if k[0] == "One100m" else v) for k, v in lt.items()}


BASE: dict[str, Callable[[], object]] = {
    "foraging": lambda: foraging_table(foraging_ratios()),
    "robustness": lambda: robustness_table(robustness_times()),
    "queue": lambda: queue_table(queue_ratios()),
    "gains": lambda: gains_table(gains_log_times()),
    "scalability": lambda: scal_table(E_R),
    "vision-1d": lambda: v1d_table(),
    "vision-foraging": lambda: vf_table(),
}

_f = foraging_ratios
_r = robustness_times


def _er(change: dict) -> dict:
    out = {k: list(v) for k, v in E_R.items()}
    for (w, a, n), e in change.items():
        out[(w, a)][SIZES.index(n)] = e
    return out


#: key -> a table whose data contradicts that claim (and only it needs to differ).
MUTATIONS: dict[str, Callable[[], object]] = {
    "gains-best": lambda: gains_table(_gains_mut("best")),
    "gains-clustered": lambda: gains_table(_gains_mut("clustered")),
    "gains-am4": lambda: gains_table(_gains_mut("am4")),
    "gains-uniform-best": lambda: gains_table(_gains_mut("uniform-best")),
    "gains-uniform-rd": lambda: gains_table(_gains_mut("uniform-rd")),
    "gains-uniform-swim": lambda: gains_table(_gains_mut("uniform-swim")),
    "gains-spread-one100m": lambda: gains_table(_gains_mut("spread-one")),
    "gains-spread-uniform100m": lambda: gains_table(_gains_mut("spread-uniform")),
    "gains-spread-clustered": lambda: gains_table(_gains_mut("spread-clustered")),
    "queue-noise-hurts": lambda: queue_table({**queue_ratios(), **{(w, "n100q1"): 0.3 for w in W10}}),
    "queue-q1": lambda: queue_table({**queue_ratios(), **{(w, "n100q1"): 0.7 for w in W10}}),
    "queue-improve": lambda: queue_table({**queue_ratios(), **{(w, "n100q8"): 1.05 for w in W10}}),
    "queue-large": lambda: queue_table({**queue_ratios(), **{(w, "n100q80"): 0.45 for w in W10}}),
    "queue-best": lambda: queue_table({**queue_ratios(), **{(w, "n100q20"): 0.45 for w in W10}}),
    "foraging-faster": lambda: foraging_table(_set(_f(), {("Four100m", "n100q40"): 1.2})),
    "foraging-one50m": lambda: foraging_table(_set(_f(), {("One50m", "n0q1"): 0.30})),
    "foraging-one50m-alns": lambda: foraging_table(_set(_f(), {("One50m", "alns"): 0.15})),
    "foraging-half-of-alns": lambda: foraging_table(_set(_f(), {("One50m", "n0q1"): 0.60})),
    "foraging-weakest50m": lambda: foraging_table(_set(_f(), {("Uniform50m", "n0q1"): 0.50})),
    "foraging-repatt100m": lambda: foraging_table(_set(_f(), {("Two100m", "n0q1"): 0.50})),
    "foraging-alns100m": lambda: foraging_table(_set(_f(), {("Four100m", "alns"): 0.35})),
    "foraging-alns-clustered": lambda: foraging_table(_set(_f(), {("Two100m", "alns"): 0.40})),
    "foraging-repatt-clustered": lambda: foraging_table(_set(_f(), {("Half100m", "n0q1"): 0.80})),
    "foraging-noise": lambda: foraging_table(_set(_f(), {("One100m", "n100q40"): 0.30})),
    "foraging-n100-range": lambda: foraging_table(_set(_f(), {("One50m", "n100q40"): 0.20})),
    "foraging-alns-range": lambda: foraging_table(_set(_f(), {("Uniform50m", "alns"): 0.45})),
    "foraging-one-strongest": lambda: foraging_table(_set(_f(), {("Two50m", "n0q1"): 0.20})),
    "robustness-uniform50m": lambda: robustness_table(_set(_r(), {("Two50m", "alns"): 90.0})),
    "robustness-variability": lambda: robustness_table(_set(_r(), {("One100m", "n0q1"): 250.0})),
    "robustness-rw-least": lambda: robustness_table({k: (min(v, 200.0) if k[1] == "rw" else v) for k, v in _r().items()}),
    "robustness-alns-most": lambda: robustness_table(_set(_r(), {("One100m", "alns"): 250.0})),
    "robustness-no-outlier": lambda: robustness_table(_set(_r(), {("One100m", "n0q1"): 500.0})),
    "robustness-noise": lambda: robustness_table(_set(_r(), {("One100m", "n100q40"): 220.0})),
    "robustness-vs-rw": lambda: robustness_table(_set(_r(), {("One100m", "n100q40"): 220.0})),
    "scalability-n0q1": lambda: scal_table(_er({("One50m", "n0q1", 36): 7.0})),
    "scalability-n100q40": lambda: scal_table(_er({("Uniform100m", "n100q40", 9): 1.5})),
    "scalability-rw": lambda: scal_table(_er({("One50m", "rw", 9): 1.3})),
    "scalability-rw-degrades": lambda: scal_table(_er({("Uniform100m", "rw", 64): 0.9})),
    "scalability-uniform100m": lambda: scal_table(_er({("Uniform100m", "n0q1", 100): 0.8})),
    "vision1d-rises": lambda: v1d_table(lambda r, s, u: 0.9 - 0.4 * study_p_s(s, u) if r == 1.0 else v1d_share(r, s, u)),
    "vision1d-40hz-outer": lambda: v1d_table(
        lambda r, s, u: v1d_share(r, s, u) + (0.1 if r == 40.0 and not 0.2 < study_p_s(s, u) < 0.9 else 0.0)),
    "vision1d-40hz-middle": lambda: v1d_table(
        lambda r, s, u: v1d_share(r, s, u) + (0.2 if r == 40.0 and 0.2 < study_p_s(s, u) < 0.9 else 0.0)),
    "vision1d-s2s": lambda: v1d_table(lambda r, s, u: v1d_share(r, s, u) if r != 40.0 else
                                      0.5 + 0.4 * study_p_s(s, u) - 0.1 * s),
    "vision1d-alternating": lambda: v1d_table(lambda r, s, u: v1d_share(1.0, s, u) + 0.05 if (r, s, u) == (40.0, 0.001, 1.0)
                                              else v1d_share(r, s, u)),
    "vision-foraging-beats": lambda: vf_table(lambda *c: vf_factor(*c, base={("Uniform50m", "n100q40", 1.0): 1.5})),
    "vision-foraging-rw": lambda: vf_table(lambda *c: vf_factor(*c, rw_u={(True, 1.0): 0.3, (True, 4.0): 0.3, (True, 40.0): 0.3,
                                                                         (False, 1.0): 0.0, (False, 4.0): 0.0,
                                                                         (False, 40.0): 0.0})),
    "vision-foraging-rw-flat": lambda: vf_table(lambda w, a, r, s, u: vf_factor(w, a, r, s, u) * (
        1.3 if a == "rw" and w.startswith("One") and r == 40.0 and study_p_s(s, u) >= 0.2 and (s, u) != (1.0, 1.0) else 1.0)),
    "vision-foraging-repatt": lambda: vf_table(lambda *c: vf_factor(*c, k={("One50m", "n0q1"): -1.0})),
    "vision-foraging-repatt-one": lambda: vf_table(lambda *c: vf_factor(*c, k={(w, a): (0.5 if w.startswith("One") else 2.0)
                                                                              for w in VF_WORLDS for a in ("n0q1", "n100q40")})),
    "vision-foraging-rate": lambda: vf_table(lambda *c: vf_factor(*c, rate_gain=-0.3)),
    "vision-foraging-rate-others": lambda: vf_table(lambda w, a, r, s, u: vf_factor(w, a, r, s, u) * (
        1.5 if a == "rw" and w.startswith("One") and r == 40.0 else 1.0)),
}


@lru_cache(maxsize=None)
def _base(experiment: str):
    return BASE[experiment]()


def _verdict(experiment: str, tab, key: str):
    return next(r.finding for r in check_claims(experiment, tab) if r.claim.key == key)


@pytest.mark.parametrize("claim", CLAIMS, ids=lambda c: c.key)
def test_each_rule_agrees_with_the_study_and_differs_on_a_contradiction(claim):
    if claim.check is None:
        assert claim.key not in MUTATIONS
        assert claim.rule.startswith("not testable here, because ")
        assert _verdict(claim.experiment, _base(claim.experiment), claim.key).verdict == "not testable"
        return
    agree = _verdict(claim.experiment, _base(claim.experiment), claim.key)
    assert agree.verdict == "agrees", (agree.ours, agree.note)
    differ = _verdict(claim.experiment, MUTATIONS[claim.key](), claim.key)
    assert differ.verdict == "differs", (differ.ours, differ.note)


def test_every_mutation_names_a_claim():
    assert set(MUTATIONS) <= {c.key for c in CLAIMS}


def test_gains_best_compares_with_every_combination_at_the_family_wise_level():
    """One combination made faster than A4m100d-R1m10d by the factor d in every world.

    Each cell: 3 runs with relative sd 0.5 %, so a ratio of two cells has se_ln = √2 · 0.005/√3 =
    0.00408 and the geometric mean over the ten worlds se_ln = 0.00408/√10 = 0.00129. ln 1.005 =
    0.00499 = 3.9 se: beyond the single 95 % bound (1.96 se) but inside the family-wise one
    (z = 4.03 for 899 comparisons), so comparing with that one combination alone — the old rule,
    against our first — would call a gap this small a contradiction; ln 1.02 = 15 se is beyond both.
    """
    from swarmforage.experiments.claim_rules import Z, above, family_z, index, log_mean, ratio, rows_of

    assert family_z(1) == pytest.approx(Z) and family_z(899) == pytest.approx(4.0307, abs=1e-4)

    best, rival = "A4m100d-R1m10d", "A4m100d-R1m50d"
    base = gains_log_times()

    def verdicts(d: float) -> tuple[str, str]:
        lt = {**base, **{(w, rival): base[(w, best)] - math.log(d) for w in W10}}
        tab = gains_table(lt)
        idx = index([r for r in rows_of(tab, "per_world") if r["algorithm"] == "n100q40"], "world", "gains")
        single = above(log_mean([ratio(idx[(w, best)], idx[(w, rival)]) for w in W10]), 1.0)
        return single, {c.claim.key: c.finding for c in check_claims("gains", tab)}["gains-best"].verdict

    assert verdicts(1.005) == ("agrees", "agrees")  # significantly slower than the rival alone, not family-wise
    assert verdicts(1.02) == ("agrees", "differs")


def test_gains_uniform_best_compares_with_every_combination_at_the_family_wise_level():
    """As above, in Uniform100m alone: one cell ratio has se_ln = 0.00408, so ln 1.012 = 0.0119 = 2.9 se
    is significant alone but not family-wise (4.03 se); ln 1.03 = 7.2 se is both."""
    from swarmforage.experiments.claim_rules import above, index, ratio, rows_of

    best, rival, world = "A1m10d-R1m100d", "A1m10d-R1m1000d", "Uniform100m"
    base = gains_log_times()

    def verdicts(d: float) -> tuple[str, str]:
        tab = gains_table({**base, (world, rival): base[(world, best)] - math.log(d)})
        idx = index([r for r in rows_of(tab, "per_world") if r["algorithm"] == "n100q40"], "world", "gains")
        single = above(ratio(idx[(world, best)], idx[(world, rival)]), 1.0)
        return single, {c.claim.key: c.finding for c in check_claims("gains", tab)}["gains-uniform-best"].verdict

    assert verdicts(1.012) == ("agrees", "agrees")
    assert verdicts(1.03) == ("agrees", "differs")

    # without Uniform100m it is not measured, and says that the world (not the quick grid's r_d) is missing
    tab = gains_table({k: v for k, v in base.items() if k[0] != world})
    finding = {c.claim.key: c.finding for c in check_claims("gains", tab)}["gains-uniform-best"]
    assert finding.verdict == "not measured" and finding.note == "no N100-Q40 gain runs in Uniform100m"


def test_best_of_agrees_per_comparison_and_differs_only_family_wise():
    """``best_of`` on estimates t_j/t_x with se_ln = 0.01 (CI x·exp(±1.96·0.01)): among 36 candidates
    family_z = 3.20, so a rival at 0.975 (ln = −0.0253 = 2.5 se) is significant alone, not family-wise."""
    from swarmforage.experiments.claim_rules import Z, Estimate, best_of

    def e(v: float, bound: str | None = None) -> Estimate:
        return Estimate(v, v * math.exp(-Z * 0.01), v * math.exp(Z * 0.01), bound)

    slower = [e(1.10)] * 35
    assert best_of(slower + [e(1.05)]) == "agrees"
    assert best_of(slower + [e(1.005)]) == "undecided"
    assert best_of(slower + [e(0.975)]) == "undecided"  # below 1 alone (2.5 se), not at z = 3.20
    assert best_of(slower + [e(0.95)]) == "differs"  # 5.1 se
    assert best_of([e(0.975)]) == "differs"  # one candidate: the 95 % bound itself
    assert best_of(slower + [e(1.005, "?")]) == "not measured"  # censoring leaves it open
    assert best_of([]) == "not measured"


def test_gains_clustered_notes_the_other_readings_of_which_worlds_are_clustered():
    """The study's trend in its example world One100m only, against it in the other clustered worlds (as at full size
    under paper): the claim read over all non-Uniform worlds differs, and its note gives the example world's reading
    as agreeing and the One/Two/Half reading as differing (it holds five contradicting worlds of six)."""
    agreeing, against = gains_log_times(), _gains_mut("clustered")
    tab = gains_table({k: (agreeing if k[0] == "One100m" else against)[k] for k in agreeing})
    finding = {c.claim.key: c.finding for c in check_claims("gains", tab)}["gains-clustered"]
    assert finding.verdict == "differs"
    assert "read as the study's example One100m alone: agrees (ρ(rank, ln a_m) " in finding.note
    assert "read as One, Two and Half only (IV-D's highly clustered worlds): differs" in finding.note
    swim = {c.claim.key: c.finding for c in check_claims("gains", gains_table(agreeing))}["gains-uniform-swim"]
    assert swim.verdict == "agrees" and "read as the study's example Uniform100m alone: agrees" in swim.note
