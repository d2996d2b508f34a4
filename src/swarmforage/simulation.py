"""The public entry point: ``simulate(config, seed) -> RunResult``.

Thin by design: validates and converts, runs the compiled kernel
(:func:`swarmforage.engine.kernel.run_until`) in chunks — one call to the end when
nothing is watched, or one call per recording interval / progress tick — and wraps the
arrays in a :class:`~swarmforage.result.RunResult`. Chunking never changes the result.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .config import ConfigError, SimConfig
from .engine.kernel import run_until
from .engine.state import NEST_RADIUS, build_params, initial_state
from .result import RunResult
from .version import code_version

__all__ = ["simulate", "Progress"]


@dataclass(frozen=True)
class Progress:
    """What a progress callback is told: targets picked so far, simulated and wall seconds."""

    picked: int
    stop_count: int
    sim_time: float  # s
    max_time: float  # s
    wall_time: float  # s
    robot_steps: int


def _check_seed(seed) -> int:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= int(seed) < 2**64:
        raise ConfigError("seed", seed, "must be an integer in [0, 2^64)")
    return int(seed)


def simulate(config: SimConfig, seed: int, *, record_every: float | None = None,
             progress: Callable[[Progress], None] | None = None, progress_every: float = 50.0,
             routes: np.ndarray | None = None) -> RunResult:
    """Run one simulation to its stopping rule (SPEC §6).

    Parameters
    ----------
    config : the validated configuration.
    seed : the run's only source of randomness.
    record_every : if given, snapshot the swarm every this many simulated seconds into
        ``result.recording`` (:class:`~swarmforage.recording.Recording`).
    progress : called with a :class:`Progress` every ``progress_every`` simulated seconds.
    routes : for the ``alns`` controller, a ``(n, L)`` waypoint array (see
        :mod:`swarmforage.planning`); planned (and cached) from the config when omitted.
    """
    if not isinstance(config, SimConfig):
        raise ConfigError("config", type(config).__name__, "must be a SimConfig")
    seed = _check_seed(seed)
    if config.controller.kind == "alns" and routes is None:
        from .planning import routes_for

        routes = routes_for(config)
    elif routes is not None:  # out-of-range indices would make the kernel read outside its arrays
        from .planning.problem import check_routes_for

        routes = check_routes_for(config, routes)
    pr = build_params(config, seed, routes)
    st = initial_state(config, pr)
    frames: list[tuple] = []
    chunk = pr.max_steps
    if record_every is not None:
        if not (isinstance(record_every, (int, float)) and record_every > 0 and math.isfinite(record_every)):
            raise ConfigError("record_every", record_every, "must be a positive number of seconds")
        chunk = max(1, int(round(record_every / pr.dt)))
    if progress is not None:
        chunk = min(chunk, max(1, int(round(progress_every / pr.dt))))
    t0 = time.perf_counter()
    if record_every is not None:
        frames.append(_snapshot(st))
    while True:
        k = run_until(st, pr, min(pr.max_steps, int(st.counters[0]) + chunk))
        done = k >= pr.max_steps or st.counters[1] >= pr.stop_count
        if record_every is not None:
            frames.append(_snapshot(st))
        if progress is not None:
            progress(Progress(int(st.counters[1]), pr.stop_count, k * pr.dt, pr.max_steps * pr.dt,
                              time.perf_counter() - t0, k * pr.n))
        if done:
            break
    return _result(config, seed, pr, st, frames)


def _snapshot(st) -> tuple:
    return (int(st.counters[0]), st.xy.T.copy(), st.heading.copy(), st.mode.astype(np.int8),
            st.carried.astype(np.int16), st.bcast.astype(np.int8), st.picked.astype(bool))


def _result(config: SimConfig, seed: int, pr, st, frames) -> RunResult:
    T = pr.T
    n90 = int(math.ceil(0.9 * T - 1e-9))
    times = np.sort(st.pick_time[np.isfinite(st.pick_time)])
    t_90 = float(times[n90 - 1]) if len(times) >= n90 else None
    picked = int(st.counters[1])
    recording = None
    if frames:
        from .recording import Recording

        recording = Recording(
            times=np.array([f[0] for f in frames]) * pr.dt,
            pos=np.stack([f[1] for f in frames]), heading=np.stack([f[2] for f in frames]),
            state=np.stack([f[3] for f in frames]), carried=np.stack([f[4] for f in frames]),
            broadcast=np.stack([f[5] for f in frames]), picked=np.stack([f[6] for f in frames]),
            targets=pr.targets.copy(), arena_side=2.0 * pr.half, nest_radius=NEST_RADIUS,
            robot_radius=pr.radius, config=config, seed=seed,
        )
    return RunResult(
        t_90=t_90, t_end=int(st.counters[0]) * pr.dt, censored=picked < pr.stop_count, picked=picked,
        delivered=int(st.counters[2]), pick_times=st.pick_time.copy(), picked_by=st.picked_by.copy(),
        robot_distance=st.dist.copy(), robot_picks=st.picks.copy(), time_in_state=st.tis * pr.dt,
        broadcast_time=st.bct * pr.dt, steps=int(st.counters[0]), seed=seed, config=config,
        version=code_version(), recording=recording,
    )
