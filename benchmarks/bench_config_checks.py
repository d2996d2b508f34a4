"""Cost of building a SimConfig, including the cross-section geometry checks (worlds.check_world).

Prints microseconds per ``SimConfig.from_dict`` for: the same configuration again (the checks
are cached per world, robot count and radius), a new layout seed each time (targets generated
and checked), and a new robot count each time (ring formation built and checked). Asserts
nothing. Run: ``.venv/bin/python benchmarks/bench_config_checks.py``.
"""

from __future__ import annotations

import time

from swarmforage import SimConfig


def per_call_us(make, n: int) -> float:
    t0 = time.perf_counter()
    for i in range(n):
        make(i)
    return (time.perf_counter() - t0) / n * 1e6


def main() -> None:
    base = SimConfig().to_dict()
    SimConfig.from_dict(base)
    print(f"same config again        {per_call_us(lambda i: SimConfig.from_dict(base), 2000):8.1f} us")
    print(f"new layout seed          {per_call_us(lambda i: SimConfig.from_dict({'world': {'layout_seed': 10_000 + i}}), 300):8.1f} us")
    print(f"new robot count (1-300)  {per_call_us(lambda i: SimConfig.from_dict({'swarm': {'n_robots': 1 + i}}), 300):8.1f} us")
    t0 = time.perf_counter()
    SimConfig.from_dict({"world": {"name": "One100m"}, "swarm": {"n_robots": 10_000}})
    print(f"10,000 robots, once      {(time.perf_counter() - t0) * 1e3:8.1f} ms")


if __name__ == "__main__":
    main()
