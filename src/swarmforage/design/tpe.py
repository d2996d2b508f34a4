"""Optuna's TPE sampler with a pruner over instances: the library alternative to :mod:`.racing`.

Each Optuna trial is one candidate, suggested by the Tree-structured Parzen Estimator
(:class:`optuna.samplers.TPESampler`, seeded): a :class:`~.space.Categorical` dimension is
``suggest_categorical``, :class:`~.space.Integer` ``suggest_int(lo, hi, log=…)`` and
:class:`~.space.Real` ``suggest_float(lo, hi, log=…)``. A trial is evaluated block by block
on a fixed list of ``blocks`` (instance, rep) pairs — the same for every trial (common random
numbers) — and after block ``k`` reports the running mean score ``(1/k) Σ score`` as its
intermediate value at step ``k``; the pruner (:class:`optuna.pruners.SuccessiveHalvingPruner`
by default: asynchronous successive halving, reduction factor 3, minimum resource
``first_test`` blocks) stops the trials that trail the others at the same step. A trial
that finishes every block is complete with its mean score as value; the best complete
trial is the result, the next best ones the elites.

The budget counts runs as the race does (the objective's ``requested``, reference runs
included) and is never exceeded: a block that would pass it is not started and its trial
is told pruned. A suggestion already evaluated costs nothing (its runs are cached), so the
search also stops after ``max_idle`` consecutive trials that spent no run (a TPE that keeps
proposing known candidates on a small categorical space).
"""

from __future__ import annotations

import math
from typing import Any, Callable, Mapping

import numpy as np

from ..config import ConfigError
from .racing import Candidate, RaceOutcome, block_order
from .space import Categorical, Dimension, Integer

__all__ = ["tpe_search"]


def _suggest(trial: Any, name: str, dim: Dimension) -> Any:
    if isinstance(dim, Categorical):
        return trial.suggest_categorical(name, list(dim.values))
    if isinstance(dim, Integer):
        return trial.suggest_int(name, dim.lo, dim.hi, log=dim.log)
    return trial.suggest_float(name, float(dim.lo), float(dim.hi), log=dim.log)


def tpe_search(objective: Any, dims: Mapping[str, Dimension], budget: int, seed: int = 0, first_test: int = 5,
               n_blocks: int | None = None, pruner: Any = None, max_idle: int = 50,
               progress: Callable[[dict[str, Any]], None] | None = None) -> RaceOutcome:
    """TPE + pruning within ``budget`` runs (module docstring); returns a :class:`~.racing.RaceOutcome`.

    ``n_blocks``: blocks per complete trial (default: two reps of every instance, at least
    ``first_test + 1``).
    """
    import optuna
    import pandas as pd

    if isinstance(budget, bool) or not isinstance(budget, int) or budget < 1:
        raise ConfigError("budget", budget, "must be a number of runs >= 1")
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    n_inst = len(objective.instances)
    n_blocks = n_blocks or max(first_test + 1, 2 * n_inst)
    rng = np.random.default_rng(seed)
    blocks = block_order(n_inst, rng, math.ceil(n_blocks / n_inst))[:n_blocks]
    sampler = optuna.samplers.TPESampler(seed=seed)
    pruner = pruner or optuna.pruners.SuccessiveHalvingPruner(min_resource=first_test, reduction_factor=3)
    study = optuna.create_study(direction="minimize", sampler=sampler, pruner=pruner)
    start = len(objective.requested)
    rows: list[pd.DataFrame] = []
    trace: list[dict[str, Any]] = []
    params_of: list[dict[str, Any]] = []
    complete: list[tuple[float, int]] = []
    partial: list[tuple[int, float, int]] = []  # (−blocks, mean score, id) of pruned trials
    idle = 0
    best_score = math.nan

    def spent() -> int:
        return len(objective.requested) - start

    exhausted = False
    while not exhausted and idle < max_idle:
        trial = study.ask()
        params = {name: _suggest(trial, name, dim) for name, dim in dims.items()}
        cid = len(params_of)
        params_of.append(params)
        before = spent()
        scores: list[float] = []
        state = optuna.trial.TrialState.COMPLETE
        for k, (inst, rep) in enumerate(blocks):
            if spent() + objective.cost([params], [inst], [rep]) > budget:
                exhausted = True
                state = optuna.trial.TrialState.PRUNED
                break
            frame = objective.evaluate([params], [inst], [rep])
            score = float(frame["score"].iloc[0])
            scores.append(score if math.isfinite(score) else math.inf)
            rows.append(frame.assign(candidate=cid, iteration=trial.number, block=k + 1, runs=spent(),
                                     **{n: [v] * len(frame) for n, v in params.items()}))
            trial.report(float(np.mean(scores)), k + 1)
            if trial.should_prune():
                state = optuna.trial.TrialState.PRUNED
                break
        if state == optuna.trial.TrialState.COMPLETE:
            value = float(np.mean(scores))
            study.tell(trial, value)
            complete.append((value, cid))
        else:
            study.tell(trial, state=state)
            if scores:
                partial.append((-len(scores), float(np.mean(scores)), cid))
        idle = idle + 1 if spent() == before else 0
        if complete:
            best_score = min(complete)[0]
        trace.append({"iteration": trial.number, "block": len(scores), "runs": spent(),
                      "alive": len(complete),  # trials complete so far (one trial runs at a time)
                      "leader": min(complete)[1] if complete else cid, "leader_score": best_score})
        if progress:
            progress({"runs": spent(), "budget": budget, "alive": len(complete), "best_score": best_score,
                      "iteration": trial.number, "note": f"trial {trial.number + 1}, {len(complete)} complete"})
    if not complete and not partial:
        raise ConfigError("budget", budget, "is too small to evaluate one candidate on one block")
    # complete trials by value; with none (a tiny budget), the trials that got furthest, by mean
    ranked = sorted(complete) if complete else [(m, cid) for _, m, cid in sorted(partial)]
    seen: set[str] = set()
    elites = []
    for _, cid in ranked:
        key = repr(sorted(params_of[cid].items()))
        if key not in seen:
            seen.add(key)
            elites.append(dict(params_of[cid]))
    history = pd.concat(rows, ignore_index=True) if rows else pd.DataFrame()
    return RaceOutcome(best=elites[0], elites=elites[:5], runs=spent(), history=history, trace=pd.DataFrame(trace),
                       candidates=[Candidate(i, p, 0) for i, p in enumerate(params_of)])
