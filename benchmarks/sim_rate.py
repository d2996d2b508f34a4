"""The benchmarks' one timing loop: complete simulations of a configuration for a number of seconds.

Imported by the benchmarks beside it (``bench_controllers``, ``bench_evolve``,
``bench_noise_forms``), which run as scripts, so this folder is on ``sys.path``.
"""

from __future__ import annotations

import time
from typing import NamedTuple


class Rate(NamedTuple):
    """What :func:`sim_rate` measured."""

    runs_per_s: float  # complete runs per wall second
    steps_per_s: float  # robot-steps (steps × n_robots) per wall second
    steps_per_cpu_s: float  # robot-steps per CPU second of this process


def sim_rate(config, seconds: float) -> Rate:
    """Complete runs of ``config`` (seeds 0, 1, …) for at least ``seconds`` of wall time, after one
    short run that compiles (or loads) the engine; the rates of the timed runs."""
    from swarmforage import simulate

    simulate(config.replace(run={"max_time": 1.0}), 0)  # compiled (or loaded) first, not timed
    runs = steps = 0
    t0, c0 = time.perf_counter(), time.process_time()
    while time.perf_counter() - t0 < seconds:
        r = simulate(config, runs)
        steps += r.steps * config.swarm.n_robots
        runs += 1
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return Rate(runs / wall, steps / wall, steps / cpu)
