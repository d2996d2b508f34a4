"""Racing and TPE on a synthetic objective with a known best (no simulator): found, within budget, reproducible."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from swarmforage.config import ConfigError
from swarmforage.design.racing import RaceSettings, eliminate, race
from swarmforage.design.space import Integer, Real, as_dimensions
from swarmforage.design.tpe import tpe_search

from .design_synthetic import Synthetic

GAINS = {"a_m": [1, 2, 4, 6, 8, 10], "r_m": [1, 2, 4, 6, 8, 10], "a_d": [1, 10, 50, 100, 1000],
         "r_d": [1, 10, 50, 100, 1000]}
BEST = {"a_m": 4, "r_m": 1, "a_d": 100, "r_d": 10}
SCALE = {"a_m": 2, "r_m": 2, "a_d": 100, "r_d": 20}


def gains_objective(**kw) -> Synthetic:
    # noise 0.3: a run's value spreads ±15 % around f, as t_90 does between seeds of one world
    return Synthetic(BEST, SCALE, n_instances=10, noise=0.3, **kw)


@pytest.fixture(autouse=True)
def _quiet():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        yield


def test_racing_finds_the_known_best_of_the_study_grid_within_budget():
    obj = gains_objective()
    out = race(obj, as_dimensions(GAINS), budget=2000, seed=0)
    assert out.best == BEST
    assert out.runs <= 2000 and len(obj.requested) <= 2000
    # it raced far fewer than the grid's 900 × 10 = 9,000 evaluations
    assert len(out.candidates) < 900 and out.trace.alive.iloc[0] > out.trace.alive.min()


def test_racing_finds_a_real_valued_best():
    obj = Synthetic({"x": 3.3, "y": 42.0, "n": 17}, {"x": 1.0, "y": 30.0, "n": 5}, noise=0.3)
    out = race(obj, {"x": Real(1, 10), "y": Real(1, 1000, log=True), "n": Integer(1, 40)}, budget=2500, seed=1)
    # f = 1 + Σ((x − best)/scale)²; within 0.05 of the minimum 1: each coordinate within ~0.22 scales
    assert obj.f(out.best) < 1.05, out.best


def test_same_seed_same_race_and_other_seed_other_race():
    a = race(gains_objective(), as_dimensions(GAINS), budget=600, seed=3)
    b = race(gains_objective(), as_dimensions(GAINS), budget=600, seed=3)
    c = race(gains_objective(), as_dimensions(GAINS), budget=600, seed=4)
    assert a.best == b.best and a.elites == b.elites and a.runs == b.runs
    assert a.history.equals(b.history) and a.trace.equals(b.trace)
    assert not a.history[["instance", "rep"]].equals(c.history[["instance", "rep"]])


@pytest.mark.parametrize("budget", [25, 97, 400, 1234])
def test_the_budget_is_never_exceeded(budget):
    obj = gains_objective()
    out = race(obj, as_dimensions(GAINS), budget=budget, seed=0)
    assert out.runs == len(obj.requested) <= budget
    assert out.trace.runs.max() <= budget
    obj = gains_objective()
    out = tpe_search(obj, as_dimensions(GAINS), budget=budget, seed=0)
    assert out.runs == len(obj.requested) <= budget


def test_a_budget_too_small_for_one_block_is_an_error():
    with pytest.raises(ConfigError, match="budget"):
        race(gains_objective(), as_dimensions(GAINS), budget=2, seed=0)


def test_censored_values_enter_at_the_limit_and_rank_last():
    # values above 1.5 are cut at the limit 1.5 and marked censored: far candidates tie at the
    # limit, and the race still tells the best from them by the uncensored blocks
    obj = gains_objective(limit=1.5)
    out = race(obj, as_dimensions(GAINS), budget=1500, seed=0)
    h = out.history
    assert h.censored.any() and (h.loc[h.censored, "value"] == 1.5).all()
    assert obj.f(out.best) < 1.2


def test_eliminate_keeps_ties_and_drops_a_clearly_worse_candidate():
    rng = np.random.default_rng(0)
    good = 1.0 + 0.05 * rng.standard_normal(8)
    # candidate 2 is candidate 0 ± 0.01 in alternate blocks: equal rank sums, equal means
    scores = np.column_stack([good, good + 0.5, good + 0.01 * np.array([1, -1] * 4)])
    for test in ("friedman", "t-test"):
        keep = eliminate(scores, 0.05, test)
        assert keep[0] and not keep[1] and keep[2], test
    assert eliminate(np.ones((6, 4)), 0.05, "friedman").all()  # every block a tie: nobody is dropped


def test_tpe_finds_the_known_best():
    obj = gains_objective()
    out = tpe_search(obj, as_dimensions(GAINS), budget=1500, seed=0)
    assert obj.f(out.best) < 1.1 and out.runs <= 1500


def test_race_settings_are_checked():
    with pytest.raises(ConfigError, match="race.test"):
        RaceSettings(test="anova")
    with pytest.raises(ConfigError, match="race.first_test"):
        RaceSettings(first_test=0)
