"""Where an evolution's wall time goes: timed runs in the workers, and the shares that come of them.

Used by ``bench_evolve.py --profile`` (a module of its own so that spawned workers import the run
function by name). :class:`TimedRun` is the plain simulation run function
(:func:`swarmforage.experiments.runners.run_simulation`: the same result JSON) that also returns,
as run extras the ledger does not store, the seconds it spent parsing the configuration, in
``simulate`` (state building, kernel, result; wall and CPU seconds) and serialising the result. :class:`TimingExecutor`
is the local executor with that run function, keeping those times and the coordinator's spans of
each generation (:func:`timed_objective`), and :func:`shares` splits the workers' wall time into
start-up, runs, idle heads and tails of the generations, and the coordinator's own time between them.
"""

from __future__ import annotations

import json
import os
import time
from contextlib import contextmanager
from typing import Any, Iterator

from swarmforage.executors import LocalExecutor, Outcome


class TimedRun:
    """``run(config_json, seed) -> (result_json, {"timing": {...}})``; the result JSON is run_simulation's."""

    def __call__(self, config_json: str, seed: int):
        from swarmforage.config import SimConfig
        from swarmforage.simulation import simulate

        t0 = time.perf_counter()
        config = SimConfig.from_dict(json.loads(config_json))
        t1, c1 = time.perf_counter(), time.process_time()
        result = simulate(config, int(seed))
        t2, c2 = time.perf_counter(), time.process_time()
        text = result.to_json()
        t3 = time.perf_counter()
        return text, {"timing": {"parse": t1 - t0, "simulate": t2 - t1, "simulate_cpu": c2 - c1, "to_json": t3 - t2,
                                 "pid": os.getpid(),
                                 "kind": config.controller.kind, "robot_steps": result.steps * config.swarm.n_robots,
                                 "end": time.time()}}


class TimingExecutor(LocalExecutor):
    """The local executor running :class:`TimedRun` for the plain simulation; ``timings`` holds one dict a run."""

    def __init__(self, workers: int | None = None):
        super().__init__(workers)
        self.timings: list[dict[str, Any]] = []

    def map(self, run, chunks):
        from swarmforage.experiments.runners import run_simulation

        if run is not run_simulation:
            raise ValueError("TimingExecutor times the plain simulation only (t_90, built-in controllers)")
        for outcomes in super().map(TimedRun(), chunks):
            for o in outcomes:
                if o.extras:
                    self.timings.append(dict(o.extras["timing"], start=o.extras["timing"]["end"] - sum(
                        o.extras["timing"][k] for k in ("parse", "simulate", "to_json"))))
            yield [Outcome(o.run_key, o.result_json, o.error, None) for o in outcomes]


@contextmanager
def timed_objective() -> Iterator[list[tuple[float, float]]]:
    """Record ``(start, end)`` (epoch s) of every :meth:`Objective.evaluate` call (a generation, or the validation)."""
    from swarmforage.design import objective

    spans: list[tuple[float, float]] = []
    original = objective.Objective.evaluate

    def evaluate(self, *args, **kwargs):
        start = time.time()
        try:
            return original(self, *args, **kwargs)
        finally:
            spans.append((start, time.time()))

    objective.Objective.evaluate = evaluate  # type: ignore[method-assign]
    try:
        yield spans
    finally:
        objective.Objective.evaluate = original  # type: ignore[method-assign]


def shares(timings: list[dict[str, Any]], spans: list[tuple[float, float]], t0: float, t1: float,
           workers: int) -> dict[str, float]:
    """Worker-seconds of the call ``[t0, t1]`` split by what the workers did then (each a share of ``workers × wall``).

    ``runs``: inside a run (parse + simulate + to_json); ``startup``: from the call's start to each
    worker's first run (the coordinator's imports and the workers' spawn and kernel loading, which
    overlap); ``heads`` / ``tails``: idle at a generation's start after the first one (the
    coordinator writing and reading the ledger, telling the strategy, building configurations) and at
    its end (waiting for the generation's last runs); ``between``: the coordinator's time between
    generations, when no run is in flight; ``other``: the rest (idle gaps inside a generation: task
    hand-over, result pickling).
    """
    wall = t1 - t0
    total = wall * workers
    pids = sorted({t["pid"] for t in timings})
    runs = sum(t["end"] - t["start"] for t in timings)
    first = {p: min(t["start"] for t in timings if t["pid"] == p) for p in pids}
    startup = sum(first[p] - t0 for p in pids) + (workers - len(pids)) * wall
    heads = tails = 0.0
    for g, (s, e) in enumerate(spans):
        inside = [t for t in timings if s <= t["start"] <= e]
        for p in pids:
            mine = [t for t in inside if t["pid"] == p]
            if mine:
                if g > 0:  # the first generation's head is the start-up
                    heads += min(t["start"] for t in mine) - s
                tails += e - max(t["end"] for t in mine)
            elif g > 0:
                heads += e - s
    gaps = sum(spans[g + 1][0] - spans[g][1] for g in range(len(spans) - 1)) + (t1 - spans[-1][1])
    between = gaps * workers
    out = {"runs": runs, "startup": startup, "heads": heads, "tails": tails, "between": between}
    out["other"] = total - sum(out.values())
    return {k: v / total for k, v in out.items()}
