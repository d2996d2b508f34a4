"""The study's claims: the list matches a fixture of the study's statements, and verdicts follow their rules.

``fixtures/study_claims.json`` holds, for every claim, the study's statement and number as
section IV of the paper gives them (transcribed in issue 13). Changing a claim's words or
number in code without changing the fixture fails here, so no claim changes silently.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from .experiments_fakes import stored
from swarmforage.experiments import registry
from swarmforage.experiments.claims import CLAIMS, VERDICTS, check_claims, claims_of

FIXTURE = Path(__file__).parent / "fixtures" / "study_claims.json"


def test_claims_are_the_study_statements_of_the_fixture():
    fixture = json.loads(FIXTURE.read_text())
    ours = [{"key": c.key, "experiment": c.experiment, "statement": c.statement, "study": c.study} for c in CLAIMS]
    assert ours == fixture


def test_every_claim_has_a_rule_and_a_registered_experiment_and_every_study_experiment_has_claims():
    assert len({c.key for c in CLAIMS}) == len(CLAIMS)
    for c in CLAIMS:
        assert c.experiment in registry.names() and c.rule.startswith("agrees if")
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
    assert "0.30 [" in found.ours and "N0-Q1 or N100-Q40" in found.note


def test_every_world_claim_and_not_measured():
    tab = _foraging_table({"n0q1": 0.5, "n100q40": 0.6})
    assert _finding(tab, "foraging-faster").verdict == "agrees"
    assert "over 2 of the study's 10 worlds" in _finding(tab, "foraging-faster").note
    assert _finding(tab, "foraging-one50m-alns").verdict == "not measured"  # no ALNS runs
    slow = _foraging_table({"n0q1": 0.5, "n100q40": 1.2})
    assert _finding(slow, "foraging-faster").verdict == "differs"


def test_a_censored_reference_makes_the_value_a_bound():
    runs = [stored({"world": "One50m", "algorithm": "rw"}, 4000.0, rep, censored=rep < 5) for rep in range(30)]
    runs += [stored({"world": "One50m", "algorithm": "n0q1"}, 920.0 + rep, rep) for rep in range(30)]
    tab = registry.get("foraging").table(runs)
    row = next(r for r in tab.part("per_world").rows if r["algorithm"] == "n0q1")
    assert row["bound"] == "<="  # RW's mean is a lower bound, so t/RW is an upper bound
    assert "<=0.23" in _finding(tab, "foraging-one50m").ours
    assert "<=0.2336" in tab.to_text()  # 934.5 s / 4000 s


@pytest.mark.parametrize("name", registry.names())
def test_checks_on_an_empty_table_are_not_measured(name):
    from swarmforage.experiments.tables import Table

    for r in check_claims(name, Table(name, "", ())):
        assert r.finding.verdict in VERDICTS and r.finding.verdict == "not measured"
    assert claims_of(name)


def test_every_check_runs_on_every_experiments_table():
    """On varied hand-made tables no check fails: each gives a verdict or says what it lacks."""
    from .test_experiments_figures import hand_tables

    for name, tab in hand_tables().items():
        for r in check_claims(name, tab):
            assert not r.finding.note.startswith("could not be checked"), (r.claim.key, r.finding.note)
            assert r.finding.verdict != "not measured" or r.finding.note
