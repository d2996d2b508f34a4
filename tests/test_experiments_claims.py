"""The study's claims: the list matches a fixture of the study's statements, and verdicts follow their rules.

``fixtures/study_claims.json`` holds, for every claim, the study's statement and number as
section IV of the paper and its figure captions give them (transcribed in issues 13 and 25,
read sentence by sentence). Changing a claim's words or number in code without changing the
fixture fails here, so no claim changes silently. That every rule can fail is tested in
``test_experiments_claims_rules.py``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from .experiments_fakes import stored
from swarmforage.experiments import registry
from swarmforage.experiments.claims import CLAIMS, VERDICTS, check_claims, claims_of
from swarmforage.worlds import WORLDS

FIXTURE = Path(__file__).parent / "fixtures" / "study_claims.json"


def test_claims_are_the_study_statements_of_the_fixture():
    fixture = json.loads(FIXTURE.read_text())
    ours = [{"key": c.key, "experiment": c.experiment, "statement": c.statement, "study": c.study} for c in CLAIMS]
    assert ours == fixture


def test_every_claim_has_a_rule_and_a_registered_experiment_and_every_study_experiment_has_claims():
    assert len({c.key for c in CLAIMS}) == len(CLAIMS)
    for c in CLAIMS:
        assert c.experiment in registry.names()
        assert c.rule.startswith("agrees if" if c.check is not None else "not testable here, because ")
    assert {c.experiment for c in CLAIMS} == set(registry.names())


def _foraging_table(ratios: dict[str, float], worlds=("One50m", "One100m"), k=30, sd=0.05):
    """Foraging runs with mean t/RW = ``ratios[alg]`` in every world; per-run spread ``sd`` relative (fixed seed)."""
    rng = np.random.default_rng(7)
    runs = []
    for w in worlds:
        for a, r in {"rw": 1.0, **ratios}.items():
            times = 1000.0 * r * (1 + rng.normal(0.0, sd, k))
            times *= 1000.0 * r / times.mean()  # exact mean, so the verdict depends on the CI only
            runs += [stored({"world": w, "algorithm": a}, float(t), rep) for rep, t in enumerate(times)]
    return registry.get("foraging").table(runs)


def _finding(tab, key):
    return next(r.finding for r in check_claims("foraging", tab) if r.claim.key == key)


def test_a_study_number_inside_our_ci_agrees_and_outside_differs():
    # 30 runs with 5 % spread: the CI of a ratio of means is about ±2 % of it, far narrower than 0.23 vs 0.30
    assert _finding(_foraging_table({"n0q1": 0.23, "n100q40": 0.40}), "foraging-one50m").verdict == "agrees"
    found = _finding(_foraging_table({"n0q1": 0.30, "n100q40": 0.40}), "foraging-one50m")
    assert found.verdict == "differs"
    assert "0.30 [" in found.ours and "read as N100-Q40 instead: differs" in found.note
    # the number is N0-Q1's (see the claims module): N100-Q40 at 0.23 does not make it agree
    assert _finding(_foraging_table({"n0q1": 0.40, "n100q40": 0.23}), "foraging-one50m").verdict == "differs"


def test_every_world_claim_and_not_measured():
    tab = _foraging_table({"n0q1": 0.5, "n100q40": 0.6})
    # faster in both worlds run, but the claim is about all ten: not measured, with what the two say
    found = _finding(tab, "foraging-faster")
    assert found.verdict == "not measured" and "measured in 2 of the 10 worlds" in found.note
    assert "in those: agrees" in found.note
    assert _finding(tab, "foraging-one50m-alns").verdict == "not measured"  # no ALNS runs
    slow = _foraging_table({"n0q1": 0.5, "n100q40": 1.2})
    assert _finding(slow, "foraging-faster").verdict == "differs"  # a contradiction in the worlds run stands
    tied = _foraging_table({"n0q1": 0.5, "n100q40": 1.0}, worlds=tuple(WORLDS))
    assert _finding(tied, "foraging-faster").verdict == "undecided"  # t/RW = 1 within its CI


def test_a_censored_reference_makes_the_value_a_bound():
    runs = [stored({"world": "One50m", "algorithm": "rw"}, 4000.0, rep, censored=rep < 5) for rep in range(30)]
    runs += [stored({"world": "One50m", "algorithm": "n0q1"}, 920.0 + rep, rep) for rep in range(30)]
    tab = registry.get("foraging").table(runs)
    row = next(r for r in tab.part("per_world").rows if r["algorithm"] == "n0q1")
    assert row["bound"] == "<="  # RW's mean is a lower bound, so t/RW is an upper bound
    found = _finding(tab, "foraging-one50m")
    assert "<=0.23" in found.ours and found.verdict == "agrees"  # 0.23 inside the CI of the bound
    assert "<=0.2336" in tab.to_text()  # 934.5 s / 4000 s


def _censored(rw_censored: bool, n0_censored: bool, n0_time: float):
    runs = [stored({"world": "One50m", "algorithm": "rw"}, 4000.0 + rep, rep, censored=rw_censored and rep < 5)
            for rep in range(30)]
    runs += [stored({"world": "One50m", "algorithm": "n0q1"}, n0_time + rep, rep, censored=n0_censored and rep < 5)
             for rep in range(30)]
    return registry.get("foraging").table(runs)


def test_a_bound_that_decides_is_used_and_one_that_cannot_is_not_measured():
    # RW censored: t/RW <= 0.15 (its CI's upper end is still valid), so the true value is below 0.23: differs
    assert _finding(_censored(True, False, 600.0), "foraging-one50m").verdict == "differs"
    # N0-Q1 censored: t/RW >= 0.15, and 0.23 lies above our CI: the bound cannot decide
    found = _finding(_censored(False, True, 600.0), "foraging-one50m")
    assert found.verdict == "not measured"
    # ... but t/RW >= 0.30 puts 0.23 below the valid lower end: differs
    assert _finding(_censored(False, True, 1300.0), "foraging-one50m").verdict == "differs"
    # both censored: no bound at all
    assert _finding(_censored(True, True, 920.0), "foraging-one50m").verdict == "not measured"


@pytest.mark.parametrize("name", registry.names())
def test_checks_on_an_empty_table_are_not_measured(name):
    from swarmforage.experiments.tables import Table

    for r in check_claims(name, Table(name, "", ())):
        assert r.finding.verdict in VERDICTS
        assert r.finding.verdict == ("not measured" if r.claim.check is not None else "not testable")
    assert claims_of(name)


def test_every_check_runs_on_every_experiments_table():
    """On varied hand-made tables no check fails: each gives a verdict or says what it lacks."""
    from .test_experiments_figures import hand_tables

    for name, tab in hand_tables().items():
        for r in check_claims(name, tab):
            assert not r.finding.note.startswith("could not be checked"), (r.claim.key, r.finding.note)
            assert r.finding.verdict != "not measured" or r.finding.note
