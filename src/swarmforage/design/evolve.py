"""Neuroevolution of the ``mlp`` controller: an evolution strategy over its weights, evaluated through the ledger.

::

    result = swarmforage.evolve(base, instances={"world": ["One50m", "Uniform50m"]}, generations=20,
                                popsize=12, sigma0=0.5, seed=0, store="evolve.sqlite")
    result.best_config.to_toml()        # the network, as a config `swarmforage run --config` replays

The search vector is the network's weights, flattened (:func:`swarmforage.controllers.mlp_config.flatten`),
started from ``base``'s network (by default the hand-set one, which forages like Random Walk).
Generation ``g`` asks the strategy for ``popsize`` weight vectors and evaluates each on every
instance × ``reps`` repetitions through :class:`~swarmforage.design.objective.Objective` (every
evaluation a ledger run, on the local or Dask executor). The fitness of a vector is its mean
score over those runs — ``t_90 / t_90(reference)`` on the same (instance, seed), lower is better;
a censored run enters at its time limit (the objective's rule). Generation ``g`` uses the
repetitions ``g·reps … g·reps + reps − 1``: fresh seeds every generation (no over-fitting to a
few seeds), common to every vector of the generation (their ranking compares like with like).

Two strategies (``method``):

- ``"cma"`` — CMA-ES (pycma ``cma.CMAEvolutionStrategy``; its own seed is ``seed + 1``, as pycma
  reads 0 as "from the clock"), minimising the fitness; the result is the distribution mean
  (``es.mean``, pycma's recommendation under noise).
- ``"openai-es"`` — the OpenAI evolution strategy (Salimans et al. 2017): antithetic samples
  ``θ ± σ·ε_k``, ε_k ~ N(0, I); centred ranks ``F_k`` of the fitness in [−0.5, 0.5]; gradient
  estimate ``g = Σ_k F_k·ε_k / (n·σ)`` (n samples); an Adam step of size ``sigma0 / 5`` on θ
  (β₁ = 0.9, β₂ = 0.999); σ = ``sigma0`` fixed. The result is θ.

Determinism and resuming: the strategy's draws depend only on ``seed`` and on the fitness values
it was told, and every fitness is a ledger value, so the same call with the same store reruns
nothing that was stored and returns the same network; an interrupted evolution (Ctrl-C) resumed
with the same store replays the stored generations from the ledger and goes on.

At the end the result network is validated on ``validate`` fresh seeds per instance (seed
namespace ``evolve-validate``): per instance the mean t_90, the reference's on the same seeds,
the mean score and its 95 % t-interval.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from ..config import ConfigError, SimConfig, read_toml
from ..controllers.mlp_config import flatten, unflatten

__all__ = ["evolve", "EvolveResult", "METHODS", "NAMESPACE", "VALIDATION_NAMESPACE", "CMA", "OpenAIES",
           "network_candidate", "score_summary"]

METHODS = ("cma", "openai-es")
#: seed namespaces (and store experiments) of the evolution's runs and of its validation runs
NAMESPACE = "evolve"
VALIDATION_NAMESPACE = "evolve-validate"


# --------------------------------------------------------------------------- strategies
class CMA:
    """CMA-ES from pycma, asked and told (minimisation)."""

    name = "cma"

    def __init__(self, x0: np.ndarray, sigma0: float, popsize: int | None, seed: int):
        import cma

        options: dict[str, Any] = {"seed": int(seed) + 1, "verbose": -9}
        if popsize is not None:
            options["popsize"] = int(popsize)
        self.es = cma.CMAEvolutionStrategy(list(map(float, x0)), float(sigma0), options)
        self.popsize = int(self.es.popsize)

    def ask(self) -> list[np.ndarray]:
        return [np.asarray(x, dtype=float) for x in self.es.ask()]

    def tell(self, xs: Sequence[np.ndarray], fitness: Sequence[float]) -> None:
        self.es.tell(list(xs), list(map(float, fitness)))

    @property
    def mean(self) -> np.ndarray:
        return np.asarray(self.es.mean, dtype=float)

    @property
    def sigma(self) -> float:
        return float(self.es.sigma)


class OpenAIES:
    """The OpenAI evolution strategy with antithetic sampling, centred ranks and Adam (module docstring)."""

    name = "openai-es"

    def __init__(self, x0: np.ndarray, sigma0: float, popsize: int | None, seed: int):
        n = len(x0)
        self.popsize = self.popsize_for(popsize, n)
        self.theta = np.asarray(x0, dtype=float).copy()
        self._sigma = float(sigma0)
        self.lr = float(sigma0) / 5.0
        self.rng = np.random.default_rng(seed)
        self.m = np.zeros(n)
        self.v = np.zeros(n)
        self.t = 0
        self._eps: np.ndarray | None = None

    @staticmethod
    def popsize_for(popsize: int | None, n: int) -> int:
        """The population size for ``n`` weights (default 4 + ⌊3 ln n⌋); an odd one is a :class:`ConfigError`."""
        popsize = popsize if popsize is not None else 4 + int(3 * math.log(n))
        if popsize < 2 or popsize % 2:
            raise ConfigError("popsize", popsize, "must be an even number >= 2 for openai-es (antithetic pairs)")
        return int(popsize)

    def ask(self) -> list[np.ndarray]:
        half = self.rng.standard_normal((self.popsize // 2, self.theta.size))
        self._eps = np.concatenate([half, -half])
        return [self.theta + self._sigma * e for e in self._eps]

    def tell(self, xs: Sequence[np.ndarray], fitness: Sequence[float]) -> None:
        assert self._eps is not None
        f = np.asarray(fitness, dtype=float)
        ranks = np.empty(f.size)
        ranks[np.argsort(f, kind="stable")] = np.arange(f.size)
        shaped = ranks / (f.size - 1) - 0.5  # centred ranks in [-0.5, 0.5]; lower fitness, lower rank
        g = shaped @ self._eps / (f.size * self._sigma)  # estimate of the gradient of the fitness
        self.t += 1
        self.m = 0.9 * self.m + 0.1 * g
        self.v = 0.999 * self.v + 0.001 * g * g
        m_hat = self.m / (1 - 0.9 ** self.t)
        v_hat = self.v / (1 - 0.999 ** self.t)
        self.theta = self.theta - self.lr * m_hat / (np.sqrt(v_hat) + 1e-8)

    @property
    def mean(self) -> np.ndarray:
        return self.theta.copy()

    @property
    def sigma(self) -> float:
        return self._sigma


_STRATEGIES: dict[str, Callable[..., Any]] = {"cma": CMA, "openai-es": OpenAIES}


# --------------------------------------------------------------------------- results
def network_candidate(vector: Sequence[float], hidden: int) -> dict[str, Any]:
    """The candidate (``{field: value}``, :mod:`.objective`) of a flat weight vector: its config rows."""
    return {"controller.weights": [list(r) for r in unflatten(vector, hidden)]}


def score_summary(df) -> dict[str, float]:
    """Mean score of an evaluation frame's rows and its 95 % t-interval (``n`` runs; NaN bounds for n < 2)."""
    from scipy import stats

    s = df["score"].to_numpy(dtype=float)
    s = s[np.isfinite(s)]
    n = s.size
    mean = float(s.mean()) if n else math.nan
    half = float(stats.t.ppf(0.975, n - 1) * s.std(ddof=1) / math.sqrt(n)) if n > 1 else math.nan
    return {"n": n, "score": mean, "ci_low": mean - half, "ci_high": mean + half}


@dataclass
class EvolveResult:
    """What :func:`evolve` found.

    Attributes
    ----------
    best : the evolved fields, ``{"controller.hidden": h, "controller.weights": rows}``.
    best_config : ``base`` with that network (``swarmforage run --config`` replays it).
    score : the validated mean score (NaN without validation).
    generations : one row per generation: ``generation``, ``best``/``median``/``mean`` fitness
        of the population, ``best_so_far``, ``sigma``, ``runs`` spent so far.
    history : one row per evaluated vector: ``generation``, ``candidate``, ``fitness``,
        ``censored`` (share of its runs that hit the time limit).
    validation : one row per instance (then ``all``): ``instance``, ``runs``, ``t_90`` (mean
        value), ``reference_t_90``, ``score``, ``ci_low``, ``ci_high``, ``censored``.
    validation_runs : the validation's evaluation frame (seeds, run keys, values).
    runs : runs spent (evolution + validation, reference runs included; runs read back from
        the store count).
    method, seed, wall_s : the strategy, its seed, the wall time of the call (s).
    """

    best: dict[str, Any]
    best_config: SimConfig
    score: float
    generations: Any
    history: Any
    validation: Any
    validation_runs: Any
    runs: int
    method: str
    seed: int
    wall_s: float
    instances: list[dict[str, Any]] = field(default_factory=list)

    def replay_command(self, path: str = "best.toml") -> str:
        """A command that replays the first validation run of the first instance (its stored t_90 is in ``validation_runs``)."""
        row = self.validation_runs.iloc[0]
        inst = self.instances[int(row["instance"])] if self.instances else {}
        world = f" --world {inst['world']}" if "world" in inst else ""
        return f"swarmforage run --config {path}{world} --seed {int(row['seed'])} --json"

    def to_toml(self) -> str:
        """``best_config`` as TOML, after a comment saying what it is and how to replay it."""
        head = [f"# evolved by swarmforage evolve ({self.method}, seed {self.seed}, {self.runs} runs)",
                f"# validated score (t_90 / reference t_90): {self.score:.4f}"]
        if len(self.validation_runs):
            head.append(f"# replay: {self.replay_command()}")
        return "\n".join(head) + "\n" + self.best_config.to_toml()

    def save(self, folder: str | Path) -> dict[str, Path]:
        """Write ``best.toml``, ``generations.csv``, ``history.csv``, ``validation.csv`` and ``fitness.png``."""
        from ..atomic import atomic_write
        from .evolve_figures import fitness_figure

        def write_text(path: Path, text: str) -> None:
            atomic_write(path, lambda fh: fh.write(text), binary=False)

        out = Path(folder)
        out.mkdir(parents=True, exist_ok=True)
        paths = {name: out / name for name in ("best.toml", "generations.csv", "history.csv", "validation.csv",
                                                "fitness.png")}
        write_text(paths["best.toml"], self.to_toml())
        write_text(paths["generations.csv"], self.generations.to_csv(index=False))
        write_text(paths["history.csv"], self.history.to_csv(index=False))
        write_text(paths["validation.csv"], self.validation.to_csv(index=False))
        fitness_figure(self.generations, paths["fitness.png"], title=f"evolve ({self.method})")
        return paths


# --------------------------------------------------------------------------- the loop
def _check_int(name: str, value: Any, lo: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < lo:
        raise ConfigError(name, value, f"must be an integer >= {lo}")
    return int(value)


def _mlp_base(base: SimConfig, hidden: int | None) -> SimConfig:
    """``base`` with the ``mlp`` controller (its network kept if it has one, else the hand-set one)."""
    if not isinstance(base, SimConfig):
        raise ConfigError("base", type(base).__name__, "must be a SimConfig")
    if base.controller.kind != "mlp":
        return base.replace(controller={"kind": "mlp", **({"hidden": hidden} if hidden is not None else {})})
    if hidden is not None and hidden != base.controller.hidden:
        return base.replace(controller={"hidden": hidden, "weights": []})
    return base


def _instance_summary(df, instances: list[dict[str, Any]]):
    import pandas as pd

    rows = []
    groups = [(", ".join(f"{k}={v}" for k, v in instances[int(i)].items()), part) for i, part in df.groupby("instance")]
    for label, part in groups + [("all", df)]:
        s = score_summary(part)
        rows.append({"instance": label, "runs": len(part), "t_90": float(part["value"].mean()),
                     "reference_t_90": float(part["reference_value"].mean()), "score": s["score"],
                     "ci_low": s["ci_low"], "ci_high": s["ci_high"], "censored": int(part["censored"].sum())})
    return pd.DataFrame(rows)


def evolve(base: SimConfig, instances: Mapping[str, Sequence[Any]] | Sequence[Mapping[str, Any]],
           generations: int = 20, popsize: int | None = None, sigma0: float = 0.5, seed: int = 0,
           reference: Mapping[str, Any] | None = {"controller.kind": "rw"},  # noqa: B006 - read only
           metric: str = "t_90", store: str | Path | None = None, workers: int | None = None,
           executor: Any = "local", validate: int = 10, *, reps: int = 2, method: str = "cma",
           hidden: int | None = None, progress: bool = True, scheduler: str | None = None) -> EvolveResult:
    """Evolve the ``mlp`` controller's weights (module docstring); returns an :class:`EvolveResult`.

    Parameters
    ----------
    base : the configuration every run starts from (its controller becomes ``mlp`` if it is not;
        an ``mlp`` base's network is the starting point).
    instances : ``{axis: values}`` (their product) or a list of field dicts (:class:`Objective`).
    generations : strategy iterations; popsize : vectors per generation (default: the strategy's,
        4 + ⌊3 ln n⌋ for n weights); sigma0 : initial step size (the weights' units).
    seed : the strategy's seed. reference, metric, store, workers, executor, scheduler : as
        :class:`~swarmforage.design.objective.Objective`. validate : fresh seeds per instance
        for the final validation (0: none). reps : repetitions per instance per generation.
    method : ``"cma"`` or ``"openai-es"``. hidden : hidden units (default: the base's network).
    progress : show a progress bar (runs done / total, generation, best fitness so far).
    """
    from ..progress import advance, bar
    from .objective import Objective

    t0 = time.perf_counter()
    generations = _check_int("generations", generations, 1)
    reps = _check_int("reps", reps, 1)
    validate = _check_int("validate", validate, 0)
    seed = _check_int("seed", seed, 0)
    if popsize is not None:
        popsize = _check_int("popsize", popsize, 2)
    if isinstance(sigma0, bool) or not isinstance(sigma0, (int, float)) or not math.isfinite(sigma0) or sigma0 <= 0:
        raise ConfigError("sigma0", sigma0, "must be a number > 0 (the initial step size, in weight units)")
    if method not in METHODS:
        raise ConfigError("method", method, "must be one of " + ", ".join(METHODS))
    if hidden is not None:
        hidden = _check_int("hidden", hidden, 1)
    base = _mlp_base(base, hidden)
    h = base.controller.hidden
    x0 = np.array(flatten(base.controller.weights))
    if method == "openai-es":
        OpenAIES.popsize_for(popsize, x0.size)  # checked before any worker starts

    state = {"before": 0, "sweep": 0}
    tracker: dict[str, Any] = {"bar": None}

    def on_progress(p) -> None:
        if tracker["bar"] is not None:
            state["sweep"] = p.done
            advance(tracker["bar"], state["before"] + p.done)

    objective = Objective(base, instances, metric=metric, reference=reference, store=store, workers=workers,
                          executor=executor, scheduler=scheduler, namespace=NAMESPACE, progress=on_progress)
    try:
        # the workers start up (seconds each) while this process builds the strategy and its tables
        objective.start()
        strategy = _STRATEGIES[method](x0, sigma0, popsize, seed)
        pop = strategy.popsize
        n_inst = len(objective.instances)
        ids = list(range(n_inst))
        per_gen = (pop + (reference is not None)) * n_inst * reps
        total = generations * per_gen + validate * n_inst * (1 + (reference is not None))
        import pandas as pd

        tracker["bar"] = bar(total, f"evolve {method}", unit="runs", disable=not progress)
        gen_rows, hist_rows = [], []
        best_so_far = math.inf
        for g in range(generations):
            xs = strategy.ask()
            cands = [network_candidate(x, h) for x in xs]
            state["before"] = g * per_gen
            df = objective.evaluate(cands, ids, range(g * reps, (g + 1) * reps))
            fit = df.groupby("candidate")["score"].mean().reindex(range(len(xs))).to_numpy(dtype=float)
            cens = df.groupby("candidate")["censored"].mean().reindex(range(len(xs))).to_numpy(dtype=float)
            # a vector whose runs gave no score (a NaN metric) ranks last
            told = np.where(np.isfinite(fit), fit, np.nanmax(np.append(fit[np.isfinite(fit)], 1e9)) * 10)
            strategy.tell(xs, told)
            best_so_far = min(best_so_far, float(np.nanmin(fit)))
            for c, (f, cz) in enumerate(zip(fit, cens)):
                hist_rows.append({"generation": g, "candidate": c, "fitness": float(f), "censored": float(cz)})
            gen_rows.append({"generation": g, "best": float(np.nanmin(fit)), "median": float(np.nanmedian(fit)),
                             "mean": float(np.nanmean(fit)), "best_so_far": best_so_far, "sigma": strategy.sigma,
                             "runs": len(objective.requested)})
            advance(tracker["bar"], (g + 1) * per_gen, f"gen {g + 1}/{generations}, best {best_so_far:.3f}")
        best = network_candidate(strategy.mean, h)
        best_config = base.replace(controller={"weights": best["controller.weights"]})
        vdf = pd.DataFrame(columns=["candidate", "instance", "rep", "seed", "value", "censored", "reference_value",
                                    "score"])
        spent_validation = 0
        if validate:
            vobj = objective.fresh(VALIDATION_NAMESPACE)
            state["before"] = generations * per_gen
            vdf = vobj.evaluate([best], ids, range(validate))
            spent_validation = len(vobj.requested)
            advance(tracker["bar"], total, f"validated, score {score_summary(vdf)['score']:.3f}")
    finally:
        if tracker["bar"] is not None:
            tracker["bar"].close()
        objective.close()
    validation = _instance_summary(vdf, objective.instances) if len(vdf) else pd.DataFrame()
    score = float(validation["score"].iloc[-1]) if len(validation) else math.nan
    return EvolveResult(best={"controller.hidden": h, "controller.weights": best["controller.weights"]},
                        best_config=best_config, score=score, generations=pd.DataFrame(gen_rows),
                        history=pd.DataFrame(hist_rows), validation=validation, validation_runs=vdf,
                        runs=len(objective.requested) + spent_validation, method=method, seed=seed,
                        wall_s=time.perf_counter() - t0, instances=list(objective.instances))


# --------------------------------------------------------------------------- the spec file
#: keys of a spec's ``[evolve]`` table, with the :func:`evolve` argument each one sets
SPEC_KEYS = ("generations", "popsize", "sigma0", "seed", "reps", "validate", "method", "hidden", "metric",
             "reference", "store")


def load_evolve_spec(path: str | Path) -> dict[str, Any]:
    """The :func:`evolve` arguments of a spec file (TOML)::

        [evolve]                       # every key optional (the defaults of evolve())
        generations = 20
        popsize = 12
        sigma0 = 0.5
        seed = 0
        reps = 2                       # repetitions per instance per generation
        validate = 10                  # fresh seeds per instance for the final validation
        method = "cma"                 # or "openai-es"
        hidden = 4
        reference = { "controller.kind" = "rw" }   # false: raw metric values
        store = "evolve.sqlite"        # the ledger (relative to this file); --store overrides

        [instances]                    # axes, their product (as a sweep's grid)
        world = ["One50m", "Uniform50m"]

        [base]                         # a SimConfig table (profile + sections)
        run = { max_time = 2400.0 }

    Returns ``{"base": SimConfig, "instances": ..., **evolve table}``; a bad key or value is a
    :class:`ConfigError` naming it.
    """
    p = Path(path)
    data = read_toml(p, "spec file")
    unknown = set(data) - {"evolve", "instances", "base"}
    if unknown:
        raise ConfigError("spec", sorted(unknown)[0], "unknown table; allowed: evolve, instances, base")
    table = data.get("evolve", {})
    if not isinstance(table, dict):
        raise ConfigError("evolve", table, "must be a table of evolve settings")
    for key in table:
        if key not in SPEC_KEYS:
            raise ConfigError(f"evolve.{key}", table[key], "unknown key; allowed: " + ", ".join(SPEC_KEYS))
    out: dict[str, Any] = dict(table)
    if out.get("reference", True) is False:
        out["reference"] = None
    if "store" in out:
        if not isinstance(out["store"], str) or not out["store"]:
            raise ConfigError("evolve.store", out["store"], "must be a file name (relative to the spec file)")
        out["store"] = str(p.parent / out["store"])
    instances = data.get("instances")
    if not isinstance(instances, dict) or not instances:
        raise ConfigError("instances", instances, "must be a table of axes, e.g. world = [\"One50m\"]")
    out["instances"] = instances
    out["base"] = SimConfig.from_dict(data.get("base", {}))
    return out
