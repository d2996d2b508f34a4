"""Sound: intensity of the heard signals, their noise, and the listener's average filter (SPEC §4).

A source ``j`` broadcasting signal ``k`` is heard by robot ``i`` at distance ``d`` as

    A_ij = A0·exp(−α·d) + Ae                                          (SPEC §4, sound model)

and the sensed intensity is ``I_i^k = Σ_{j≠i broadcasting k} B_ij`` with ``B = A·(1 − ε)``.

Noise is applied in exactly one place, :func:`filter_sample`, in aggregate. For the paper
form, ε ~ N(0, (c·x)²) independently per (listener, source, step), so

    Σ_j A_j (1 − ε_j)  ~  N( Σ_j A_j , (c·x)² Σ_j A_j² )

exactly in distribution (a sum of independent Gaussians is Gaussian). The average filter
takes the mean of ``y`` consecutive samples; the per-step noise terms are independent, so
the block mean is ``(1/y) Σ_t S_t + (1/y)·sqrt(Σ_t σ_t²)·z`` with one standard normal ``z``
per (listener, signal, block) — again exact in distribution, and ``y`` times fewer draws.
The original form draws a relative std ``s_j ~ N(μ·x, σ·x)`` per term and a reading
``N(A_j, (s_j·A_j)²)``, i.e. conditional variance ``Σ_j s_j² A_j²``; it is aggregated the
same way. Each term is clipped at 0 in the spec; ``P(ε > 1) < 10^-60`` for c·x ≤ 0.06, so we
clip the block mean instead and say so: the two differ with probability below 10^-60 per term.

Filter (SPEC §4): every ``y`` steps ``prev ← curr``, ``curr ← mean of the last y samples``,
``ΔI = curr − prev``, held for the next ``y`` steps. ``ΔI = 0`` until two blocks are complete
(the first block has no predecessor to compare with).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..engine import rng

__all__ = ["exp_neg", "EXP_NEG_MIN", "sound_sums", "filter_sample", "intensity"]

#: :func:`exp_neg` is accurate (relative error < 1e-14) for arguments in [EXP_NEG_MIN, 0].
EXP_NEG_MIN = -16.0


# "contract" lets the polynomial use fused multiply-adds (half the instructions). Each lane is
# computed alone, so the value does not depend on the vector width; it can differ in the
# last bit on a CPU without FMA (none that numba targets today lacks it).
@njit(cache=True, fastmath={"contract"})
def exp_neg(x):
    """``exp(x)`` for ``x ∈ [−16, 0]`` with only multiplies and adds, so loops over it vectorise.

    ``exp(x) = (exp(x/32))^32``: a degree-14 Taylor polynomial of ``exp(r)``, ``r = x/32 ∈ [−0.5, 0]``
    (remainder ``0.5^15/15! < 3e-17``), then five squarings (relative error × 32).
    """
    r = x * 0.03125
    p = 1.0 + r * (1.0 + r * (0.5 + r * (1.0 / 6.0 + r * (1.0 / 24.0 + r * (1.0 / 120.0 + r * (
        1.0 / 720.0 + r * (1.0 / 5040.0 + r * (1.0 / 40320.0 + r * (1.0 / 362880.0 + r * (
            1.0 / 3628800.0 + r * (1.0 / 39916800.0 + r * (1.0 / 479001600.0 + r * (
                1.0 / 6227020800.0 + r * (1.0 / 87178291200.0))))))))))))))
    p = p * p
    p = p * p
    p = p * p
    p = p * p
    return p * p


def intensity(d, A0=299.18, alpha=0.12, Ae=48.18):
    """Noise-free heard amplitude ``A0·exp(−α·d) + Ae`` of one source at distance ``d`` (m); NumPy."""
    return A0 * np.exp(-alpha * np.asarray(d, dtype=float)) + Ae


@njit(cache=True)
def sound_sums(xy, bcast, A0, Ae, alpha, use_exact_exp, S, V, cnt):
    """Per signal and listener: ``S[k,i] = Σ_j A_ij``, ``V[k,i] = Σ_j A_ij²``, ``cnt[k,i]`` sources.

    Sums run over sources ``j ≠ i`` with ``bcast[j] == k + 1`` (1 repulsion, 2 attraction).
    The loop is source-outer and listener-inner (contiguous, vectorised); the listener's own
    term is masked out, not subtracted, so each sum is exact for its terms.
    """
    n = xy.shape[1]
    S[:, :] = 0.0
    V[:, :] = 0.0
    cnt[:, :] = 0
    for j in range(n):
        b = bcast[j]
        if b == 0:
            continue
        k = b - 1
        xj = xy[0, j]
        yj = xy[1, j]
        if use_exact_exp:
            for i in range(n):
                dx = xy[0, i] - xj
                dy = xy[1, i] - yj
                m = 0.0 if i == j else 1.0
                e = (A0 * np.exp(-alpha * np.sqrt(dx * dx + dy * dy)) + Ae) * m
                S[k, i] += e
                V[k, i] += e * e
        else:
            for i in range(n):
                dx = xy[0, i] - xj
                dy = xy[1, i] - yj
                m = 0.0 if i == j else 1.0
                e = (A0 * exp_neg(-alpha * np.sqrt(dx * dx + dy * dy)) + Ae) * m
                S[k, i] += e
                V[k, i] += e * e
        for i in range(n):
            cnt[k, i] += 1
        cnt[k, j] -= 1


@njit(cache=True)
def term_variance_original(xy, bcast, A0, Ae, alpha, noise_x, mu, sd, k_step, W):
    """Original noise form: ``W[k,i] = Σ_j s_ij² A_ij²`` with ``s_ij ~ N(μ·x, σ·x)`` per term."""
    n = xy.shape[1]
    W[:, :] = 0.0
    for i in range(n):
        kr = rng.robot_key(k_step, i)
        for j in range(n):
            b = bcast[j]
            if b == 0 or j == i:
                continue
            dx = xy[0, i] - xy[0, j]
            dy = xy[1, i] - xy[1, j]
            a = A0 * np.exp(-alpha * np.sqrt(dx * dx + dy * dy)) + Ae
            s = noise_x * (mu + sd * rng.normal(kr, rng.NOISE_TERM, j))
            W[b - 1, i] += s * s * a * a


@njit(cache=True)
def filter_sample(S, var, queue, k_step, blk_sum, blk_var, blk_cnt, prev, curr, dI, nblocks):
    """Add this step's sample of both signals for every listener; close blocks every ``queue`` steps.

    ``var[k, i]`` is this step's noise variance of listener ``i``'s sum ``S[k, i]`` (see
    the module docstring: ``(c·x)²·V`` for the paper form, ``W`` for the original).
    """
    for i in range(S.shape[1]):
        blk_sum[0, i] += S[0, i]
        blk_sum[1, i] += S[1, i]
        blk_var[0, i] += var[0, i]
        blk_var[1, i] += var[1, i]
        blk_cnt[i] += 1
        if blk_cnt[i] >= queue:
            _close_block(i, queue, k_step, blk_sum, blk_var, blk_cnt, prev, curr, dI, nblocks)


@njit(cache=True, inline="always")
def _close_block(i, queue, k_step, blk_sum, blk_var, blk_cnt, prev, curr, dI, nblocks):
    kr = rng.robot_key(k_step, i)
    for k in range(2):
        mean = blk_sum[k, i] / queue
        if blk_var[k, i] > 0.0:
            mean += np.sqrt(blk_var[k, i]) / queue * rng.normal(kr, rng.NOISE, k)
        if mean < 0.0:
            mean = 0.0
        prev[k, i] = curr[k, i]
        curr[k, i] = mean
        dI[k, i] = curr[k, i] - prev[k, i] if nblocks[i] >= 1 else 0.0
        blk_sum[k, i] = 0.0
        blk_var[k, i] = 0.0
    blk_cnt[i] = 0
    nblocks[i] += 1
