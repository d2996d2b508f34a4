"""Environment throughput with random actions: single, parallel and batched envs (issue 24; target ≥ 1e6 robot-steps/s batched).

    PYTHONPATH=src .venv/bin/python benchmarks/bench_envs.py [--seconds 5] [--worlds 64] [--render]

For each environment, after a warm-up (which compiles the kernel or loads it from numba's
cache), steps it with uniformly random actions for about ``--seconds`` of wall time through
its public API (one vectorised draw per step: sampling each agent's ``action_space`` costs
more than the step and measures Gymnasium, not the env) and prints env steps per second
and robot-steps per second. A robot-step is one robot advanced by one 25 ms simulation
step, counted from the simulation steps the env really made (a decision-level step makes
several). Rows:

- ``Env`` — Gymnasium single-learner env (1 learner among scripted RepAtt), 25 ms steps;
- ``ParallelEnv`` — PettingZoo parallel env, every robot an agent (dicts per step), 25 ms steps;
- ``VectorEnv`` — ``SwarmForagingVectorEnv``, B single-learner worlds, 25 ms steps and the
  ``picks`` task's decision-level steps;
- ``BatchedParallelEnv`` — B worlds, every robot an agent, as arrays, 25 ms steps.

The study's 36-robot default configuration with the time limit lifted (no reset falls into
the timing) for the 25 ms rows; the ``picks`` task (Uniform50m, resets every 120 s
included) for the decision-level row. ``--render``: ms per 480-px ``rgb_array`` frame.
Prints figures, asserts nothing. Besides the wall-clock rates it prints them per CPU-second
of the process (``time.process_time``), which on a loaded host estimates what one idle core
gives; the figures to quote come from an idle machine (one process, one core).
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from swarmforage import SimConfig
from swarmforage.envs import (SwarmForagingBatchedParallelEnv, SwarmForagingEnv, SwarmForagingParallelEnv,
                              SwarmForagingVectorEnv)


CPU_S = [0.0, 0.0]  # CPU and wall seconds of the last timed loop (its own process): one core on a loaded host


def _timed(step, seconds: float) -> tuple[int, float]:
    n, t0, c0 = 0, time.perf_counter(), time.process_time()
    while True:
        step()
        n += 1
        if n % 4 == 0 and time.perf_counter() - t0 >= seconds:
            CPU_S[:] = [time.process_time() - c0, time.perf_counter() - t0]
            return n, CPU_S[1]


def bench_single(config: SimConfig, seconds: float) -> tuple[float, float]:
    env = SwarmForagingEnv(config)
    rng = np.random.default_rng(0)
    env.reset(seed=1)
    actions = rng.integers(0, env.action_space.n, 1 << 20)
    k = [0]

    done_steps = [0]  # simulation steps of the episodes ended so far (an episode ends: reset, go on)

    def step():
        _, _, terminated, truncated, _ = env.step(int(actions[k[0] & 0xFFFFF]))
        k[0] += 1
        if terminated or truncated:
            done_steps[0] += env.sim.step_count
            env.reset(seed=1 + k[0])

    for _ in range(200):
        step()
    s0 = done_steps[0] + env.sim.step_count
    n, dt = _timed(step, seconds)
    return n / dt, (done_steps[0] + env.sim.step_count - s0) * config.swarm.n_robots / dt


def bench_parallel(config: SimConfig, seconds: float) -> tuple[float, float]:
    env = SwarmForagingParallelEnv(config)
    rng = np.random.default_rng(0)
    n_actions = env.action_space(env.possible_agents[0]).n
    env.reset(seed=1)

    done_steps = [0]  # simulation steps of the episodes ended so far (an episode ends: reset, go on)

    def step():
        env.step(dict(zip(env.agents, rng.integers(0, n_actions, len(env.agents)).tolist())))
        if not env.agents:
            done_steps[0] += env.sim.step_count
            env.reset(seed=1 + done_steps[0])

    for _ in range(200):
        step()
    s0 = done_steps[0] + env.sim.step_count
    n, dt = _timed(step, seconds)
    return n / dt, (done_steps[0] + env.sim.step_count - s0) * config.swarm.n_robots / dt


def bench_batched(env, seconds: float, shape, n_robots: int) -> tuple[float, float]:
    rng = np.random.default_rng(0)
    n_actions = env.single_action_space.n
    env.reset(seed=1)
    made = [0]

    def step():
        env.step(rng.integers(0, n_actions, shape))
        made[0] += int(env.last_steps.sum())

    for _ in range(50):
        step()
    made[0] = 0
    n, dt = _timed(step, seconds)
    return n / dt, made[0] * n_robots / dt


def bench_render(config: SimConfig, frames: int = 50) -> tuple[float, float]:
    env = SwarmForagingEnv(config, render_mode="rgb_array")
    env.reset(seed=1)
    t0 = time.perf_counter()
    env.render()
    first = time.perf_counter() - t0
    t0 = time.perf_counter()
    for _ in range(frames):
        env.step(0)
        env.render()
    return first, (time.perf_counter() - t0) / frames


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=5.0, help="wall time per row")
    ap.add_argument("--worlds", type=int, default=64, help="B of the batched envs")
    ap.add_argument("--robots", type=int, default=36)
    ap.add_argument("--render", action="store_true", help="also time rgb_array frames")
    args = ap.parse_args()
    config = SimConfig.from_dict({"swarm": {"n_robots": args.robots}, "run": {"max_time": 1e6}})
    B, n = args.worlds, args.robots
    cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    print(f"{n} robots, random actions, one process ({cpus} CPUs visible, load {os.getloadavg()[0]:.1f}), "
          f"~{args.seconds:g} s per row")
    rows = [
        ("Env (Gymnasium, 1 learner), 25 ms", lambda: bench_single(config, args.seconds)),
        ("ParallelEnv (PettingZoo), 25 ms", lambda: bench_parallel(config, args.seconds)),
        (f"VectorEnv B={B}, 25 ms", lambda: bench_batched(SwarmForagingVectorEnv(B, config), args.seconds, (B,), n)),
        (f"VectorEnv B={B}, task picks (decision)",
         lambda: bench_batched(SwarmForagingVectorEnv(B, task="picks"), args.seconds, (B,), 36)),
        (f"BatchedParallelEnv B={B}, 25 ms",
         lambda: bench_batched(SwarmForagingBatchedParallelEnv(B, config), args.seconds, (B, n), n)),
    ]
    print(f"{'':42s} {'env steps/s':>12s} {'robot-steps/s':>14s}   per CPU-second: {'env steps':>10s} {'robot-steps':>12s}")
    for name, run in rows:
        steps, robot_steps = run()
        cpu, wall = max(CPU_S[0], 1e-9), CPU_S[1]
        scale = wall / cpu if cpu < wall else 1.0  # per CPU-second of the timed loop
        print(f"{name:42s} {steps:12.0f} {robot_steps:14.3g}   {'':16s} {steps * scale:10.0f} {robot_steps * scale:12.3g}")
    if args.render:
        first, later = bench_render(config)
        print(f"rgb_array 480 px: first frame {first * 1e3:.0f} ms, then {later * 1e3:.1f} ms per frame (step included)")


if __name__ == "__main__":
    main()
