"""Run functions: what a worker executes for one run, ``run(config_json, seed) -> result_json``.

They are module-level, so they pickle by reference: a worker imports this module and calls
them; the kernel is the public :func:`swarmforage.simulate`.
"""

from __future__ import annotations

import json

__all__ = ["run_simulation", "warm_simulation"]


def run_simulation(config_json: str, seed: int) -> str:
    """``simulate(SimConfig.from_dict(config), seed).to_json()`` (SPEC §6 record)."""
    from .. import simulate
    from ..config import SimConfig

    config = SimConfig.from_dict(json.loads(config_json))
    return simulate(config, int(seed)).to_json()


def warm_simulation() -> None:
    """Import the kernel and run a tiny simulation once, so the numba cache is loaded before the first real run."""
    from .. import simulate
    from ..config import SimConfig

    simulate(SimConfig().replace(swarm={"n_robots": 2}, run={"max_time": 1.0}), 0)
