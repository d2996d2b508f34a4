"""The public entry points: the step API :class:`Simulation` and ``simulate(config, seed) -> RunResult``.

``Simulation(config, seed)`` prepares one run (its controller's preparation step, e.g. the
route plan of ``alns``, then the engine's records) on a backend and lets the caller advance
it step by step, look at the swarm through read-only views and override the decision of
chosen robots for the next step. :func:`simulate` is a loop over it — one call to the end
when nothing is watched, or one per recording interval / progress tick — and gives the same
result bit for bit whatever the chunks (tests/test_simulation_steps.py).

Backends (:class:`NumbaBackend` is the first) own the arrays and the compiled kernel and
answer ``prepare`` / ``advance`` / ``result``; a batched or GPU backend plugs in here without
touching the sweep machinery or the store, which see only :class:`~swarmforage.result.RunResult`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .config import ConfigError, SimConfig
from .modes import DRIVE, GOAL_NEST, HOLD, NO_OVERRIDE
from .result import RunResult
from .version import code_version

__all__ = ["simulate", "Simulation", "Progress", "NumbaBackend"]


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


class NumbaRun:
    """One prepared run of the numba backend: the engine's records, the controller's, the compiled kernel."""

    def __init__(self, config: SimConfig, seed: int, controller, prepared):
        from .engine.kernel import compile_engine
        from .engine.state import build_params, initial_state
        from .models.noise import noise_form
        from .models.vision import detector_model

        self.config = config
        self.seed = seed
        self.controller = controller
        self.pr = build_params(config, seed)
        self.st = initial_state(config, self.pr)
        self.cp = controller.params(config, prepared)
        self.cs = controller.state(config, self.cp, self.pr.world.n, self.pr.world.T)
        self.engine = compile_engine(controller, noise_form(config.comm.noise_form),
                                     detector_model(config.vision.detector))

    @property
    def step_count(self) -> int:
        return int(self.st.tallies.counters[0])  # engine.state.STEP

    @property
    def picked_count(self) -> int:
        return int(self.st.tallies.counters[1])  # engine.state.PICKED


class NumbaBackend:
    """The compiled CPU engine (:mod:`swarmforage.engine`): ``prepare`` → ``advance``\\* → ``result``."""

    name = "numba"

    def prepare(self, config: SimConfig, seed: int, controller, prepared) -> NumbaRun:
        return NumbaRun(config, seed, controller, prepared)

    def advance(self, run: NumbaRun, step_limit: int) -> int:
        """Step ``run`` until ``step_limit`` steps are done or it stops; returns the step count."""
        return int(run.engine.run_until(run.st, run.pr, run.cs, run.cp, step_limit))

    def result(self, run: NumbaRun, recording=None) -> RunResult:
        from .engine.state import DELIVERED, PICKED, STEP

        st, pw = run.st, run.pr.world
        tg, ta = st.targets, st.tallies
        stop_count = pw.stop_count
        times = np.sort(tg.pick_time[np.isfinite(tg.pick_time)])
        # the time metric follows run.stop_fraction: the time of the stopping pick
        t_stop = float(times[stop_count - 1]) if len(times) >= stop_count else None
        picked = int(ta.counters[PICKED])
        return RunResult(
            t_90=t_stop, t_end=int(ta.counters[STEP]) * pw.dt, censored=picked < stop_count, picked=picked,
            delivered=int(ta.counters[DELIVERED]), pick_times=tg.pick_time.copy(), picked_by=tg.picked_by.copy(),
            robot_distance=ta.dist.copy(), robot_picks=ta.picks.copy(), time_in_state=ta.tis * pw.dt,
            broadcast_time=ta.bct * pw.dt, steps=int(ta.counters[STEP]), seed=run.seed, config=run.config,
            version=code_version(), recording=recording,
        )


def _readonly(a: np.ndarray) -> np.ndarray:
    v = a.view()
    v.flags.writeable = False
    return v


class Simulation:
    """One simulation advanced step by step (the step API).

    ``Simulation(config, seed)`` prepares the run: the controller's own preparation step
    first (for ``alns`` that plans the routes with ALNS, or reads them from the plan cache,
    unless ``routes`` are given), then the backend's arrays. Nothing runs until
    :meth:`advance`.

    >>> sim = Simulation(SimConfig(), seed=7)
    >>> while not sim.done:
    ...     sim.advance(400)          # 10 s of simulated time
    >>> sim.result().t_90
    431.525
    """

    def __init__(self, config: SimConfig, seed: int, *, routes: np.ndarray | None = None, backend=None,
                 prepare_progress=None):
        if not isinstance(config, SimConfig):
            raise ConfigError("config", type(config).__name__, "must be a SimConfig")
        from .controllers import get_controller

        self.config = config
        self.seed = _check_seed(seed)
        self.controller = get_controller(config.controller.kind)
        prepared = None
        if self.controller.prepare is not None:
            options = {"routes": routes} if routes is not None else {}
            if prepare_progress is not None:
                options["progress"] = prepare_progress
            prepared = self.controller.prepare(config, **options)
        self.backend = backend or NumbaBackend()
        self._run = self.backend.prepare(config, self.seed, self.controller, prepared)

    # -- running ----------------------------------------------------------------
    @property
    def max_steps(self) -> int:
        return self._run.pr.world.max_steps

    @property
    def stop_count(self) -> int:
        return self._run.pr.world.stop_count

    @property
    def step_count(self) -> int:
        """Steps done so far."""
        return self._run.step_count

    @property
    def done(self) -> bool:
        """Whether the stopping rule holds: ``stop_count`` targets picked, or the time limit reached."""
        return self.step_count >= self.max_steps or self.picked_count >= self.stop_count

    def advance(self, steps: int = 1) -> int:
        """Advance by up to ``steps`` steps (fewer if the run stops); returns the steps made."""
        if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 0:
            raise ConfigError("steps", steps, "must be an integer >= 0")
        k0 = self.step_count
        return self.backend.advance(self._run, min(self.max_steps, k0 + int(steps))) - k0

    def override(self, robots, decision: int = DRIVE, heading: float | None = None) -> None:
        """Replace the decision of ``robots`` in the next step (the hook of an RL environment).

        ``decision``: a target index (head for it), ``modes.GOAL_NEST``, ``modes.DRIVE``
        (straight ahead) or ``modes.HOLD`` (stand still this step); ``heading`` (rad), if
        given, is set first. It applies to each listed robot that decides in the next step —
        robots in committed motion (pick stop, pause, turn, escape run) or parked do not —
        and only to that step; the controller is not called for those robots.
        """
        ov = self._run.st.swarm.override
        oh = self._run.st.swarm.override_heading
        n = self._run.pr.world.n
        if not isinstance(decision, (int, np.integer)) or not (
                decision in (GOAL_NEST, DRIVE, HOLD) or 0 <= decision < self._run.pr.world.T):
            raise ConfigError("decision", decision, f"must be a target index 0..{self._run.pr.world.T - 1}, "
                              "GOAL_NEST, DRIVE or HOLD")
        if heading is not None and not (isinstance(heading, (int, float)) and math.isfinite(heading)):
            raise ConfigError("heading", heading, "must be a finite angle in rad")
        idx = np.atleast_1d(np.asarray(robots, dtype=np.int64))
        if idx.size and (idx.min() < 0 or idx.max() >= n):
            raise ConfigError("robots", robots, f"must be robot indices 0..{n - 1}")
        k = self.step_count
        if ov[n] != k:  # overrides of an earlier step are void
            ov[:n] = NO_OVERRIDE
            oh[:] = np.nan
        ov[idx] = int(decision)
        oh[idx] = np.nan if heading is None else float(heading)
        ov[n] = k

    def result(self, recording=None) -> RunResult:
        """The :class:`~swarmforage.result.RunResult` of the run so far (final once :attr:`done`)."""
        return self.backend.result(self._run, recording)

    # -- read-only views of the swarm -------------------------------------------
    @property
    def time(self) -> float:
        """Simulated seconds so far."""
        return self.step_count * self._run.pr.world.dt

    @property
    def positions(self) -> np.ndarray:
        """(n, 2) m."""
        return _readonly(self._run.st.swarm.xy.T)

    @property
    def headings(self) -> np.ndarray:
        """(n,) rad in [−π, π)."""
        return _readonly(self._run.st.swarm.heading)

    @property
    def modes(self) -> np.ndarray:
        """(n,) codes of :data:`swarmforage.modes.STATE_NAMES`."""
        return _readonly(self._run.st.swarm.mode)

    @property
    def carried(self) -> np.ndarray:
        """(n,) targets each robot carries."""
        return _readonly(self._run.st.swarm.carried)

    @property
    def broadcasts(self) -> np.ndarray:
        """(n,) signal of the last step: 0 silent, 1 repulsion, 2 attraction."""
        return _readonly(self._run.st.senses.bcast)

    @property
    def intensities(self) -> np.ndarray:
        """(n, 2) filtered intensities (repulsion, attraction) at the last closed filter block."""
        return _readonly(self._run.st.senses.curr.T)

    @property
    def intensity_changes(self) -> np.ndarray:
        """(n, 2) ΔI of the last closed block (what RepAtt's gains follow)."""
        return _readonly(self._run.st.senses.dI.T)

    @property
    def seen(self) -> list[np.ndarray]:
        """Per robot, the indices of the targets it sees now."""
        se = self._run.st.senses
        return [_readonly(se.seen_list[i, :se.seen_cnt[i]]) for i in range(se.seen_cnt.shape[0])]

    @property
    def picked(self) -> np.ndarray:
        """(T,) bool, targets picked so far."""
        return _readonly(self._run.st.targets.picked.astype(bool))

    @property
    def picked_count(self) -> int:
        return self._run.picked_count

    @property
    def targets(self) -> np.ndarray:
        """(T, 2) m."""
        return _readonly(self._run.pr.world.targets)

    def snapshot(self) -> tuple:
        """(step, positions, headings, modes, carried, broadcasts, picked) copies, as a recording frame."""
        sw = self._run.st.swarm
        return (self.step_count, sw.xy.T.copy(), sw.heading.copy(), sw.mode.astype(np.int8),
                sw.carried.astype(np.int16), self._run.st.senses.bcast.astype(np.int8),
                self._run.st.targets.picked.astype(bool))


def simulate(config: SimConfig, seed: int, *, record_every: float | None = None,
             progress: Callable[[Progress], None] | None = None, progress_every: float = 50.0,
             routes: np.ndarray | None = None, backend=None) -> RunResult:
    """Run one simulation to its stopping rule (SPEC §6): a loop over :class:`Simulation`.

    Parameters
    ----------
    config : the validated configuration.
    seed : the run's only source of randomness.
    record_every : if given, snapshot the swarm every this many simulated seconds into
        ``result.recording`` (:class:`~swarmforage.recording.Recording`).
    progress : called with a :class:`Progress` every ``progress_every`` simulated seconds.
    routes : for the ``alns`` controller, a ``(n, L)`` waypoint array (see
        :mod:`swarmforage.planning`). When omitted, the controller's preparation step plans
        them (ALNS, cached on disk) before the run starts.
    backend : the backend (default :class:`NumbaBackend`).
    """
    if not isinstance(config, SimConfig):
        raise ConfigError("config", type(config).__name__, "must be a SimConfig")
    seed = _check_seed(seed)
    if record_every is not None:
        if not (isinstance(record_every, (int, float)) and record_every > 0 and math.isfinite(record_every)):
            raise ConfigError("record_every", record_every, "must be a positive number of seconds")
    sim = Simulation(config, seed, routes=routes, backend=backend)
    dt = config.run.dt
    chunk = sim.max_steps
    if record_every is not None:
        chunk = max(1, int(round(record_every / dt)))
    if progress is not None:
        chunk = min(chunk, max(1, int(round(progress_every / dt))))
    frames: list[tuple] = []
    t0 = time.perf_counter()
    if record_every is not None:
        frames.append(sim.snapshot())
    n = config.swarm.n_robots
    while True:
        sim.advance(chunk)
        done = sim.done
        if record_every is not None:
            frames.append(sim.snapshot())
        if progress is not None:
            k = sim.step_count
            progress(Progress(sim.picked_count, sim.stop_count, k * dt, sim.max_steps * dt,
                              time.perf_counter() - t0, k * n))
        if done:
            break
    recording = _recording(sim, frames) if frames else None
    return sim.result(recording)


def _recording(sim: Simulation, frames: list[tuple]):
    from .recording import Recording

    w = sim.config.world
    return Recording(
        times=np.array([f[0] for f in frames]) * sim.config.run.dt,
        pos=np.stack([f[1] for f in frames]), heading=np.stack([f[2] for f in frames]),
        state=np.stack([f[3] for f in frames]), carried=np.stack([f[4] for f in frames]),
        broadcast=np.stack([f[5] for f in frames]), picked=np.stack([f[6] for f in frames]),
        targets=np.array(sim.targets), arena_side=w.arena_side, nest_radius=w.nest_radius,
        robot_radius=sim.config.swarm.radius, config=sim.config, seed=sim.seed,
    )
