"""The sound sums of the kernel against a term-by-term NumPy sum, and the polynomial exp.

:func:`sound_sums` does not add ``A_ij`` term by term: it sums ``exp(−α·d)`` and its square over
every listener (the source's own term included, then taken off) and applies ``A0`` and ``Ae``
per listener, and it carries each source's factors forward from the previous step between
exact recomputations. These tests check that this is the same sum — to rounding — for swarms
of every size parity, both signals, sources that are alone on their signal, the exact-exp
path, and over moving swarms whose sources fall silent and speak again.
"""

from __future__ import annotations

import numpy as np
import pytest

from swarmforage.models.comm import EXP_NEG_MIN, PAIR_REFRESH, exp_neg, pair_refresh_steps, sound_sums

A0, AE, ALPHA = 299.18, 48.18, 0.12
STEP_LEN = 0.6 * 0.025  # m per step in the paper's settings


class Sums:
    """Output and per-source work arrays of :func:`sound_sums` for ``n`` robots."""

    def __init__(self, n):
        self.S, self.V = np.full((2, n), np.nan), np.full((2, n), np.nan)
        self.cnt = np.full((2, n), -7, dtype=np.int64)
        self.pair_d, self.pair_e = np.zeros((n, n)), np.zeros((n, n))
        self.pair_at = np.full(n, -2, dtype=np.int64)

    def __call__(self, k, xy, bcast, exact=False, refresh=PAIR_REFRESH):
        sound_sums(k, xy, bcast, A0, AE, ALPHA, exact, refresh, self.pair_d, self.pair_e, self.pair_at,
                   self.S, self.V, self.cnt)
        return self.S, self.V, self.cnt


def brute(xy, bcast, A0, Ae, alpha):
    """``S[k, i] = Σ_{j≠i, bcast_j = k+1} A_ij``, ``V`` the sum of squares, ``cnt`` the source count."""
    n = xy.shape[1]
    d = np.hypot(xy[0][:, None] - xy[0][None, :], xy[1][:, None] - xy[1][None, :])
    A = A0 * np.exp(-alpha * d) + Ae  # A[i, j]: listener i, source j
    S, V, cnt = np.zeros((2, n)), np.zeros((2, n)), np.zeros((2, n), dtype=np.int64)
    for k in range(2):
        for i in range(n):
            src = [j for j in range(n) if j != i and bcast[j] == k + 1]
            S[k, i] = sum(A[i, j] for j in src)
            V[k, i] = sum(A[i, j] ** 2 for j in src)
            cnt[k, i] = len(src)
    return S, V, cnt


@pytest.mark.parametrize("n", [1, 2, 3, 5, 36, 37])
@pytest.mark.parametrize("exact", [False, True])
def test_sound_sums_equal_the_term_by_term_sum(n, exact):
    rs = np.random.default_rng(100 + n)
    for _ in range(5):
        xy = rs.uniform(-35.0, 35.0, (2, n))
        bcast = rs.integers(0, 3, n)
        S, V, cnt = Sums(n)(0, xy, bcast, exact)
        S_ref, V_ref, cnt_ref = brute(xy, bcast, A0, AE, ALPHA)
        np.testing.assert_array_equal(cnt, cnt_ref)
        # rounding only: ~40 terms, each with relative error < 1e-13 from exp_neg
        np.testing.assert_allclose(S, S_ref, rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(V, V_ref, rtol=1e-12, atol=1e-6)


def test_a_lone_source_hears_nothing_of_its_own_signal():
    xy = np.array([[0.0, 1.0, 5.0], [0.0, 0.0, 2.0]])
    bcast = np.array([1, 2, 0])  # robot 0 the only repulsion source, robot 1 the only attraction source
    S, V, cnt = Sums(3)(0, xy, bcast)
    assert S[0, 0] == 0.0 and V[0, 0] == 0.0 and cnt[0, 0] == 0  # its own term taken off exactly
    assert S[1, 1] == 0.0 and V[1, 1] == 0.0 and cnt[1, 1] == 0
    assert S[0, 1] == pytest.approx(A0 * np.exp(-ALPHA * 1.0) + AE, rel=1e-13)


def test_exp_neg_relative_error_over_its_range():
    x = np.concatenate([np.linspace(EXP_NEG_MIN, 0.0, 20_001), [-0.0, -1e-300, -5e-324]])
    got = np.array([exp_neg(v) for v in x])
    rel = np.abs(got - np.exp(x)) / np.exp(x)
    assert rel.max() < 1e-13
    assert exp_neg(0.0) == 1.0 and exp_neg(-0.0) == 1.0  # the self-term identity sound_sums relies on


@pytest.mark.parametrize("exact", [False, True])
def test_factors_carried_forward_stay_equal_to_the_term_by_term_sum(exact):
    """A swarm moving one step length per step, sources going silent and back, across refresh steps.

    Carried-forward rows gain at most ~2.8e-16 relative per step over <= 63 steps
    (module docstring of swarmforage.models.comm): far inside rtol 1e-12.
    """
    n = 37
    g = np.random.default_rng(8)
    xy = g.uniform(-20.0, 20.0, (2, n))
    heading = g.uniform(-np.pi, np.pi, n)
    bcast = g.integers(1, 3, n)
    sums = Sums(n)
    carried = 0
    for k in range(3, 3 + 2 * PAIR_REFRESH + 10):  # crosses two refresh steps
        heading += g.normal(0.0, 0.3, n)
        xy[0] += STEP_LEN * np.cos(heading)
        xy[1] += STEP_LEN * np.sin(heading)
        flip = g.random(n) < 0.05
        bcast[flip] = g.integers(0, 3, flip.sum())  # some fall silent, some speak again
        was = sums.pair_at.copy()
        S, V, cnt = sums(k, xy, bcast, exact)
        S_ref, V_ref, cnt_ref = brute(xy, bcast, A0, AE, ALPHA)
        np.testing.assert_array_equal(cnt, cnt_ref)
        np.testing.assert_allclose(S, S_ref, rtol=1e-12, atol=1e-9, err_msg=f"step {k}")
        np.testing.assert_allclose(V, V_ref, rtol=1e-12, atol=1e-6, err_msg=f"step {k}")
        speaking = bcast > 0
        assert (sums.pair_at[speaking] == k).all() and (sums.pair_at[~speaking] == was[~speaking]).all()
        if k % PAIR_REFRESH:
            carried += int((was[speaking] == k - 1).sum())
    assert carried > 50 * n  # the carried-forward path did run (3619 row updates here)


def test_a_carried_row_is_the_exact_row_to_rounding():
    """Carried-forward factors against ``np.exp`` of the same distances, and against refresh 1 (exact each step).

    Bound: the first row's exp_neg error (< 1e-13) plus 63 carried steps (< 1.8e-14).
    """
    n = 12
    g = np.random.default_rng(9)
    xy = g.uniform(-30.0, 30.0, (2, n))
    bcast = np.ones(n, dtype=np.int64)
    carried, exact = Sums(n), Sums(n)
    for k in range(1, PAIR_REFRESH):
        xy += g.uniform(-STEP_LEN, STEP_LEN, xy.shape) / np.sqrt(2.0)
        carried(k, xy, bcast)
        exact(k, xy, bcast, refresh=1)
        np.testing.assert_array_equal(carried.pair_d, exact.pair_d)  # distances are always computed anew
        np.testing.assert_allclose(carried.pair_e, np.exp(-ALPHA * carried.pair_d), rtol=1.2e-13, atol=0.0)
        np.testing.assert_allclose(exact.pair_e, np.exp(-ALPHA * exact.pair_d), rtol=1e-13, atol=0.0)
    assert not np.array_equal(carried.pair_e, exact.pair_e)  # two different computations


def test_refresh_falls_back_to_every_step_for_fast_robots():
    assert pair_refresh_steps(ALPHA, STEP_LEN) == PAIR_REFRESH  # |u| <= 0.0036
    assert pair_refresh_steps(ALPHA, 0.5) == 1  # |u| up to 0.12: the degree-5 factor is not accurate
