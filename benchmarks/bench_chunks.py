"""The cost of advancing a run in bounded compiled calls (so that Ctrl-C / SIGTERM reach Python).

    .venv/bin/python benchmarks/bench_chunks.py [--pairs 6] [--controller rw] [--max-time 300]

``NumbaBackend.advance`` steps in compiled calls of about ``simulation.CALL_SECONDS`` (0.1 s)
each. This times the same run both ways, in alternating pairs: (a) ``Simulation.advance`` to
the end (the chunked calls), (b) the compiled ``run_until`` called once for the whole run (what
advance did before). It prints each pair, the median ratio a/b, and the number of calls (a) made.
Results are checked equal. Prints figures; asserts nothing. Measure on an idle machine.
"""

from __future__ import annotations

import argparse
import statistics
import time

from swarmforage import SimConfig, Simulation


def chunked(cfg, seed):
    sim = Simulation(cfg, seed)
    run = sim._run
    calls = 0
    sim.advance(1)  # the dispatcher's first call (types the records)
    t0 = time.perf_counter()
    inner = sim.backend._chunked

    def counting(r, limit, call):
        def counted(lim):
            nonlocal calls
            calls += 1
            return call(lim)
        return inner(r, limit, counted)

    sim.backend._chunked = counting  # type: ignore[method-assign]
    sim.advance(sim.max_steps)
    dt = time.perf_counter() - t0
    return dt, calls, run.st.tallies.counters.copy(), sim.result().to_json()


def one_call(cfg, seed):
    sim = Simulation(cfg, seed)
    run = sim._run
    sim.advance(1)
    t0 = time.perf_counter()
    run.entry(run.st, run.pr, run.cs, run.cp, sim.max_steps)
    dt = time.perf_counter() - t0
    return dt, run.st.tallies.counters.copy(), sim.result().to_json()


def empty_call_us(cfg, repeats: int = 20000) -> float:
    """µs of one chunk's bookkeeping with no step in it (the compiled call, the clock, the fault check)."""
    sim = Simulation(cfg, 0)
    sim.advance(1)
    run = sim._run
    k = sim.step_count
    t0 = time.perf_counter()
    for _ in range(repeats):
        sim.backend._chunked(run, k + 1, lambda lim: int(run.entry(run.st, run.pr, run.cs, run.cp, k)))
    return (time.perf_counter() - t0) / repeats * 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=6)
    ap.add_argument("--controller", default="repatt")
    ap.add_argument("--max-time", type=float, default=300.0, help="simulated s (the run stops earlier if 90 %% are picked)")
    args = ap.parse_args()
    cfg = SimConfig().replace(controller={"kind": args.controller}, run={"max_time": args.max_time})
    chunked(cfg, 0)  # compile / load
    ratios = []
    for p in range(args.pairs):
        seed = 100 + p
        if p % 2 == 0:
            a, calls, ca, ja = chunked(cfg, seed)
            b, cb, jb = one_call(cfg, seed)
        else:
            b, cb, jb = one_call(cfg, seed)
            a, calls, ca, ja = chunked(cfg, seed)
        assert ja == jb and (ca == cb).all(), "chunking changed a result"
        ratios.append(a / b)
        print(f"pair {p}: chunked {a:.3f} s in {calls} calls, one call {b:.3f} s, ratio {a / b:.4f}")
    print(f"median ratio chunked/one call: {statistics.median(ratios):.4f} over {len(ratios)} pairs "
          f"({args.controller}, {args.max_time:g} s simulated)")
    us = empty_call_us(cfg)
    print(f"one chunk's overhead (a call with no step): {us:.2f} µs; at ~10 calls a second of running, "
          f"{us * 10 / 1e6:.1e} of the run time")


if __name__ == "__main__":
    main()
