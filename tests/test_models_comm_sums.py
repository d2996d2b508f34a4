"""The sound sums of the kernel against a term-by-term NumPy sum, and the polynomial exp.

:func:`sound_sums` does not add ``A_ij`` term by term: it sums ``exp(−α·d)`` and its square over
every listener (the source's own term included, then taken off) and applies ``A0`` and ``Ae``
per listener. These tests check that this is the same sum — to rounding — for swarms of every
size parity, both signals, sources that are alone on their signal, and the exact-exp path.
"""

from __future__ import annotations

import numpy as np
import pytest

from swarmforage.models.comm import EXP_NEG_MIN, exp_neg, sound_sums

A0, AE, ALPHA = 299.18, 48.18, 0.12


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
        S, V, cnt = np.full((2, n), np.nan), np.full((2, n), np.nan), np.full((2, n), -7, dtype=np.int64)
        sound_sums(xy, bcast, A0, AE, ALPHA, exact, S, V, cnt)
        S_ref, V_ref, cnt_ref = brute(xy, bcast, A0, AE, ALPHA)
        np.testing.assert_array_equal(cnt, cnt_ref)
        # rounding only: ~40 terms, each with relative error < 1e-13 from exp_neg
        np.testing.assert_allclose(S, S_ref, rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(V, V_ref, rtol=1e-12, atol=1e-6)


def test_a_lone_source_hears_nothing_of_its_own_signal():
    xy = np.array([[0.0, 1.0, 5.0], [0.0, 0.0, 2.0]])
    bcast = np.array([1, 2, 0])  # robot 0 the only repulsion source, robot 1 the only attraction source
    S, V, cnt = np.zeros((2, 3)), np.zeros((2, 3)), np.zeros((2, 3), dtype=np.int64)
    sound_sums(xy, bcast, A0, AE, ALPHA, False, S, V, cnt)
    assert S[0, 0] == 0.0 and V[0, 0] == 0.0 and cnt[0, 0] == 0  # its own term taken off exactly
    assert S[1, 1] == 0.0 and V[1, 1] == 0.0 and cnt[1, 1] == 0
    assert S[0, 1] == pytest.approx(A0 * np.exp(-ALPHA * 1.0) + AE, rel=1e-13)


def test_exp_neg_relative_error_over_its_range():
    x = np.concatenate([np.linspace(EXP_NEG_MIN, 0.0, 20_001), [-0.0, -1e-300, -5e-324]])
    got = np.array([exp_neg(v) for v in x])
    rel = np.abs(got - np.exp(x)) / np.exp(x)
    assert rel.max() < 1e-13
    assert exp_neg(0.0) == 1.0 and exp_neg(-0.0) == 1.0  # the self-term identity sound_sums relies on
