"""Controller speed: robot-steps/s of each built-in and example controller, and first-use compilation.

    .venv/bin/python benchmarks/bench_controllers.py [--seconds 5]

For each example controller (examples/controllers/) a fresh process with an empty numba
cache times its first simulation (import + compiling the engine around it + a 1 s run);
then, in one process with a warm cache, complete simulations of the standard scenario
(One50m, 36 robots) under each controller run for ``--seconds`` each, interleaved in two
rounds, and the robot-steps per second are printed with the ratio to RepAtt's (target for
the examples: >= 0.5). Prints figures; asserts nothing.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

from sim_rate import sim_rate  # noqa: E402  (benchmarks/, the script's folder, is on sys.path)
EXAMPLES = {"levy": "levy.py:LEVY", "beacon": "beacon.py:BEACON"}

COLD = """
import sys, time
t = time.perf_counter()
from swarmforage import SimConfig, simulate
from swarmforage.controllers import load_controller
c = load_controller(sys.argv[1])
simulate(SimConfig.from_dict({"controller": {"kind": c.name}, "run": {"max_time": 1.0}}), 0)
print(time.perf_counter() - t)
"""


def cold(spec: str) -> float:
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        out = subprocess.run([sys.executable, "-c", COLD, spec], env=env, capture_output=True, text=True, check=True)
        return float(out.stdout.strip().splitlines()[-1])


def rate(kind: str, seconds: float) -> float:
    """Robot-steps per second of complete standard simulations under the controller ``kind``."""
    from swarmforage import SimConfig

    return sim_rate(SimConfig.from_dict({"controller": {"kind": kind}}), seconds).steps_per_s


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=5.0)
    args = ap.parse_args()
    specs = {k: str(ROOT / "examples" / "controllers" / v) for k, v in EXAMPLES.items()}
    for kind, spec in specs.items():
        print(f"{kind}: first use with an empty numba cache {cold(spec):.1f} s (target < 15 s)", flush=True)
    from swarmforage.controllers import load_controller

    for spec in specs.values():
        load_controller(spec)
    kinds = ["repatt", "rw", *specs]
    rates = {k: [] for k in kinds}
    for _ in range(2):
        for k in kinds:
            rates[k].append(rate(k, args.seconds))
    base = max(rates["repatt"])
    for k in kinds:
        best = max(rates[k])
        print(f"{k:8s} {best / 1e6:6.2f} M robot-steps/s (best of 2)  {best / base:5.2f} x RepAtt", flush=True)


if __name__ == "__main__":
    main()
