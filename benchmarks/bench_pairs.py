"""Old vs new in the same minutes: complete standard simulations, alternating, in pairs.

    .venv/bin/python benchmarks/bench_pairs.py [--base 342f55a] [--pairs 6] [--seconds 8] [--slice 0.5] [--cpu 0] [--config rw]

Exports the base commit (default: 342f55a, the pre-redesign main) into a temporary folder
(``git archive``: a checkout that registers nothing in the repository) and starts two warm
processes, one on the base's ``src`` (``PYTHONPATH``) and one on this checkout's, both pinned
to one core (``--cpu``; the host's two vCPUs need not be equally fast); each warms up first
(compiles or loads the numba cache, not timed). A pair is ``--seconds`` of complete
simulations of the scenario (default: the standard one, ``swarmforage bench``'s) on each
side, run alternately in slices of ``--slice`` seconds (old, new, new, old, ...), so that both
sides see the same minutes of this shared host, whose speed moves by a third from one stretch
to the next. Per pair: robot-steps per wall second of each side and the ratio new/old (and the
same per CPU second of the process, which leaves out time the host gave to others); the
figure is the median of the per-pair ratios (target >= 0.98). Prints figures; asserts nothing.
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
overrides = json.loads(sys.argv[1])
config = SimConfig.from_dict(overrides) if overrides else SimConfig()
simulate(config.replace(run={"max_time": 1.0}), 0)
simulate(config, 0)
print(json.dumps({"file": swarmforage.__file__}), flush=True)
seed = 1
for line in sys.stdin:  # one slice per line: run complete simulations for this many seconds
    seconds = float(line)
    steps = 0; t0 = time.perf_counter(); c0 = time.thread_time()
    while True:
        r = simulate(config, seed); steps += r.steps * config.swarm.n_robots; seed += 1
        el = time.perf_counter() - t0
        if el >= seconds:
            break
    print(json.dumps({"steps": steps, "wall": el, "cpu": time.thread_time() - c0}), flush=True)
"""

CONFIGS = {"standard": {}, "rw": {"controller": {"kind": "rw"}, "comm": {"noise": 0.0, "queue": 1}},
           "n0q1": {"comm": {"noise": 0.0, "queue": 1}}, "original": {"profile": "original"}}


class Worker:
    """A warm process of one checkout's ``src`` that runs timed slices of complete simulations on request."""

    def __init__(self, src: Path, overrides: dict, cpu: int | None):
        env = {**os.environ, "PYTHONPATH": str(src), "NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
        self.proc = subprocess.Popen([sys.executable, "-c", WORKER, json.dumps(overrides)], env=env, text=True,
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, cwd=str(src.parent))
        if cpu is not None:  # both sides on the same core: the host's vCPUs need not be equally fast
            os.sched_setaffinity(self.proc.pid, {cpu})
        got = json.loads(self.proc.stdout.readline())  # warmed up: compiled or loaded from the cache
        assert Path(got["file"]).resolve().is_relative_to(src), (got["file"], src)

    def slice(self, seconds: float) -> dict:
        self.proc.stdin.write(f"{seconds}\n")
        self.proc.stdin.flush()
        return json.loads(self.proc.stdout.readline())

    def close(self) -> None:
        self.proc.stdin.close()
        self.proc.wait()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--base", default="342f55a")
    ap.add_argument("--pairs", type=int, default=6)
    ap.add_argument("--seconds", type=float, default=8.0)
    ap.add_argument("--config", choices=sorted(CONFIGS), default="standard")
    ap.add_argument("--cpu", type=int, default=0, help="the core both sides run on (-1: let the OS choose)")
    ap.add_argument("--slice", type=float, default=0.5, help="seconds of one side before the other runs")
    args = ap.parse_args()
    overrides = CONFIGS[args.config]
    with tempfile.TemporaryDirectory(prefix="swarmforage-base-") as tmp:
        base = Path(tmp) / "base"
        base.mkdir()
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", args.base, "src"], check=True,
                                 capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", str(base)], input=archive, check=True)
        old_src, new_src = base / "src", ROOT / "src"
        cpu = None if args.cpu < 0 else args.cpu
        workers = {src: Worker(src, overrides, cpu) for src in (old_src, new_src)}  # compile both first (not timed)
        slices = max(1, round(args.seconds / args.slice))
        print(f"scenario {args.config}: {args.pairs} pairs of {args.seconds:g} s, base {args.base}, "
              f"alternating in slices of {args.seconds / slices:.2g} s")
        ratios, cpu_ratios = [], []
        try:
            for k in range(args.pairs):
                tot = {src: {"steps": 0, "wall": 0.0, "cpu": 0.0} for src in workers}
                for j in range(slices):
                    order = (old_src, new_src) if (k + j) % 2 == 0 else (new_src, old_src)
                    for src in order:
                        got = workers[src].slice(args.seconds / slices)
                        for key in tot[src]:
                            tot[src][key] += got[key]
                rate = {src: t["steps"] / t["wall"] for src, t in tot.items()}
                cpu_rate = {src: t["steps"] / t["cpu"] for src, t in tot.items()}
                ratios.append(rate[new_src] / rate[old_src])
                cpu_ratios.append(cpu_rate[new_src] / cpu_rate[old_src])
                print(f"pair {k + 1}: old {rate[old_src] / 1e6:6.2f} M  new {rate[new_src] / 1e6:6.2f} M  "
                      f"robot-steps/s  new/old {ratios[-1]:.3f}  (per CPU second {cpu_ratios[-1]:.3f})", flush=True)
        finally:
            for w in workers.values():
                w.close()
        print(f"median ratio new/old: {statistics.median(ratios):.3f} "
              f"(min {min(ratios):.3f}, max {max(ratios):.3f}); per CPU second {statistics.median(cpu_ratios):.3f}")

if __name__ == "__main__":
    main()
