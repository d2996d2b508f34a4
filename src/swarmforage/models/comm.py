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

from ..core import rng
from ..core.jit import kernel_jit

__all__ = ["exp_neg", "exp_neg_scaled", "EXP_SCALE", "EXP_NEG_MIN", "PAIR_REFRESH", "pair_refresh_steps",
           "sound_sums", "make_heard_pass", "filter_sample", "intensity"]

#: :func:`exp_neg` is accurate (relative error < 1e-13) for arguments in [EXP_NEG_MIN, 0].
EXP_NEG_MIN = -16.0


# "contract" lets the polynomial use fused multiply-adds. Each lane is computed alone, so the
# value does not depend on the vector width; it can differ in the last bit on a CPU without
# FMA (none that numba targets today lacks it).
@kernel_jit(fastmath={"contract"}, inline="always")
def exp_neg_scaled(r):
    """``exp(256·r)`` for ``r ∈ [−1/16, 0]``: :func:`exp_neg` for callers that fold its ``1/256`` into a constant.

    Degree-8 Taylor polynomial of ``exp(r)`` (remainder ``< (1/16)^9/9! = 4·10^-17``) in
    Estrin's scheme, then eight squarings, which multiply the polynomial's rounding error by
    up to 256: relative error below 10^-13 (5·10^-14 measured, tests/test_models_comm_sums.py).
    """
    r2 = r * r
    r4 = r2 * r2
    p = ((1.0 + r) + r2 * (0.5 + r * (1.0 / 6.0))) + r4 * (
        ((1.0 / 24.0 + r * (1.0 / 120.0)) + r2 * (1.0 / 720.0 + r * (1.0 / 5040.0))) + r4 * (1.0 / 40320.0))
    p = p * p
    p = p * p
    p = p * p
    p = p * p
    p = p * p
    p = p * p
    p = p * p
    return p * p


#: ``1/256``: :func:`exp_neg` evaluates ``exp(x) = exp(x/256)^256``. Scaling by a power of two
#: is exact, so ``exp_neg_scaled((c·EXP_SCALE)·d) == exp_neg(c·d)`` bit for bit (no subnormals here).
EXP_SCALE = 0.00390625


@kernel_jit(fastmath={"contract"}, inline="always")
def exp_neg(x):
    """``exp(x)`` for ``x ∈ [−16, 0]`` with only multiplies and adds, so loops over it vectorise.

    ``exp(x) = (exp(x/256))^256`` (:func:`exp_neg_scaled`); relative error below 10^-13.
    """
    return exp_neg_scaled(x * EXP_SCALE)


def intensity(d, A0=299.18, alpha=0.12, Ae=48.18):
    """Noise-free heard amplitude ``A0·exp(−α·d) + Ae`` of one source at distance ``d`` (m); NumPy."""
    return A0 * np.exp(-alpha * np.asarray(d, dtype=float)) + Ae


#: Steps between exact recomputations of every pair's ``exp(−α·d)`` (:func:`sound_sums`).
PAIR_REFRESH = 64
#: Largest per-step exponent change ``|α·Δd| ≤ 2·α·v·dt`` for which the pair factors are updated
#: incrementally; above it every step is exact (the degree-5 factor's error, ``u^6/720``, stays < 3·10^-17).
PAIR_STEP_MAX = 0.005


def pair_refresh_steps(alpha: float, step_len: float) -> int:
    """:data:`PAIR_REFRESH`, or 1 (exact every step) when ``2·α·step_len`` exceeds :data:`PAIR_STEP_MAX`."""
    return PAIR_REFRESH if 2.0 * alpha * step_len <= PAIR_STEP_MAX else 1


@kernel_jit(fastmath={"contract"})
def sound_sums(k, xy, bcast, A0, Ae, alpha, use_exact_exp, refresh, pair_d, pair_e, pair_at, S, V, cnt):
    """Per signal and listener at step ``k``: ``S[k,i] = Σ_j A_ij``, ``V[k,i] = Σ_j A_ij²``, ``cnt[k,i]`` sources.

    Sums run over sources ``j ≠ i`` with ``bcast[j] == k + 1`` (1 repulsion, 2 attraction).
    With ``e_ij = exp(−α·d_ij)`` and ``A_ij = A0·e_ij + Ae`` (SPEC §4), the pair loop only sums
    ``Σ e`` and ``Σ e²``, and

        S = A0·Σe + Ae·cnt,    V = A0²·Σe² + 2·A0·Ae·Σe + Ae²·cnt

    per listener — the same sums, fewer operations per pair (which is where the time goes).

    Each source keeps its row of distances ``pair_d[j, i]`` and factors ``pair_e[j, i]``.
    A row is computed exactly (:func:`_add_source`) on every ``refresh``-th step and whenever
    it was not updated at step ``k − 1`` (the source was silent, or the run just began);
    otherwise it is carried forward (:func:`_update_source`):

        e_ij(k) = e_ij(k−1) · exp(−α·(d_ij(k) − d_ij(k−1)))

    where the second factor is a degree-5 polynomial of ``u = −α·Δd``, ``|u| ≤ 2·α·v·dt``
    (:data:`PAIR_STEP_MAX`; 0.0036 in the paper's settings). ``d`` itself is computed anew
    each step, so only ``e`` carries error: per step at most ``u^6/720`` plus 2.5 units of
    rounding (``2.8·10^-16`` relative), over at most ``refresh − 1 = 63`` steps below
    ``1.8·10^-14`` — on top of the exact row's ``10^-13`` (:func:`exp_neg`). The result
    depends on the step number and the broadcast history only, never on timing or threads.
    ``refresh = 1`` makes every row exact. The sums then differ from adding ``A_ij`` term
    by term by rounding only (tests/test_models_comm_sums.py).
    """
    n = xy.shape[1]
    x = xy[0]
    y = xy[1]
    E_rep = S[0]  # Σe and Σe² are accumulated in place, then turned into S and V
    E_att = S[1]
    E2_rep = V[0]
    E2_att = V[1]
    for i in range(n):
        E_rep[i] = 0.0
        E_att[i] = 0.0
        E2_rep[i] = 0.0
        E2_att[i] = 0.0
    n_rep = 0
    n_att = 0
    carry = refresh > 1 and k % refresh != 0
    for j in range(n):
        b = bcast[j]
        if b == 0:
            continue
        if b == 1:
            n_rep += 1
            E_k = E_rep
            E2_k = E2_rep
        else:
            n_att += 1
            E_k = E_att
            E2_k = E2_att
        if carry and pair_at[j] == k - 1:
            _update_source(j, x, y, alpha, pair_d[j], pair_e[j], E_k, E2_k)
        else:
            _add_source(j, x, y, alpha, use_exact_exp, pair_d[j], pair_e[j], E_k, E2_k)
        E_k[j] -= 1.0  # the source's own term, exactly 1 (e^0) in both paths
        E2_k[j] -= 1.0
        pair_at[j] = k
    for i in range(n):
        c_rep = n_rep - (1 if bcast[i] == 1 else 0)
        c_att = n_att - (1 if bcast[i] == 2 else 0)
        cnt[0, i] = c_rep
        cnt[1, i] = c_att
        V[0, i] = A0 * A0 * E2_rep[i] + 2.0 * A0 * Ae * E_rep[i] + Ae * Ae * c_rep
        V[1, i] = A0 * A0 * E2_att[i] + 2.0 * A0 * Ae * E_att[i] + Ae * Ae * c_att
        S[0, i] = A0 * E_rep[i] + Ae * c_rep
        S[1, i] = A0 * E_att[i] + Ae * c_att


@kernel_jit(inline="always")
def _add_source(j, x, y, alpha, use_exact_exp, d_row, e_row, E_k, E2_k):
    """Source ``j``'s row exactly: ``d_ij`` into ``d_row``, ``e_ij = exp(−α·d_ij)`` into ``e_row`` and ``E_k``, ``e²`` into ``E2_k``.

    The loop runs over every ``i`` (no branch, so it vectorises), the source's own term
    included; that term is ``exp(0) = 1`` exactly and :func:`sound_sums` takes it off again.
    Inlined into :func:`sound_sums` (a call per source cost a third of the sums: the
    polynomial's constants were reloaded and the overlap checks redone each time), with
    ``−α/256`` computed once (:data:`EXP_SCALE`).
    """
    xj = x[j]
    yj = y[j]
    if use_exact_exp:
        for i in range(x.shape[0]):
            d = _distance(x, y, i, xj, yj)
            _keep(i, d, np.exp(-alpha * d), d_row, e_row, E_k, E2_k)
    else:
        a = -alpha * EXP_SCALE
        for i in range(x.shape[0]):
            d = _distance(x, y, i, xj, yj)
            _keep(i, d, exp_neg_scaled(a * d), d_row, e_row, E_k, E2_k)


@kernel_jit(inline="always")
def _update_source(j, x, y, alpha, d_row, e_row, E_k, E2_k):
    """Source ``j``'s row carried one step: ``e ← e·exp(u)``, ``u = α·(d_old − d_new)``, degree-5 Taylor factor.

    The own term stays exactly 1 (``d = 0`` before and after, ``u = 0``, factor 1).
    """
    xj = x[j]
    yj = y[j]
    for i in range(x.shape[0]):
        d = _distance(x, y, i, xj, yj)
        u = alpha * (d_row[i] - d)
        e = e_row[i] * (1.0 + u * (1.0 + u * (0.5 + u * (1.0 / 6.0 + u * (1.0 / 24.0 + u * (1.0 / 120.0))))))
        _keep(i, d, e, d_row, e_row, E_k, E2_k)


@kernel_jit(inline="always")
def _distance(x, y, i, xj, yj):
    """``|p_i − p_j|`` (m)."""
    dx = x[i] - xj
    dy = y[i] - yj
    return np.sqrt(dx * dx + dy * dy)


@kernel_jit(inline="always")
def _keep(i, d, e, d_row, e_row, E_k, E2_k):
    """Store listener ``i``'s distance and factor in its source's row; add ``e`` to ``E_k[i]``, ``e²`` to ``E2_k[i]``."""
    d_row[i] = d
    e_row[i] = e
    E_k[i] += e
    E2_k[i] += e * e


def make_heard_pass(heard, label: str):
    """The compiled pass that applies a noise form's per-source ``heard`` hook to this step's sums.

    ``heard_pass(k_step, bcast, A0, Ae, pair_e, noise, S, V, cnt)`` runs right after
    :func:`sound_sums` (whose ``pair_e[j, i] = e_ij`` rows are those of this step for every
    source ``j`` that broadcasts). For each received term, ``a = A0·e_ij + Ae`` and
    ``g = heard(i, j, k, a, rng.robot_key(k_step, j), noise)`` (models.noise): ``g = 1`` leaves
    the sums alone, ``g < 0`` removes the term (``S −= a``, ``V −= a²``, ``cnt −= 1``), other
    ``g`` scale it (``S += (g − 1)·a``, ``V += (g² − 1)·a²``). A listener left with no source
    of a signal gets ``S = V = 0`` exactly; otherwise ``S, V`` are clipped at 0 (the
    subtractions' rounding, relative ``~n·10^-16`` of the noise-free sum, could leave them
    just below). One extra pass over the pairs; a term with ``g = 1`` adds exactly 0, so the
    sums stay those of the fast path of :func:`sound_sums` bit for bit. ``label`` names the compiled pass (cache).
    """

    def heard_pass(k_step, bcast, A0, Ae, pair_e, noise, S, V, cnt):
        n = bcast.shape[0]
        for j in range(n):
            b = bcast[j]
            if b == 0:
                continue
            k = b - 1
            k_source = rng.robot_key(k_step, j)
            e_row = pair_e[j]
            S_k = S[k]
            V_k = V[k]
            cnt_k = cnt[k]
            for i in range(n):  # no branch but selects, so the loop can vectorise
                a = A0 * e_row[i] + Ae
                g = heard(i, j, k, a, k_source, noise)
                g = 1.0 if i == j else g  # the source does not hear itself
                lost = g < 0.0
                S_k[i] += -a if lost else (g - 1.0) * a  # exactly + 0.0 when g = 1
                V_k[i] += -(a * a) if lost else (g * g - 1.0) * (a * a)
                cnt_k[i] -= 1 if lost else 0
        for i in range(n):
            for k in range(2):
                if cnt[k, i] == 0:
                    S[k, i] = 0.0
                    V[k, i] = 0.0
                else:
                    if S[k, i] < 0.0:
                        S[k, i] = 0.0
                    if V[k, i] < 0.0:
                        V[k, i] = 0.0

    heard_pass.__qualname__ = f"heard_pass_{label}"
    return kernel_jit(heard_pass, inline="always", label=f"heard_pass[{label}]")


@kernel_jit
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


@kernel_jit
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


@kernel_jit(inline="always")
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
