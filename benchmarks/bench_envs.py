"""Environment steps per second with random actions, 36 robots (issue 12 item 3; target ≥ 1e5 robot-steps/s, one core).

    .venv/bin/python benchmarks/bench_envs.py [--steps 20000] [--robots 36]

Times the PettingZoo ``ParallelEnv`` (every robot an agent, actions as a dict per step) and
the Gymnasium single-robot ``Env`` (one learner among scripted RepAtt robots) through their
Python APIs, after a warm-up that compiles the kernel. Actions are drawn uniformly from the
action set by a seeded generator, in one vectorised draw per step (sampling each agent's
``action_space`` costs more than the step itself and measures gymnasium, not the env).
A robot-step is one robot advanced by one 25 ms simulation step; one env step is one
simulation step. The run's time limit is lifted so that no reset falls into the timing
(a reset is reported separately). Prints figures, asserts nothing.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from swarmforage import SimConfig
from swarmforage.envs import SwarmForagingEnv, SwarmForagingParallelEnv


def time_parallel(config: SimConfig, steps: int) -> tuple[float, float]:
    env = SwarmForagingParallelEnv(config)
    rng = np.random.default_rng(0)
    n_actions = env.action_space(env.possible_agents[0]).n
    env.reset(seed=1)
    for _ in range(200):  # warm-up: compile the kernel halves (or load them from numba's cache)
        env.step(dict(zip(env.agents, rng.integers(0, n_actions, len(env.agents)).tolist())))
    t0 = time.perf_counter()
    env.reset(seed=2)
    t_reset = time.perf_counter() - t0
    t0 = time.perf_counter()
    done = 0
    while done < steps and env.agents:
        env.step(dict(zip(env.agents, rng.integers(0, n_actions, len(env.agents)).tolist())))
        done += 1
    return done / (time.perf_counter() - t0), t_reset


def time_single(config: SimConfig, steps: int) -> float:
    env = SwarmForagingEnv(config)
    rng = np.random.default_rng(0)
    env.reset(seed=1)
    for a in rng.integers(0, env.action_space.n, 200):
        env.step(int(a))
    env.reset(seed=2)
    actions = rng.integers(0, env.action_space.n, steps)
    t0 = time.perf_counter()
    done = 0
    for a in actions:
        _, _, term, trunc, _ = env.step(int(a))
        done += 1
        if term or trunc:
            break
    return done / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20_000, help="env steps timed per environment")
    ap.add_argument("--robots", type=int, default=36)
    args = ap.parse_args()
    config = SimConfig.from_dict({"swarm": {"n_robots": args.robots}, "run": {"max_time": 1e6}})
    cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    print(f"{args.robots} robots, {args.steps} env steps, random actions, one process ({cpus} CPUs visible)")
    rate, t_reset = time_parallel(config, args.steps)
    print(f"ParallelEnv (PettingZoo): {rate:8.0f} env steps/s = {rate * args.robots:9.3g} robot-steps/s"
          f"  (reset {t_reset * 1e3:.1f} ms)")
    rate = time_single(config, args.steps)
    print(f"Env (Gymnasium, 1 learner): {rate:6.0f} env steps/s = {rate * args.robots:9.3g} robot-steps/s")


if __name__ == "__main__":
    main()
