"""Kernel speed: cold and warm compilation, throughput on 1 and 2 cores, and where the time goes.

    .venv/bin/python benchmarks/bench_kernel.py [--seconds 10]

Prints figures; asserts nothing. Throughput is `swarmforage bench` (complete simulations of
the standard scenario); the breakdown switches one part off at a time (vision at 1 Hz
instead of 40 Hz; Random Walk, which computes no sound), so the differences estimate the
cost per step of vision and of sound.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

COLD = """
import time
t = time.process_time(); w = time.perf_counter()
from swarmforage import SimConfig, simulate
simulate(SimConfig().replace(run={"max_time": 1.0}), 0)
print(time.perf_counter() - w, time.process_time() - t)
"""


def first_call(cache_dir: str) -> tuple[float, float]:
    env = {**os.environ, "NUMBA_CACHE_DIR": cache_dir}
    out = subprocess.run([sys.executable, "-c", COLD], env=env, capture_output=True, text=True, check=True)
    wall, cpu = map(float, out.stdout.split())
    return wall, cpu


SCALAR = """
import time
from numba import njit
@njit(cache=False)
def chain(n):
    s = 0.0
    x = 1.0
    for i in range(n):
        x = x * 1.0000001 + 1e-9
        s += x
    return s
chain(10)
t = time.perf_counter(); chain(10**9); print(time.perf_counter() - t)
"""


def machine_scaling() -> tuple[float, float]:
    """Seconds of a scalar numba loop alone, and each of two copies run at once."""
    run = lambda: subprocess.Popen([sys.executable, "-c", SCALAR], stdout=subprocess.PIPE, text=True)  # noqa: E731
    alone = float(run().communicate()[0])
    a, b = run(), run()
    together = max(float(a.communicate()[0]), float(b.communicate()[0]))
    return alone, together


def breakdown() -> list[tuple[str, float]]:
    from swarmforage import SimConfig, simulate

    base = SimConfig()
    rows = []
    for name, cfg in [("standard (40 Hz vision, sound)", base),
                      ("vision at 1 Hz", base.replace(vision={"rate_hz": 1.0})),
                      ("random walk (no sound)", base.replace(controller={"kind": "rw"})),
                      ("random walk, vision at 1 Hz", base.replace(controller={"kind": "rw"}, vision={"rate_hz": 1.0}))]:
        simulate(cfg.replace(run={"max_time": 1.0}), 0)
        best = float("inf")
        for _ in range(3):
            t = time.process_time()
            steps = sum(simulate(cfg, s).steps for s in range(3))
            best = min(best, time.process_time() - t)
        rows.append((name, best / steps * 1e6))
    return rows


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=10.0)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as cache:
        cold = first_call(cache)
        warm = first_call(cache)
    print(f"first call, empty cache : {cold[0]:6.2f} s wall, {cold[1]:6.2f} s CPU (compilation)")
    print(f"first call, warm cache  : {warm[0]:6.2f} s wall, {warm[1]:6.2f} s CPU")
    for cores in (1, 2):
        out = subprocess.run([sys.executable, "-m", "swarmforage.cli", "bench", "--cores", str(cores), "--seconds",
                              str(args.seconds), "--json"], capture_output=True, text=True, check=True)
        b = json.loads(out.stdout)
        print(f"bench --cores {cores}        : {b['robot_steps_per_s'] / 1e6:6.2f} M robot-steps/s, "
              f"{b['sims_per_hour']:8.0f} sims/h, gain search {b['gain_search_hours']:6.1f} h")
    alone, together = machine_scaling()
    print(f"machine: scalar loop {alone:.2f} s alone, {together:.2f} s each with two at once "
          f"-> 2 processes give {2 * alone / together:.2f}x")
    print("time per step (CPU, best of 3 x 3 runs, 36 robots):")
    for name, us in breakdown():
        print(f"  {name:34s} {us:6.1f} us")


if __name__ == "__main__":
    main()
