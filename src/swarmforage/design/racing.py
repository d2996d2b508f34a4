"""Iterated racing (irace's method, López-Ibáñez et al. 2016) over an objective's instances.

A *race* evaluates a set of candidates block by block — a block is one (instance, rep) pair of
the objective, the same for every candidate (common random numbers) — and after the first
``first_test`` blocks, and then every ``each_test`` blocks, discards the candidates a
statistical test finds worse than the best:

- ``test="friedman"`` (irace's default F-race): the scores of the blocks seen so far form a
  matrix ``X`` (blocks × alive candidates); the Friedman test on the within-block ranks
  ``χ²_F = 12/(n k (k+1)) Σ_j R_j² − 3 n (k+1)`` (``R_j`` the rank sum of candidate ``j`` over
  ``n`` blocks, ``k`` candidates) rejects "all equal" at ``alpha``; then the Conover post-hoc
  test (:func:`scikit_posthocs.posthoc_conover_friedman`, as irace's own) compares each
  candidate with the one of the lowest rank sum and discards those with ``p < alpha``. With
  two candidates left, the Wilcoxon signed-rank test (:func:`scipy.stats.wilcoxon`) decides.
- ``test="t-test"``: a paired t-test (:func:`scipy.stats.ttest_rel`) of each candidate against
  the one of the lowest mean score, discarding those worse with ``p < alpha`` (irace's
  ``t-test``, no multiplicity correction).

A race stops when its share of the budget is spent, when the next block would exceed the
tune's budget, or when at most ``n_min`` candidates remain (after at least ``first_test``
blocks). Its survivors, best first (lowest rank sum, then lowest mean score), are the elites.

Iterations (irace's defaults; ``d`` = number of dimensions): ``N_iter = ⌊2 + log2 d⌋``
iterations, ``n_min = ⌊2 + log2 d⌋`` elites kept. Iteration ``j`` gets the budget
``B_j = (B − spent) / (N_iter − j + 1)`` (iterations go on past ``N_iter`` while the budget lasts)
and races ``N_j = ⌊B_j / ((first_test + each_test · min(5, j)) · (1 + c))⌋`` candidates
(``c`` the reference runs per candidate run of a block, 1/N for N candidates, so a block of
N candidates costs N + 1 runs): the elites of the last race plus new ones sampled around
them. A new candidate's parent is an elite drawn with probability ``(n_e − r + 1) / (n_e (n_e + 1)/2)``
by its rank ``r``; then, per dimension,

- numeric (:class:`~.space.Real`, :class:`~.space.Integer`, on their unit interval, log scale
  included): ``u ~ N(u_parent, σ_j)`` truncated to [0, 1], ``σ_1 = 1/2`` and
  ``σ_j = σ_{j−1} (1/N_j^new)^{1/d}`` (the spread shrinks as the search converges);
- categorical: a value drawn from the parent's probability vector, which the child inherits
  as ``p ← p (1 − (j−1)/N_iter) + 𝟙[v = parent's value] (j−1)/N_iter``.

Elites keep their results: the objective reads runs it has asked for back from its cache
(they cost no new budget), and an elite is not discarded before the race has reached the
blocks it had already been evaluated on (irace's elitist racing). The first iteration samples
uniformly (plus any ``initial`` candidates, e.g. a controller's defaults).

Everything random draws from one :class:`numpy.random.Generator` seeded by ``seed`` and the
values depend only on their runs, so the same seed and objective give the same race, and a
race resumed on a ledger that holds some of its runs is the same race.

The objective is anything with ``instances`` (a list), ``requested`` (the run keys spent),
``cost(candidates, instance_ids, reps)`` and ``evaluate(candidates, instance_ids, reps)``
returning a frame with at least ``candidate``, ``instance``, ``rep`` and ``score`` (lower is
better) — :class:`~.objective.Objective`, or a synthetic one in tests.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from ..config import ConfigError
from .space import Categorical, Dimension, Integer

__all__ = ["RaceSettings", "RaceOutcome", "Candidate", "race", "block_order", "TESTS", "eliminate"]

#: Statistical tests a race can use.
TESTS = ("friedman", "t-test")


@dataclass(frozen=True)
class RaceSettings:
    """irace's race parameters (its defaults).

    first_test : blocks before the first test (irace ``T_first`` = 5).
    each_test : blocks between two tests (``T_each`` = 1).
    alpha : significance level of the tests.
    test : one of :data:`TESTS`.
    n_iterations : ``None``: ``⌊2 + log2 d⌋``.
    n_min : survivors that end a race; ``None``: ``⌊2 + log2 d⌋``.
    """

    first_test: int = 5
    each_test: int = 1
    alpha: float = 0.05
    test: str = "friedman"
    n_iterations: int | None = None
    n_min: int | None = None

    def __post_init__(self):
        for name in ("first_test", "each_test"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ConfigError(f"race.{name}", v, "must be an integer >= 1")
        if not (isinstance(self.alpha, (int, float)) and 0 < self.alpha < 1):
            raise ConfigError("race.alpha", self.alpha, "must be in (0, 1)")
        if self.test not in TESTS:
            raise ConfigError("race.test", self.test, "must be one of " + ", ".join(TESTS))
        for name in ("n_iterations", "n_min"):
            v = getattr(self, name)
            if v is not None and (isinstance(v, bool) or not isinstance(v, int) or v < 1):
                raise ConfigError(f"race.{name}", v, "must be an integer >= 1")


@dataclass
class Candidate:
    """One configuration in the race: its id (creation order), its values and its sampling state."""

    id: int
    params: dict[str, Any]
    iteration: int
    parent: int | None = None
    probabilities: dict[str, np.ndarray] = field(default_factory=dict)  # categorical dims
    seen: int = 0  # blocks it has results on


@dataclass
class RaceOutcome:
    """What a race (all its iterations) found.

    best : the best candidate's values; elites : the final survivors' values, best first.
    runs : runs spent (``len(objective.requested)``).
    history : one row per evaluation (iteration, block, instance, rep, candidate id, the
        candidate's fields, score and the objective's other columns).
    trace : one row per block: iteration, block, runs spent, candidates alive after the test,
        the leader's id and mean score.
    candidates : every candidate raced, by id.
    """

    best: dict[str, Any]
    elites: list[dict[str, Any]]
    runs: int
    history: Any
    trace: Any
    candidates: list[Candidate]


def block_order(n_instances: int, rng: np.random.Generator, n_reps: int) -> list[tuple[int, int]]:
    """Blocks ``(instance, rep)``: rep 0 of every instance in a random order, then rep 1, …"""
    out = []
    for rep in range(n_reps):
        out += [(int(i), rep) for i in rng.permutation(n_instances)]
    return out


def _ranks(x: np.ndarray) -> np.ndarray:
    from scipy.stats import rankdata

    return np.apply_along_axis(rankdata, 1, x)


def eliminate(scores: np.ndarray, alpha: float, test: str) -> np.ndarray:
    """Which columns of ``scores`` (blocks × candidates, lower is better) survive the test.

    NaN scores rank last (as +inf). Returns a boolean mask over the columns.
    """
    from scipy import stats

    x = np.where(np.isnan(scores), np.inf, scores)
    n, k = x.shape
    keep = np.ones(k, dtype=bool)
    if k < 2 or n < 2:
        return keep
    if test == "friedman":
        ranks = _ranks(x)
        sums = ranks.sum(axis=0)
        best = int(np.argmin(sums))
        if np.all(ranks == ranks[:, :1]):  # every block a tie: nothing to tell apart
            return keep
        if k == 2:
            d = x[:, 1 - best] - x[:, best]
            d = d[np.isfinite(d)]
            if d.size == 0 or np.all(d == 0):
                return keep
            p = stats.wilcoxon(d, alternative="greater", zero_method="zsplit").pvalue
            keep[1 - best] = not p < alpha
            return keep
        p = stats.friedmanchisquare(*(x[:, j] for j in range(k))).pvalue
        if not p < alpha:
            return keep
        import scikit_posthocs as sp

        post = np.asarray(sp.posthoc_conover_friedman(ranks), dtype=float)
        for j in range(k):
            if j != best and sums[j] > sums[best] and post[best, j] < alpha:
                keep[j] = False
        return keep
    # paired t-tests against the best mean; +inf (NaN) scores become the worst finite value seen
    finite = np.isfinite(x)
    worst = np.max(x[finite]) if finite.any() else 0.0
    y = np.where(finite, x, worst)
    means = y.mean(axis=0)
    best = int(np.argmin(means))
    for j in range(k):
        if j == best or means[j] <= means[best]:
            continue
        d = y[:, j] - y[:, best]
        if np.all(d == d[0]):
            keep[j] = not d[0] > 0 if n >= 2 else True
            continue
        p = stats.ttest_rel(y[:, j], y[:, best], alternative="greater").pvalue
        keep[j] = not p < alpha
    return keep


def _leaders(scores: np.ndarray) -> np.ndarray:
    """Column order best first: lowest rank sum, then lowest mean score, then creation order."""
    x = np.where(np.isnan(scores), np.inf, scores)
    sums = _ranks(x).sum(axis=0) if x.shape[0] else np.zeros(x.shape[1])
    means = np.array([np.mean(c[np.isfinite(c)]) if np.isfinite(c).any() else np.inf for c in x.T])
    return np.lexsort((np.arange(x.shape[1]), means, sums))


def _plain(value: Any) -> Any:
    return value.item() if isinstance(value, np.generic) else value


def _key(params: Mapping[str, Any]) -> tuple:
    return tuple((k, repr(_plain(v))) for k, v in sorted(params.items()))


class _Sampler:
    """irace's sampling: uniform in the first iteration, then around elites (module docstring)."""

    def __init__(self, dims: Mapping[str, Dimension], rng: np.random.Generator, n_iterations: int):
        self.dims = dict(dims)
        self.rng = rng
        self.n_iterations = n_iterations
        self.sigma = 0.5

    def size(self) -> float:
        """Distinct candidates of the space (inf with a numeric dimension of a real range)."""
        total = 1.0
        for d in self.dims.values():
            if isinstance(d, Categorical):
                total *= len(d)
            elif isinstance(d, Integer):
                total *= d.hi - d.lo + 1
            else:
                return math.inf
        return total

    def uniform(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        params = {k: _plain(d.sample(self.rng)) for k, d in self.dims.items()}
        probs = {k: np.full(len(d), 1.0 / len(d)) for k, d in self.dims.items() if isinstance(d, Categorical)}
        return params, probs

    def around(self, parent: Candidate, iteration: int) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        params: dict[str, Any] = {}
        probs: dict[str, np.ndarray] = {}
        share = min(iteration - 1, self.n_iterations - 1) / self.n_iterations
        for k, d in self.dims.items():
            if isinstance(d, Categorical):
                p = parent.probabilities.get(k, np.full(len(d), 1.0 / len(d)))
                hit = np.zeros(len(d))
                hit[d.index(parent.params[k])] = 1.0
                p = p * (1.0 - share) + hit * share
                p = p / p.sum()
                probs[k] = p
                params[k] = d.values[min(len(d) - 1, int(np.searchsorted(np.cumsum(p), self.rng.random())))]
            else:
                u0 = d.to_unit(parent.params[k])
                for _ in range(100):  # truncated normal by rejection
                    u = float(self.rng.normal(u0, self.sigma))
                    if 0.0 <= u <= 1.0:
                        break
                else:
                    u = min(1.0, max(0.0, u0))
                params[k] = _plain(d.from_unit(u))
        return params, probs

    def soft_restart(self, elites: Sequence[Candidate]) -> None:
        """irace's soft restart: mix each elite's categorical probabilities with the uniform
        ``p ← (p + 1/|values|) / 2`` and widen the numeric spread back to ``σ = 1/4``."""
        for c in elites:
            c.probabilities = {k: (p + 1.0 / len(p)) / 2.0 for k, p in c.probabilities.items()}
        self.sigma = max(self.sigma, 0.25)

    def shrink(self, n_new: int) -> None:
        self.sigma *= (1.0 / max(1, n_new)) ** (1.0 / max(1, len(self.dims)))


def race(objective: Any, dims: Mapping[str, Dimension], budget: int, seed: int = 0,
         settings: RaceSettings | None = None, initial: Sequence[Mapping[str, Any]] = (),
         max_reps: int = 1000, progress: Callable[[dict[str, Any]], None] | None = None) -> RaceOutcome:
    """Iterated racing of candidates over ``objective`` within ``budget`` runs (module docstring).

    ``budget`` counts every run the objective is asked for (reference runs included) and is
    never exceeded: a block whose runs would pass it is not started. ``initial``: candidates
    raced in the first iteration before the sampled ones. ``progress`` is called after every
    block with ``{"runs", "budget", "alive", "best_score", "iteration"}``.
    """
    import pandas as pd

    s = settings or RaceSettings()
    if isinstance(budget, bool) or not isinstance(budget, int) or budget < 1:
        raise ConfigError("budget", budget, "must be a number of runs >= 1")
    d = max(1, len(dims))
    n_iter = s.n_iterations or int(2 + math.log2(d))
    n_min = s.n_min or int(2 + math.log2(d))
    rng = np.random.default_rng(seed)
    sampler = _Sampler(dims, rng, n_iter)
    blocks = block_order(len(objective.instances), rng, max_reps)
    candidates: list[Candidate] = []
    known: dict[tuple, int] = {}
    results: dict[int, list[float]] = {}  # candidate id -> scores on blocks 0, 1, …
    rows: list[pd.DataFrame] = []
    trace: list[dict[str, Any]] = []
    elites: list[Candidate] = []
    start = len(objective.requested)

    def spent() -> int:
        return len(objective.requested) - start

    def new(params: dict[str, Any], probs: dict[str, np.ndarray], iteration: int, parent: int | None) -> Candidate:
        c = Candidate(len(candidates), params, iteration, parent, probs)
        candidates.append(c)
        known[_key(params)] = c.id
        results[c.id] = []
        return c

    iteration = 0
    best_score = math.nan
    exhausted = False
    while not exhausted:
        iteration += 1
        left = budget - spent()
        b_j = left / max(1, n_iter - iteration + 1)
        per = s.first_test + s.each_test * min(5, iteration)
        n_j = int(b_j // per) - 1  # a block of N candidates costs N + 1 runs (its reference run)
        n_j = int(min(n_j, len(elites) + sampler.size() - len(known)))
        if n_j < max(2, len(elites) + 1):  # a small budget still races two (or the elites and one new)
            n_j = max(2, len(elites) + 1)
        n_j = int(min(n_j, len(elites) + sampler.size() - len(known)))
        if n_j < 2 or left < 3:
            break
        pool = list(elites)
        n_new = n_j - len(pool)
        for params in (initial if iteration == 1 else ()):
            if len(pool) < n_j and _key(params) not in known:
                pool.append(new(dict(params), sampler.uniform()[1], iteration, None))
        for attempt in range(2):
            tries = 0
            while len(pool) < n_j and tries < 20 * n_j:
                tries += 1
                if not elites:
                    params, probs = sampler.uniform()
                    parent = None
                else:
                    ne = len(elites)
                    weights = np.array([ne - r for r in range(ne)], dtype=float)
                    pick = elites[int(rng.choice(ne, p=weights / weights.sum()))]
                    params, probs = sampler.around(pick, iteration)
                    parent = pick.id
                if _key(params) in known:
                    continue
                pool.append(new(params, probs, iteration, parent))
            if attempt or not elites or len(pool) - len(elites) >= max(1, n_new // 2):
                break
            sampler.soft_restart(elites)  # the elites' distributions converged: widen them and sample again
        if iteration > 1:
            sampler.shrink(n_new)
        if len(pool) < 2 or (elites and len(pool) == len(elites)):  # nothing new left to sample
            break
        protected = {c.id: c.seen for c in elites}
        alive = list(pool)
        race_budget = b_j
        race_start = spent()
        k = 0
        while True:
            if k >= len(blocks):
                exhausted = True
                break
            inst, rep = blocks[k]
            cost = objective.cost([c.params for c in alive], [inst], [rep])
            if spent() + cost > budget:
                exhausted = True
                break
            if k >= s.first_test and spent() - race_start + cost > race_budget:
                break
            frame = objective.evaluate([c.params for c in alive], [inst], [rep])
            for pos, c in enumerate(alive):
                score = float(frame.loc[frame.candidate == pos, "score"].iloc[0])
                if len(results[c.id]) <= k:
                    results[c.id].append(score)
                c.seen = max(c.seen, k + 1)
            tagged = frame.assign(candidate=[alive[p].id for p in frame.candidate], iteration=iteration, block=k,
                                  runs=spent())
            for name in dims:
                tagged[name] = [alive[p].params[name] for p in frame.candidate]
            rows.append(tagged)
            k += 1
            scores = np.array([results[c.id][:k] for c in alive]).T
            if k >= s.first_test and (k - s.first_test) % s.each_test == 0 and len(alive) > 1:
                keep = eliminate(scores, s.alpha, s.test)
                keep |= np.array([protected.get(c.id, 0) > k for c in alive])
                alive = [c for c, kept in zip(alive, keep) if kept]
                scores = scores[:, keep]
            order = _leaders(scores)
            alive = [alive[j] for j in order]
            best_score = float(np.nanmean(scores[:, order[0]]))
            trace.append({"iteration": iteration, "block": k, "runs": spent(), "alive": len(alive),
                          "leader": alive[0].id, "leader_score": best_score})
            if progress:
                progress({"runs": spent(), "budget": budget, "alive": len(alive), "best_score": best_score,
                          "iteration": iteration})
            if k >= s.first_test and len(alive) <= n_min:
                break
        if alive and k > 0:
            elites = alive[:n_min]
        if n_iter <= iteration and budget - spent() < 2 * per:
            break
    history = pd.concat(rows, ignore_index=True) if rows else pd.DataFrame()
    if not elites:
        raise ConfigError("budget", budget, f"is too small to race two candidates on one block (spent {spent()} runs)")
    return RaceOutcome(best=dict(elites[0].params), elites=[dict(c.params) for c in elites], runs=spent(),
                       history=history, trace=pd.DataFrame(trace), candidates=candidates)
