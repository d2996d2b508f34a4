"""The P_s table of the vision chain (SPEC §8 vision-mc): Monte Carlo vs the exact finite-horizon value."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from swarmforage.config import ConfigError
from swarmforage.models.vision import stationary_p_s
from swarmforage.models.vision_table import (GRID, finite_horizon_p_s, mc_table, plot_table, share_variance,
                                             simulate_shares)


@pytest.fixture(scope="module")
def table():
    return mc_table()  # the study's design: 14 x 14 grid, 100 objects x 1000 steps, seed 0


def _grid_mesh(grid=GRID):
    return np.meshgrid(np.asarray(grid), np.asarray(grid), indexing="ij")


def test_grid_is_the_studys_fourteen_values():
    assert GRID == (0.001, 0.01, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.99, 0.999, 1.0)


def test_monte_carlo_within_four_standard_errors_on_every_cell(table):
    # The MC value is a mean of N = 100 independent object shares, so its exact standard
    # error is sqrt(Var(share) / N) with Var(share) from share_variance (checked by
    # enumeration below). Under the normal approximation |z| > 4 has probability 6e-5 per
    # cell, 1.2 % over 196 cells; the seed is fixed, so this either always passes or
    # always fails. Two cells of the 196 have a sample SE of 0 (every object gave the same
    # share: P_s2s = 1 with P_u2s = 1 or 0.999), where the sample SE says nothing; the exact
    # SE covers them.
    s2s, u2s = _grid_mesh()
    se_exact = np.sqrt(share_variance(s2s, u2s, table.steps) / table.objects)
    diff = np.abs(table.mc - table.exact)
    assert np.all(diff <= 4 * se_exact + 1e-15), np.max(diff / np.maximum(se_exact, 1e-300))
    informative = table.se > 0
    assert informative.sum() >= 190
    assert np.all(diff[informative] <= 4 * table.se[informative])
    # Where the MC is not degenerate the sample SE must estimate the exact one: the sample
    # std of N = 100 values has relative SE ~ 1/sqrt(2N) = 7 % for normal data, more for the
    # skewed shares near 0 and 1; 35 % is 5 such SEs.
    ratio = table.se[se_exact > 1e-3] / se_exact[se_exact > 1e-3]
    assert np.all((ratio > 0.65) & (ratio < 1.35)), (ratio.min(), ratio.max())


def _exact_by_recursion(p_s2s, p_u2s, steps):
    p, total = p_u2s, 0.0
    for _ in range(steps):
        total += p
        p = p * p_s2s + (1.0 - p) * p_u2s
    return total / steps


@pytest.mark.parametrize("steps", [1, 2, 7, 1000])
def test_closed_form_matches_step_by_step_recursion(steps):
    s2s, u2s = _grid_mesh()
    closed = finite_horizon_p_s(s2s, u2s, steps)
    for i, j in itertools.product(range(len(GRID)), repeat=2):
        assert closed[i, j] == pytest.approx(_exact_by_recursion(GRID[i], GRID[j], steps), rel=1e-11, abs=1e-13)


@pytest.mark.parametrize("p_s2s, p_u2s", [(0.3, 0.7), (0.9, 0.05), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0), (0.0, 0.0), (0.999, 0.001)])
def test_mean_and_variance_by_enumerating_all_sequences(p_s2s, p_u2s):
    n = 8
    mean = second = 0.0
    for seq in itertools.product((0, 1), repeat=n):
        prob = p_u2s if seq[0] else 1.0 - p_u2s
        for a, b in zip(seq, seq[1:]):
            q = p_s2s if a else p_u2s
            prob *= q if b else 1.0 - q
        share = sum(seq) / n
        mean += prob * share
        second += prob * share * share
    assert finite_horizon_p_s(p_s2s, p_u2s, n) == pytest.approx(mean, abs=1e-13)
    assert share_variance(p_s2s, p_u2s, n) == pytest.approx(second - mean * mean, abs=1e-13)


def test_degenerate_chain_that_never_changes_state():
    # lambda = 1 (P_s2s = 1, P_u2s = 0): never seen at step 1, so never seen at all
    assert finite_horizon_p_s(1.0, 0.0, 1000) == 0.0
    assert share_variance(1.0, 0.0, 1000) == 0.0


def test_stationary_values(table):
    s2s, u2s = _grid_mesh()
    expected = u2s / (u2s + 1.0 - s2s)
    expected[(s2s == 1.0) & (u2s == 0.0)] = 1.0  # not on the grid; stationary_p_s's convention
    # stationary_p_s sums (1 - P_s2s) first so that P_s never exceeds 1; that differs from the
    # left-to-right sum here by a few ulp of the denominator
    np.testing.assert_allclose(table.stationary, expected, rtol=1e-12)
    assert np.all(table.stationary <= 1.0)
    # pi is the fixed point of p -> p P_s2s + (1 - p) P_u2s, and the long-horizon limit
    pi = table.stationary
    np.testing.assert_allclose(pi * s2s + (1 - pi) * u2s, pi, atol=1e-15)
    lam = s2s - u2s
    fast = np.abs(lam) < 0.99  # mixing within 10^6 steps to 1e-4
    np.testing.assert_allclose(finite_horizon_p_s(s2s, u2s, 10**6)[fast], pi[fast], atol=1e-4)
    assert stationary_p_s(0.8557869930679858, 0.2567338738227998) == pytest.approx(0.2567338738227998 / (0.2567338738227998 + 1 - 0.8557869930679858))


def test_same_seed_same_table_and_seeds_matter():
    a = mc_table((0.2, 0.7), objects=30, steps=200, seed=5)
    b = mc_table((0.2, 0.7), objects=30, steps=200, seed=5)
    c = mc_table((0.2, 0.7), objects=30, steps=200, seed=6)
    np.testing.assert_array_equal(a.mc, b.mc)
    assert not np.array_equal(a.mc, c.mc)
    assert a.to_dict()["grid"] == [0.2, 0.7] and np.shape(a.to_dict()["mc"]) == (2, 2)


def test_simulated_shares_respect_the_chain():
    rng = np.random.default_rng(0)
    assert np.all(simulate_shares(1.0, 1.0, 5, 50, rng) == 1.0)
    assert np.all(simulate_shares(0.5, 0.0, 5, 50, rng) == 0.0)  # never seen at step 1, never after
    alt = simulate_shares(0.0, 1.0, 5, 51, rng)  # seen, unseen, seen, ...: 26 of 51
    assert np.all(alt == 26 / 51)


def test_plot_table_draws_the_values(tmp_path):
    small = mc_table((0.1, 0.5, 0.9), objects=20, steps=100, seed=1)
    ax = plot_table(small)
    np.testing.assert_array_equal(np.asarray(ax.images[0].get_array()), small.mc)
    assert [t.get_text() for t in ax.texts][:3] == [f"{v:.2f}" for v in small.mc[0]]
    assert ax.get_xlabel() == "$P_{u2s}$" and ax.get_ylabel() == "$P_{s2s}$"
    out = tmp_path / "fig3.png"
    ax.figure.savefig(out, dpi=60)
    assert out.stat().st_size > 5_000
    ax = plot_table(small, which="exact", annotate=False)
    np.testing.assert_array_equal(np.asarray(ax.images[0].get_array()), small.exact)


@pytest.mark.parametrize("kwargs", [{"grid": (0.1, 1.5)}, {"grid": ()}, {"objects": 0}, {"steps": 0}, {"seed": -1}])
def test_bad_inputs_are_config_errors(kwargs):
    with pytest.raises(ConfigError):
        mc_table(**kwargs)
