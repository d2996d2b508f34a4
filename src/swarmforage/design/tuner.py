"""``swarmforage.tune``: find a controller's best fields by racing, then validate the elites on fresh seeds.

::

    import swarmforage as sf
    result = sf.tune(sf.SimConfig(), space={"controller.a_m": [1, 2, 4, 6, 8, 10],
                                             "controller.a_d": sf.Real(1, 1000, log=True)},
                     instances={"world": ["One50m", "Uniform50m"]}, budget=2000, store="tune.sqlite")
    result.best, result.validation

1. The space is checked against the base (:func:`.space.check_space`), then the
   :class:`~.objective.Objective` runs every evaluation as a ledger run (resumable, common
   random numbers, normalised by ``reference``).
2. ``method="race"`` (default): iterated racing (:mod:`.racing`); ``method="tpe"``: Optuna's
   TPE with successive-halving pruning over the instances (:mod:`.tpe`). Both stop within
   ``budget`` runs, reference runs included.
3. Validation: the elites (and any ``compare`` candidates, e.g. the study's winner) run
   ``validate`` fresh repetitions of every instance, with seeds from another namespace
   (``"{namespace}-validation"``), the same seeds for all of them. These runs come on top of
   the budget (``(elites + compare + 1) × instances × validate`` runs at most). The validated
   score of a candidate is the study's: the mean over instances of the per-instance ratio of
   means ``S = (1/I) Σ_i mean_r(value_ir) / mean_r(reference_ir)`` (raw mean values when
   ``reference`` is ``None``), with a 95 % percentile bootstrap CI (2,000 resamples of the reps
   within each instance, paired with the reference runs, seeded by ``seed``).

The result is a :class:`TuneResult`. A progress bar on stderr shows runs spent / budget, the
candidates alive and the best score so far.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from ..config import ConfigError, SimConfig
from .objective import DEFAULT_NAMESPACE, Objective
from .racing import RaceOutcome, RaceSettings, race
from .space import Space, check_space, configure

__all__ = ["tune", "TuneResult", "METHODS", "validated_scores"]

#: Search methods of :func:`tune`.
METHODS = ("race", "tpe")
#: Bootstrap resamples of the validation CI.
BOOTSTRAP = 2000


@dataclass
class TuneResult:
    """What :func:`tune` found.

    best : the search's best candidate's fields ``{field: value}`` (elite 1; chosen before the
        validation, so its validated score is unbiased by the choice).
    best_config : ``base`` with ``best`` set (no instance fields).
    elites : the search's final elites, best first.
    runs : runs the search spent (≤ budget; validation runs not counted).
    history : every evaluation of the search (:class:`~.racing.RaceOutcome` ``history``).
    trace : per block: runs spent, candidates alive, the leader's score (for the figure).
    validation : per validated candidate and instance (``instance = "all"`` for the score over
        instances): ``name``, ``mean_value``, ``mean_reference``, ``score``, ``ci_low``,
        ``ci_high``, ``reps``, ``censored``; empty when ``validate = 0``.
    score : the best's validated score (its search score when not validated).
    validation_runs : runs the validation used.
    """

    best: dict[str, Any]
    best_config: SimConfig
    elites: list[dict[str, Any]]
    runs: int
    history: Any
    trace: Any
    validation: Any
    score: float
    method: str = "race"
    validation_runs: int = 0
    outcome: RaceOutcome | None = field(default=None, repr=False)

    def to_json_dict(self) -> dict[str, Any]:
        """``{"best": {...}, "runs": N, "score": x, "elites": [...]}`` (the CLI's ``--json``)."""
        return {"best": self.best, "runs": self.runs, "score": self.score, "elites": self.elites,
                "method": self.method, "validation_runs": self.validation_runs}


def _bootstrap(values: list[np.ndarray], refs: list[np.ndarray] | None, rng: np.random.Generator) -> tuple[float, float]:
    """95 % percentile CI of ``S`` resampling reps within each instance (pairs kept together)."""
    draws = np.zeros(BOOTSTRAP)
    for i, v in enumerate(values):
        idx = rng.integers(0, len(v), size=(BOOTSTRAP, len(v)))
        num = v[idx].mean(axis=1)
        draws += num / refs[i][idx].mean(axis=1) if refs is not None else num
    draws /= len(values)
    return float(np.quantile(draws, 0.025)), float(np.quantile(draws, 0.975))


def validated_scores(frame: Any, names: Sequence[str], instances: Sequence[Mapping[str, Any]], normalised: bool,
                     seed: int = 0) -> Any:
    """The validation table of an :meth:`Objective.evaluate` frame (module docstring, step 3)."""
    import pandas as pd

    rows = []
    rng = np.random.default_rng(seed)
    for c, name in enumerate(names):
        part = frame[frame.candidate == c]
        values, refs = [], []
        for i, inst in enumerate(instances):
            cell = part[part.instance == i]
            v = cell.value.to_numpy(dtype=float)
            r = cell.reference_value.to_numpy(dtype=float)
            values.append(v)
            refs.append(r)
            score = v.mean() / r.mean() if normalised else v.mean()
            lo, hi = _bootstrap([v], [r] if normalised else None, rng)
            rows.append({"candidate": c, "name": name, "instance": ", ".join(f"{k}={w}" for k, w in inst.items()),
                         "mean_value": v.mean(), "mean_reference": r.mean() if normalised else math.nan,
                         "score": score, "ci_low": lo, "ci_high": hi, "reps": len(v),
                         "censored": int(cell.censored.sum())})
        total = float(np.mean([v.mean() / r.mean() if normalised else v.mean() for v, r in zip(values, refs)]))
        lo, hi = _bootstrap(values, refs if normalised else None, rng)
        rows.append({"candidate": c, "name": name, "instance": "all", "mean_value": float(np.mean([v.mean() for v in values])),
                     "mean_reference": float(np.mean([r.mean() for r in refs])) if normalised else math.nan,
                     "score": total, "ci_low": lo, "ci_high": hi, "reps": int(sum(len(v) for v in values)),
                     "censored": int(part.censored.sum())})
    return pd.DataFrame(rows)


def _label(candidate: Mapping[str, Any]) -> str:
    """``a_m=4, a_d=100`` (section names left out where the field names alone are unique)."""
    short = [k.rpartition(".")[2] for k in candidate]
    names = short if len(set(short)) == len(short) else list(candidate)
    return ", ".join(f"{n}={v:.4g}" if isinstance(v, float) else f"{n}={v}" for n, v in zip(names, candidate.values()))


class _Bar:
    """The tune's progress bar: runs spent / budget, candidates alive, best score so far."""

    def __init__(self, budget: int, enabled: bool):
        self.bar = None
        if enabled:
            from ..progress import bar

            self.bar = bar(budget, "tune", unit="runs")

    def __call__(self, p: Mapping[str, Any]) -> None:
        if self.bar is not None:
            from ..progress import advance

            best = p["best_score"]
            stage = p.get("note") or f"iteration {p['iteration']}, {p['alive']} alive"
            advance(self.bar, p["runs"], f"{stage}, best {best:.4g}" if best == best else stage)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None


def tune(base: SimConfig, space: Space, instances: Mapping[str, Sequence[Any]] | Sequence[Mapping[str, Any]],
         budget: int, reference: Mapping[str, Any] | None = {"controller.kind": "rw"},  # noqa: B006
         metric: str = "t_90", seed: int = 0, workers: int | None = None, store: str | Path | None = None,
         executor: Any = "local", validate: int = 10, *, method: str = "race", settings: RaceSettings | None = None,
         initial: Sequence[Mapping[str, Any]] = (), compare: Mapping[str, Mapping[str, Any]] | None = None,
         scheduler: str | None = None, progress: bool = True, objective: Any = None,
         namespace: str = DEFAULT_NAMESPACE) -> TuneResult:
    """Tune the fields of ``space`` on ``instances`` within ``budget`` runs (module docstring).

    Parameters
    ----------
    base, space, instances, reference, metric, store, workers, executor, scheduler : see
        :class:`~.objective.Objective` and :func:`.space.check_space`.
    budget : runs the search may spend, reference runs included (never exceeded).
    seed : seeds the search's sampling (the runs' seeds come from the instances and reps).
    validate : fresh repetitions per instance for the validation (0: none).
    method : ``"race"`` (iterated racing) or ``"tpe"`` (Optuna TPE + successive halving).
    settings : the race's :class:`~.racing.RaceSettings`.
    initial : candidates raced from the start (e.g. the controller's defaults).
    compare : named candidates validated beside the elites, e.g. ``{"study": {...}}``.
    objective : an objective to use instead of building one (tests inject a synthetic one;
        ``base`` is then only used for ``best_config``).
    """
    if method not in METHODS:
        raise ConfigError("method", method, "must be one of " + ", ".join(METHODS))
    if isinstance(validate, bool) or not isinstance(validate, int) or validate < 0:
        raise ConfigError("validate", validate, "must be a number of repetitions >= 0")
    dims = check_space(base, space) if objective is None else _dims_only(space)
    for c in list(initial) + list((compare or {}).values()):
        for k, v in c.items():
            if k not in dims:
                raise ConfigError(f"candidate.{k}", v, "must be a field of the space: " + ", ".join(dims))
    owned = objective is None
    obj = objective or Objective(base, instances, metric=metric, reference=reference, store=store, workers=workers,
                                 executor=executor, scheduler=scheduler, namespace=namespace)
    bar = _Bar(budget, progress)
    try:
        if method == "race":
            outcome = race(obj, dims, budget, seed=seed, settings=settings, initial=initial, progress=bar)
        else:
            from .tpe import tpe_search

            s = settings or RaceSettings()
            outcome = tpe_search(obj, dims, budget, seed=seed, first_test=s.first_test, progress=bar)
        bar.close()
        validation, best, score, used = _validate(obj, outcome, validate, compare or {}, seed, owned)
    finally:
        bar.close()
        if owned:
            obj.close()
    best_config = configure(base, best) if objective is None else base
    return TuneResult(best=best, best_config=best_config, elites=outcome.elites, runs=outcome.runs,
                      history=outcome.history, trace=outcome.trace, validation=validation, score=score,
                      method=method, validation_runs=used, outcome=outcome)


def _dims_only(space: Space):
    from .space import as_dimensions

    return as_dimensions(space)


def _validate(obj: Any, outcome: RaceOutcome, reps: int, compare: Mapping[str, Mapping[str, Any]], seed: int,
              owned: bool) -> tuple[Any, dict[str, Any], float, int]:
    """Validate the elites and ``compare`` on fresh seeds; the score is elite 1's (the search's best)."""
    import pandas as pd

    if reps == 0:
        best = outcome.best
        scores = outcome.history
        score = math.nan
        if len(scores):
            mask = np.ones(len(scores), dtype=bool)
            for k, v in best.items():
                mask &= (scores[k] == v).to_numpy()
            score = float(scores.loc[mask, "score"].mean())
        return pd.DataFrame(), dict(best), score, 0
    fresh = obj.fresh(f"{obj.namespace}-validation") if hasattr(obj, "fresh") else obj
    candidates = [dict(e) for e in outcome.elites] + [dict(c) for c in compare.values()]
    names = [f"elite {k + 1}: {_label(e)}" for k, e in enumerate(outcome.elites)] + list(compare)
    start = len(fresh.requested)
    frame = fresh.evaluate(candidates, range(len(fresh.instances)),
                           range(reps) if hasattr(obj, "fresh") else range(10**6, 10**6 + reps))
    table = validated_scores(frame, names, fresh.instances, getattr(obj, "reference", True) is not None, seed)
    overall = table[table.instance == "all"]
    score = float(overall[overall.candidate == 0].score.iloc[0])  # the search's best is elite 1
    return table, dict(outcome.best), score, len(fresh.requested) - start
