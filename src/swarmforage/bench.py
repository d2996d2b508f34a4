"""Throughput of the standard scenario, as complete simulations (``swarmforage bench``).

Standard scenario: One50m, 36 robots, RepAtt A4m100d-R1m10d, N100-Q40, perfect vision at
40 Hz — the defaults of :class:`~swarmforage.config.SimConfig`. Throughput is counted in
robot-steps (robots × time steps) per wall-clock second, after compilation.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing as mp
import os
import time

from .config import SimConfig

GAIN_SEARCH_RUNS = 540_000  # 900 combos x 10 worlds x 30 reps x 2 comm settings (SPEC §8)


def standard_config() -> SimConfig:
    return SimConfig()


def _first_call() -> float:
    from .simulation import simulate

    t = time.perf_counter()
    simulate(standard_config().replace(run={"max_time": 1.0}), 0)
    return time.perf_counter() - t


def _worker(worker: int, stride: int, seconds: float) -> tuple[int, int, float]:
    """Run complete simulations (seeds worker, worker+stride, ...) for at least ``seconds``."""
    from .simulation import simulate

    _first_call()
    config = standard_config()
    steps = sims = 0
    seed = worker
    t0 = time.perf_counter()
    while True:
        r = simulate(config, seed)
        steps += r.steps * config.swarm.n_robots
        sims += 1
        seed += stride
        elapsed = time.perf_counter() - t0
        if elapsed >= seconds:
            return steps, sims, elapsed


def run_bench(cores: int = 1, seconds: float = 10.0, log=None) -> dict:
    """Measure; returns ``robot_steps_per_s``, ``cores``, ``sims``, ``wall_s``, ``sims_per_hour``, ...."""
    first = _first_call()
    if log:
        log.write(f"compiled / loaded in {first:.2f} s; measuring {seconds:g} s on {cores} core(s)...\n")
    if cores == 1:
        results = [_worker(0, 1, seconds)]
    else:
        from .executors import WORKER_ENV  # one numba and one BLAS thread per worker, as in sweeps

        ctx = mp.get_context("spawn")
        saved = {k: os.environ.get(k) for k in WORKER_ENV}
        os.environ.update(WORKER_ENV)
        try:
            with cf.ProcessPoolExecutor(max_workers=cores, mp_context=ctx) as pool:
                results = list(pool.map(_worker, range(cores), [cores] * cores, [seconds] * cores))
        finally:
            for k, v in saved.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v
    steps = sum(r[0] for r in results)
    sims = sum(r[1] for r in results)
    wall = max(r[2] for r in results)
    sims_per_hour = sims / wall * 3600.0
    return {
        "scenario": "One50m, 36 robots, repatt A4m100d-R1m10d, N100-Q40, perfect vision 40 Hz",
        "cores": cores,
        "sims": sims,
        "wall_s": wall,
        "robot_steps": steps,
        "robot_steps_per_s": steps / wall,
        "sims_per_hour": sims_per_hour,
        "gain_search_hours": GAIN_SEARCH_RUNS / sims_per_hour,
        "first_call_s": first,
    }
