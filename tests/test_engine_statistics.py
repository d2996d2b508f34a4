"""Statistical tests of the kernel's random parts, with fixed seeds and tolerances from the sampling error.

Each tolerance is ``Z = 4`` standard errors (two-sided miss probability 6e-5 per check
for a correct implementation); each standard error is derived where it is used.
"""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
from scipy import stats

from swarmforage import SimConfig, simulate
from swarmforage.engine import rng
from swarmforage.engine.perception import make_update_vision
from swarmforage.models.comm import filter_sample, sound_sums
from swarmforage.models.vision import DETECTORS, stationary_p_s

from .engine_helpers import Flat, prepared, step

Z = 4.0


def custom_world(targets, starts):
    return {"name": "custom", "arena_side": 50.0, "targets": [list(t) for t in targets],
            "starts": [list(s) for s in starts]}


@pytest.mark.parametrize("p_s2s, p_u2s", [(0.9, 0.1), (0.5, 0.5), (0.2, 0.7), (0.99, 0.01)])
def test_vision_chain_long_run_rate(p_s2s, p_u2s):
    """Share of (target, update) pairs seen -> P_s = P_u2s / (P_u2s + 1 − P_s2s).

    M targets in view, N updates after a burn-in. The chain's autocorrelation at lag k is
    λ^k with λ = P_s2s − P_u2s, so the variance of the time average of one chain is
    P_s(1−P_s)/N · (1+λ)/(1−λ); chains of different targets are independent, giving
    SE = sqrt(P_s(1−P_s)(1+λ) / ((1−λ)·N·M)).
    """
    g = np.random.default_rng(1)
    M = 40
    ang = g.uniform(-math.pi, math.pi, M)
    rad = g.uniform(0.3, 2.5, M)
    targets = np.column_stack([10 + rad * np.cos(ang), 10 + rad * np.sin(ang)])
    cfg = SimConfig.from_dict({"world": custom_world(targets, [(10.0, 10.0, 0.0)]), "swarm": {"n_robots": 1},
                               "vision": {"p_s2s": p_s2s, "p_u2s": p_u2s}})
    _, st, pr = prepared(cfg, 77)
    burn, N = 200, 20_000
    seen = 0
    update_vision = make_update_vision(DETECTORS["markov"])
    for k in range(burn + N):
        update_vision(np.uint64(rng.step_key(pr.seed, k)), st.xy, st.heading, st.mode, pr.targets, st.picked, pr.grid_nx,
                      pr.cell, pr.half, pr.cell_start, pr.cell_items, pr.range2, pr.skin, pr.fov_full, pr.fov_half,
                      pr.fov_bug, pr.detector, pr.draws, st.seen, st.seen_list, st.seen_cnt, st.scratch,
                      st.cand, st.cand_cnt, st.cand_at)
        if k >= burn:
            seen += st.seen_cnt[0]
    p = stationary_p_s(p_s2s, p_u2s)
    lam = p_s2s - p_u2s
    se = math.sqrt(p * (1 - p) * (1 + lam) / ((1 - lam) * N * M))
    assert abs(seen / (N * M) - p) < Z * se


def _heard(noise, queue, form="paper", steps=20_000):
    """Filter outputs (block means) of robot 0 hearing 5 fixed repulsion sources."""
    xy = np.array([[0.0, 3.0, -4.0, 10.0, 0.0, 20.0], [0.0, 0.0, 2.0, 5.0, -7.0, 1.0]])
    bcast = np.array([0, 1, 1, 1, 1, 1])
    cfg = SimConfig.from_dict({"comm": {"noise": noise, "queue": queue, "noise_form": form}})
    A0, Ae, alpha = cfg.comm.A0, cfg.comm.Ae, cfg.comm.alpha
    n = xy.shape[1]
    S, V, W = np.zeros((2, n)), np.zeros((2, n)), np.zeros((2, n))
    cnt = np.zeros((2, n), dtype=np.int64)
    sound_sums(0, xy, bcast, A0, Ae, alpha, False, 1, np.zeros((n, n)), np.zeros((n, n)), np.full(n, -2), S, V, cnt)
    blk_sum, blk_var, prev, curr, dI = (np.zeros((2, n)) for _ in range(5))
    blk_cnt, nblocks = np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64)
    out = []
    from swarmforage.models.comm import term_variance_original

    for k in range(steps):
        ks = np.uint64(rng.step_key(np.uint64(5), k))
        if form == "paper":
            W[:] = (cfg.comm.noise_rel_std * noise) ** 2 * V
        else:
            term_variance_original(xy, bcast, A0, Ae, alpha, noise, cfg.comm.orig_noise_mean, cfg.comm.orig_noise_std,
                                   ks, W)
        before = nblocks[0]
        filter_sample(S, W, queue, ks, blk_sum, blk_var, blk_cnt, prev, curr, dI, nblocks)
        if nblocks[0] > before:
            out.append(curr[0, 0])
    d = np.hypot(xy[0, 1:], xy[1, 1:])
    A = A0 * np.exp(-alpha * d) + Ae
    return np.array(out), A, cnt[0, 0]


def test_sound_intensity_noise_free():
    out, A, heard = _heard(0.0, 1, steps=10)
    assert heard == 5
    np.testing.assert_allclose(out, A.sum(), rtol=1e-12)


@pytest.mark.parametrize("noise, queue", [(1.0, 1), (0.5, 1), (1.0, 40)])
def test_sound_noise_mean_and_spread(noise, queue):
    """B = A(1 − ε), ε ~ N(0, (0.06x)²) per term: the sum has mean ΣA and sd 0.06x·sqrt(ΣA²);
    the Q-step block mean has sd 0.06x·sqrt(ΣA²)/sqrt(Q).

    With m samples of sd σ: SE(mean) = σ/sqrt(m); SE(sd) ≈ σ/sqrt(2(m−1)).
    """
    out, A, _ = _heard(noise, queue, steps=20_000 * queue if queue == 1 else 400_000)
    m = len(out)
    sigma = 0.06 * noise * math.sqrt((A ** 2).sum()) / math.sqrt(queue)
    assert abs(out.mean() - A.sum()) < Z * sigma / math.sqrt(m)
    assert abs(out.std(ddof=1) - sigma) < Z * sigma / math.sqrt(2 * (m - 1))
    # and the per-term model drawn independently with NumPy agrees in distribution (two-sample KS)
    g = np.random.default_rng(0)
    terms = A[None, :] * (1 - g.normal(0, 0.06 * noise, (m, queue, len(A))))
    direct = terms.sum(axis=2).mean(axis=1)
    assert stats.ks_2samp(out, direct).pvalue > 1e-4


def test_sound_noise_original_form_spread():
    """Original: s_j ~ N(μx, σx), reading ~ N(A_j, (s_j A_j)²): variance x²(μ² + σ²)ΣA² on average."""
    out, A, _ = _heard(1.0, 1, form="original", steps=20_000)
    sigma = math.sqrt((0.0583 ** 2 + 0.005 ** 2) * (A ** 2).sum())
    m = len(out)
    assert abs(out.mean() - A.sum()) < Z * sigma / math.sqrt(m)
    # the scale mixture has kurtosis close to Gaussian (σ/μ = 0.086), so the Gaussian SE of the sd holds to ~1 %
    assert abs(out.std(ddof=1) - sigma) < Z * 1.01 * sigma / math.sqrt(2 * (m - 1))


def test_filter_delta_on_known_signal():
    """Noise-free ramp S_t = a + b·t: block k of size y has mean a + b(k·y + (y−1)/2), so ΔI = b·y
    from the second block on (0 for the first), held for y steps; Q1 gives ΔI = S_t − S_{t−1} = b."""
    for y in (1, 8, 40):
        n = 1
        S = np.zeros((2, n))
        W = np.zeros((2, n))
        blk_sum, blk_var, prev, curr, dI = (np.zeros((2, n)) for _ in range(5))
        blk_cnt, nblocks = np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64)
        a, b = 1000.0, 0.5  # stays positive: the filter clips block means at 0
        held = []
        for t in range(10 * y):
            S[0, 0] = a + b * t
            S[1, 0] = a - 2 * b * t  # attraction falls
            filter_sample(S, W, y, np.uint64(t), blk_sum, blk_var, blk_cnt, prev, curr, dI, nblocks)
            held.append(dI[:, 0].copy())
        held = np.array(held)
        assert np.all(held[: 2 * y - 1] == 0.0)  # before the second block completes
        np.testing.assert_allclose(held[2 * y - 1:, 0], b * y, rtol=1e-12)
        np.testing.assert_allclose(held[2 * y - 1:, 1], -2 * b * y, rtol=1e-12)
        np.testing.assert_allclose(curr[0, 0], a + b * (9 * y + (y - 1) / 2), rtol=1e-12)


def test_tumble_angle_distribution():
    """With P_b = 1 a searching robot tumbles every step by θ ~ N(180°, 90°) wrapped to [−π, π).

    The kernel's committed turns (|θ| > 0.09 rad) are compared with the wrapped normal by
    a one-sample KS test on the conditional distribution; critical value at α = 1e-4 is
    ≈ 2.15/sqrt(m) for m samples.
    """
    cfg = SimConfig.from_dict({"world": custom_world([(-24.0, -24.0)], [(10.0, 10.0, 0.5)]), "swarm": {"n_robots": 1},
                               "controller": {"kind": "rw", "base_tumble": 1.0}})
    run, _, pr = prepared(cfg, 3)
    fresh = copy.deepcopy((run.st, run.cs))
    angles = []
    for k in range(6000):
        run.st, run.cs = copy.deepcopy(fresh)
        st = Flat(run.st, run.cs)
        st.counters[0] = k
        step(run)
        if st.turn_left[0] != 0.0:
            angles.append(st.turn_left[0])
    angles = np.array(angles)

    def wrapped_cdf(x):  # P(wrap(θ) <= x), θ ~ N(π, π/2)
        mu, sd = math.pi, math.pi / 2
        return sum(stats.norm.cdf(x + 2 * math.pi * j, mu, sd) - stats.norm.cdf(-math.pi + 2 * math.pi * j, mu, sd)
                   for j in range(-3, 4))

    thr = pr.turn_threshold
    p_small = wrapped_cdf(thr) - wrapped_cdf(-thr)
    cond = lambda x: np.where(x < -thr, wrapped_cdf(x), wrapped_cdf(-thr) + np.maximum(wrapped_cdf(x) - wrapped_cdf(thr), 0)) / (1 - p_small)  # noqa: E731
    d = stats.kstest(angles, lambda x: cond(np.asarray(x))).statistic
    assert d < 2.15 / math.sqrt(len(angles))
    # about half the mass each side: mean of the wrapped normal around ±π is symmetric
    assert abs(np.mean(angles > 0) - 0.5) < Z * math.sqrt(0.25 / len(angles))


@pytest.mark.slow
def test_random_walk_slower_than_repatt_n0q1():
    """SPEC's central claim on One50m: RepAtt N0-Q1 forages faster than Random Walk (10 seeds each)."""
    base = SimConfig()
    rw = [simulate(base.replace(controller={"kind": "rw"}), s).t_90 for s in range(10)]
    n0 = [simulate(base.replace(comm={"noise": 0.0, "queue": 1}), s).t_90 for s in range(10)]
    assert None not in rw and None not in n0
    assert np.mean(rw) > np.mean(n0)
    assert stats.ttest_ind(rw, n0, equal_var=False).pvalue < 0.01
