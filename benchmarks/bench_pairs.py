"""Old vs new in the same minutes: complete standard simulations, alternating, in pairs.

    .venv/bin/python benchmarks/bench_pairs.py [--base 342f55a] [--pairs 6] [--seconds 8] [--config rw]

Exports the base commit (default: 342f55a, the pre-redesign main) into a temporary folder
(``git archive``: a checkout that registers nothing in the repository) and runs, alternately in fresh processes, the base (``PYTHONPATH`` = that
worktree's ``src``) and this checkout: each process warms up (compiles or loads the numba
cache), then runs complete simulations of the scenario (default: the standard one,
``swarmforage bench``'s) for ``--seconds`` and reports robot-steps per second. The host is
shared and noisy, so the two of a pair run back to back and the order inside a pair
alternates; the median of the per-pair ratios new/old is the figure (target >= 0.95).
Prints figures; asserts nothing.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

WORKER = """
import json, sys, time
from swarmforage import SimConfig, simulate
import swarmforage
overrides = json.loads(sys.argv[1]); seconds = float(sys.argv[2])
config = SimConfig.from_dict(overrides) if overrides else SimConfig()
simulate(config.replace(run={"max_time": 1.0}), 0)
steps = 0; seed = 0; t0 = time.perf_counter()
while True:
    r = simulate(config, seed); steps += r.steps * config.swarm.n_robots; seed += 1
    el = time.perf_counter() - t0
    if el >= seconds:
        break
print(json.dumps({"rate": steps / el, "sims": seed, "file": swarmforage.__file__}))
"""

CONFIGS = {"standard": {}, "rw": {"controller": {"kind": "rw"}, "comm": {"noise": 0.0, "queue": 1}},
           "n0q1": {"comm": {"noise": 0.0, "queue": 1}}, "original": {"profile": "original"}}


def measure(src: Path, overrides: dict, seconds: float) -> dict:
    env = {**os.environ, "PYTHONPATH": str(src), "NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    out = subprocess.run([sys.executable, "-c", WORKER, json.dumps(overrides), str(seconds)], env=env,
                         capture_output=True, text=True, check=True, cwd=str(src.parent))
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--base", default="342f55a")
    ap.add_argument("--pairs", type=int, default=6)
    ap.add_argument("--seconds", type=float, default=8.0)
    ap.add_argument("--config", choices=sorted(CONFIGS), default="standard")
    args = ap.parse_args()
    overrides = CONFIGS[args.config]
    with tempfile.TemporaryDirectory(prefix="swarmforage-base-") as tmp:
        base = Path(tmp) / "base"
        base.mkdir()
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", args.base, "src"], check=True,
                                 capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", str(base)], input=archive, check=True)
        if True:
            old_src, new_src = base / "src", ROOT / "src"
            for src in (old_src, new_src):  # compile both first (not timed)
                got = measure(src, overrides, 0.5)
                assert Path(got["file"]).resolve().is_relative_to(src), (got["file"], src)
            ratios = []
            print(f"scenario {args.config}: {args.pairs} pairs of {args.seconds:g} s, base {args.base}")
            for k in range(args.pairs):
                order = (old_src, new_src) if k % 2 == 0 else (new_src, old_src)
                rates = {}
                for src in order:
                    rates[src] = measure(src, overrides, args.seconds)["rate"]
                ratio = rates[new_src] / rates[old_src]
                ratios.append(ratio)
                print(f"pair {k + 1}: old {rates[old_src] / 1e6:6.2f} M  new {rates[new_src] / 1e6:6.2f} M  "
                      f"robot-steps/s  new/old {ratio:.3f}", flush=True)
            print(f"median ratio new/old: {statistics.median(ratios):.3f} "
                  f"(min {min(ratios):.3f}, max {max(ratios):.3f})")


if __name__ == "__main__":
    main()
