"""Render time of a 10-minute, 36-robot run as an MP4 at the defaults (20 fps, 30 sim s per video s, 800 px).

The recording: One100m, all 200 targets asked for, 600 s limit, snapshots every 0.5 s (1201),
so the video has ceil(600 · 20 / 30) = 400 frames.

Run::

    .venv/bin/python benchmarks/bench_animate.py [--out run.mp4] [--gif] [--seed 1]

Prints the simulation time, the render time and the rendering rate; asserts nothing about
speed (target: render under 60 s on a 2-core machine).
"""

from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time
from pathlib import Path

from swarmforage import SimConfig, simulate
from swarmforage.viz import animate


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=None, help="keep the video here (default: a temporary file)")
    parser.add_argument("--gif", action="store_true", help="also render a GIF at the same settings")
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args(argv)

    # 36 robots, N100-Q40, A4m100d-R1m10d. The default One50m run reaches 90 % after ~350 s, so the
    # benchmark asks for every target in the 100 m twin: the run then lasts the full 600 s.
    cfg = SimConfig.from_dict({"run": {"max_time": 600, "stop_fraction": 1.0}, "world": {"name": "One100m"}})
    simulate(SimConfig.from_dict({"run": {"max_time": 1}, "swarm": {"n_robots": 2}}), 0)  # compile outside the timing
    t0 = time.perf_counter()
    result = simulate(cfg, args.seed, record_every=0.5)
    sim_s = time.perf_counter() - t0
    rec = result.recording
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs")
    print(f"simulate: {cfg.swarm.n_robots} robots, {rec.duration:.0f} s simulated, {rec.n_frames} snapshots, "
          f"{result.picked} picked, {sim_s:.1f} s wall")

    with tempfile.TemporaryDirectory() as tmp:
        outs = [Path(args.out) if args.out else Path(tmp) / "bench.mp4"]
        if args.gif:
            outs.append(outs[0].with_suffix(".gif"))
        for out in outs:
            info = animate(rec, out, progress=False)  # defaults: fps 20, speed 30, size 800
            size_mb = out.stat().st_size / 1e6
            print(f"render {out.suffix[1:]}: {info.n_frames} frames {info.width}x{info.height} px "
                  f"({info.video_seconds:.0f} s of video) in {info.render_seconds:.1f} s = "
                  f"{info.n_frames / info.render_seconds:.0f} frames/s, {size_mb:.1f} MB")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
