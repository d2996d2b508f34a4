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
from .core.errors import PluginError, plugin_raised
from .modes import DRIVE, GOAL_NEST, HOLD, NO_OVERRIDE
from .backend import Backend, RunViews
from .result import RunResult
from .recording import readonly
from .version import code_version

__all__ = ["simulate", "Simulation", "Progress", "NumbaBackend", "PluginError", "Backend"]

#: s; a compiled call of :meth:`NumbaBackend.advance` lasts about this long at most (between
#: a half and twice it), so that Ctrl-C and SIGTERM, which Python handles between calls, end a
#: run within a second. Results do not depend on it: a run is the same in any chunks.
CALL_SECONDS = 0.1
#: rad; the largest |heading| :meth:`Simulation.override` takes (the engine's exact wrap, engine.motion.WRAP_EXACT).
MAX_OVERRIDE_HEADING = 1000.0 * 2.0 * math.pi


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


def engine_for(config: SimConfig, controller):
    """The compiled engine of ``config``: its controller, noise form and detector model (cached per triple)."""
    from .engine.kernel import compile_engine
    from .models.noise import noise_form
    from .models.vision import detector_model

    return compile_engine(controller.for_config(config), noise_form(config.comm.noise_form),
                          detector_model(config.vision.detector))


def _takes_progress(prepare) -> bool:
    """Whether a controller's ``prepare`` accepts a ``progress=`` callback (``prepare_progress`` is passed only then)."""
    import inspect

    try:
        params = inspect.signature(prepare).parameters.values()
    except (TypeError, ValueError):
        return False
    return any(p.name == "progress" or p.kind is p.VAR_KEYWORD for p in params)


def _call_plugin(controller, call: str, fn, *args, **kwargs):
    """``fn(*args, **kwargs)``, a controller's Python function: what it raises becomes a one-line
    :class:`PluginError` (a :class:`ConfigError` it raises on purpose passes unchanged)."""
    try:
        return fn(*args, **kwargs)
    except ConfigError:
        raise
    except Exception as exc:  # noqa: BLE001 - any failure of a plug-in's code
        raise plugin_raised(controller.name, call, exc) from exc


class NumbaRun:
    """One prepared run of the numba backend: the engine's records, the controller's, the compiled kernel."""

    def __init__(self, config: SimConfig, seed: int, controller, prepared):
        from .engine.state import build_params, initial_state

        self.config = config
        self.seed = seed
        self.controller = controller
        self.pr = build_params(config, seed, controller.committed_motion)
        self.st = initial_state(config, self.pr)
        self.cp = _call_plugin(controller, "params(config, prepared)", controller.params, config, prepared)
        self.cs = _call_plugin(controller, "state(config, cp, n, T)", controller.state, config, self.cp,
                               self.pr.world.n, self.pr.world.T)
        self.engine = engine_for(config, controller)
        self.entry: Callable[..., int] | None = None  # the compiled run_until overload for these records, after the first advance
        self.chunk = 64  # steps per compiled call, adapted to CALL_SECONDS (NumbaBackend.advance)

    @property
    def step_count(self) -> int:
        return int(self.st.tallies.counters[0])  # engine.state.STEP

    @property
    def picked_count(self) -> int:
        return int(self.st.tallies.counters[1])  # engine.state.PICKED

    def check(self) -> None:
        """Raise the :class:`PluginError` of a plug-in fault the kernel recorded (``st.fault``), if any."""
        if self.st.fault.fault_info[0] != 0:
            raise fault_error(self.controller.name, self.st.fault, self.pr.world.T, self.pr.world.dt)


_HOOK_NAMES = {1: "decide", 2: "broadcast", 3: "picked", 4: "delivered", 5: "bumped",
               6: "a hook (broadcast, an earlier hook or another robot's, or an array written from Python)"}


def fault_error(name: str, fault, T: int, dt: float) -> PluginError:
    """The one-line :class:`PluginError` of the fault record ``fault`` (:class:`~swarmforage.engine.state.Fault`)."""
    from .engine import state as S

    code, robot, step, hook, iv = (int(v) for v in fault.fault_info)
    fv = float(fault.fault_value[0])
    who = _HOOK_NAMES.get(hook, "a hook")
    at = f"for robot {robot} at step {step} (t = {step * dt:g} s)"
    if code == S.FAULT_DECISION:
        what = (f"{who} returned the decision {iv} {at}: must be a target index 0..{T - 1}, GOAL_NEST (-1), "
                "GOAL_POINT (-2), DRIVE (-3) or HOLD (-5)")
    elif code == S.FAULT_MODE:
        what = f"{who} left the mode {iv} {at}: must be a mode code 0..5 (swarmforage.modes)"
    elif code == S.FAULT_HEADING:
        what = f"{who} left the heading {fv!r} {at}: must be a finite angle in rad"
    elif code == S.FAULT_TURN:
        what = f"{who} committed a turn of {fv!r} rad {at}: must be a finite angle (commit_turn)"
    elif code == S.FAULT_SIGNAL:
        what = f"{who} returned the signal {iv} {at}: must be 0 (SILENT), 1 (REPULSION) or 2 (ATTRACTION)"
    elif code == S.FAULT_POINT:
        what = f"{who} returned GOAL_POINT with the coordinate {fv!r} {at}: must be a finite point in m (go_to)"
    else:
        what = f"{who} left an unusable value (fault code {code}) {at}"
    return PluginError(f"controller {name!r}: {what}", name, robot, step)


def _compiling(run: NumbaRun, dispatcher, *args):
    """``dispatcher(*args)``, a call that may compile the engine around the run's controller: a
    controller whose compiled functions numba cannot compile is a one-line :class:`PluginError`
    (numba's message names the function, the line and what it could not type)."""
    try:
        return dispatcher(*args)
    except Exception as exc:
        from numba.core.errors import NumbaError

        if not isinstance(exc, NumbaError):
            raise
        lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
        what = next((ln for ln in lines if not ln.startswith(("Failed in", "During:", "- Resolution", "No implementation",
                                                               "Rewrite", "File", "^"))), "")
        where = next((ln for ln in reversed(lines) if ln.startswith("File ")), "")
        where = f" ({where})" if where else ""
        raise PluginError(f"controller {run.controller.name!r}: its compiled functions do not compile: "
                          f"{type(exc).__name__}: {what}{where}", run.controller.name) from None


def _compiled_overload(dispatcher, records):
    """The entry point of ``dispatcher``'s overload for these records (``None`` if it has none)."""
    from numba import typeof
    from numba.core import types

    if not hasattr(dispatcher, "overloads"):  # NUMBA_DISABLE_JIT=1: a plain Python function
        return None
    sig = tuple(typeof(r) for r in records) + (types.int64,)
    cres = dispatcher.overloads.get(sig)
    return None if cres is None else cres.entry_point


class NumbaBackend:
    """The compiled CPU engine (:mod:`swarmforage.engine`), a :class:`~swarmforage.backend.Backend`:
    ``prepare`` → ``advance``\\* → ``result``; its runs are :class:`NumbaRun` (records ``st, pr, cs, cp``)."""

    name = "numba"

    def prepare(self, config: SimConfig, seed: int, controller, prepared) -> NumbaRun:
        return NumbaRun(config, seed, controller, prepared)

    def advance(self, run: NumbaRun, step_limit: int) -> int:
        """Step ``run`` until ``step_limit`` steps are done or it stops; returns the step count.

        The first call goes through numba's dispatcher (which compiles or loads the kernel and
        types the records: ~30 µs a call for these nested tuples of arrays); later calls go
        straight to that compiled overload (~3 µs), since a run's records never change type.
        Many short calls (collection at 1 Hz, the step API) stay cheap; results are the same.

        It steps in compiled calls of about :data:`CALL_SECONDS` each (the number of steps per call
        doubles or halves to stay there), returning to Python between them, so that Ctrl-C and
        SIGTERM end even a long run promptly (a handler runs only between calls). A plug-in fault
        the kernel found raises :class:`PluginError`.
        """
        records = (run.st, run.pr, run.cs, run.cp)
        k = run.step_count
        if run.entry is None:  # the dispatcher compiles or loads the kernel: one short call
            _compiling(run, run.engine.run_until, *records, min(step_limit, k + 1))
            run.entry = _compiled_overload(run.engine.run_until, records) or run.engine.run_until
            run.check()
        entry = run.entry
        return self._chunked(run, step_limit, lambda limit: int(entry(*records, limit)))

    @staticmethod
    def _chunked(run: NumbaRun, step_limit: int, call: Callable[[int], int]) -> int:
        """``call(limit)`` for limits of ``run.chunk`` steps up to ``step_limit``, until the run stops."""
        k = run.step_count
        while k < step_limit:
            if k + run.chunk >= step_limit:  # the last (or only) call: nothing to time (the step API's advance(1))
                call(step_limit)
                run.check()
                return run.step_count
            limit = k + run.chunk  # a whole chunk: its time says how long chunks take
            t0 = time.perf_counter()
            call(limit)
            spent = time.perf_counter() - t0
            run.check()
            k = run.step_count
            if k < limit:  # the stopping rule held
                break
            if spent < 0.5 * CALL_SECONDS:
                run.chunk = min(run.chunk * 2, 1 << 40)
            elif spent > 2.0 * CALL_SECONDS:
                run.chunk = max(1, run.chunk // 2)
        return k

    def advance_collecting(self, run: NumbaRun, step_limit: int, collector) -> int:
        """:meth:`advance` with ``collector``'s built-in reporters sampled inside the kernel
        (:func:`swarmforage.collect.sampling_loop`): one call per buffer of samples instead of one per sample."""
        from .collect import sampling_loop

        loop = sampling_loop(run.engine.run_until)
        snap = collector.snapshot
        rows = collector.kernel_rows(run.pr.world.max_steps)

        def call(limit: int) -> int:  # one chunk (as advance), however many buffers of rows it fills
            while True:
                r = loop(run.st, run.pr, run.cs, run.cp, limit, collector.every, *snap.kernel_args(), rows)
                run.check()
                collector.take_rows(rows[:r])
                if r < rows.shape[0]:
                    return run.step_count

        return self._chunked(run, step_limit, call)

    def sense(self, run: NumbaRun) -> None:
        """The first half of the next step (vision, broadcasts, hearing); :meth:`act` finishes it."""
        _compiling(run, run.engine.sense, run.st, run.pr, run.cs, run.cp)
        run.check()

    def act(self, run: NumbaRun) -> None:
        """The second half of the step :meth:`sense` began (decisions and motion)."""
        _compiling(run, run.engine.act, run.st, run.pr, run.cs, run.cp)
        run.check()

    def act_sense(self, run: NumbaRun) -> bool:
        """:meth:`act`, then :meth:`sense` of the next step unless the run stops (one call); returns whether it sensed."""
        sensed = bool(_compiling(run, run.engine.act_sense, run.st, run.pr, run.cs, run.cp))
        run.check()
        return sensed

    def views(self, run: NumbaRun) -> RunViews:
        """The live arrays of the engine's records (:class:`~swarmforage.backend.RunViews`)."""
        from .engine.state import DELIVERED

        sw, se, pw = run.st.swarm, run.st.senses, run.pr.world
        counters = run.st.tallies.counters
        return RunViews(
            xy=sw.xy, heading=sw.heading, mode=sw.mode, carried=sw.carried, pause_left=sw.pause_left,
            turn_left=sw.turn_left, run_left=sw.run_left, bcast=se.bcast, curr=se.curr, dI=se.dI, cnt=se.cnt,
            seen_cnt=se.seen_cnt, seen_list=se.seen_list, picked=run.st.targets.picked,
            delivered=counters[DELIVERED:DELIVERED + 1], targets=pw.targets, override=sw.override,
            override_heading=sw.override_heading, controller_state=run.cs, n=int(pw.n), T=int(pw.T), dt=float(pw.dt),
            max_steps=int(pw.max_steps), stop_count=int(pw.stop_count), half=float(pw.half),
            radius=float(pw.radius), capacity=int(pw.capacity))

    def result(self, run: NumbaRun, recording=None) -> RunResult:
        from .engine.state import DELIVERED, PICKED, STEP

        st, pw = run.st, run.pr.world
        tg, ta = st.targets, st.tallies
        return run_result(run.config, run.seed, steps=int(ta.counters[STEP]), picked=int(ta.counters[PICKED]),
                          delivered=int(ta.counters[DELIVERED]), pick_time=tg.pick_time, picked_by=tg.picked_by,
                          dist=ta.dist, picks=ta.picks, tis=ta.tis, bct=ta.bct, dt=pw.dt, stop_count=pw.stop_count,
                          recording=recording)


def run_result(config: SimConfig, seed: int, *, steps: int, picked: int, delivered: int, pick_time: np.ndarray,
               picked_by: np.ndarray, dist: np.ndarray, picks: np.ndarray, tis: np.ndarray, bct: np.ndarray,
               dt: float, stop_count: int, recording=None) -> RunResult:
    """The :class:`~swarmforage.result.RunResult` of a run's tallies (any backend's; arrays are copied).

    ``t_90`` is the time of the ``stop_count``-th pick (``run.stop_fraction`` of the targets:
    90 % by default), ``None`` if fewer were picked (``censored``); ``time_in_state`` and
    ``broadcast_time`` are the step tallies ``tis``, ``bct`` times ``dt`` (s).
    """
    times = np.sort(pick_time[np.isfinite(pick_time)])
    t_stop = float(times[stop_count - 1]) if len(times) >= stop_count else None
    return RunResult(
        t_90=t_stop, t_end=steps * dt, censored=picked < stop_count, picked=picked, delivered=delivered,
        pick_times=pick_time.copy(), picked_by=picked_by.copy(), robot_distance=dist.copy(),
        robot_picks=picks.copy(), time_in_state=tis * dt, broadcast_time=bct * dt, steps=steps, seed=seed,
        config=config, version=code_version(), recording=recording,
    )


class Simulation:
    """One simulation advanced step by step (the step API).

    ``Simulation(config, seed)`` prepares the run: the controller's own preparation step
    first (for ``alns`` that plans the routes with ALNS, or reads them from the plan cache,
    unless ``routes`` are given), then the backend's arrays. Nothing runs until
    :meth:`advance`.

    With ``collect`` (steps, or a :class:`swarmforage.collect.Collect`) the reporters are sampled
    at step 0 and at every multiple of its interval that :meth:`advance` passes (and at the
    last step); :attr:`collected` is the long DataFrame so far.

    >>> sim = Simulation(SimConfig(), seed=7)
    >>> while not sim.done:
    ...     sim.advance(400)          # 10 s of simulated time
    >>> sim.result().t_90
    431.525
    """

    def __init__(self, config: SimConfig, seed: int, *, routes: np.ndarray | None = None, backend=None,
                 prepare_progress=None, collect=None, controller=None, check_plugins: bool = False):
        if not isinstance(config, SimConfig):
            raise ConfigError("config", type(config).__name__, "must be a SimConfig")
        if not isinstance(check_plugins, bool):
            raise ConfigError("check_plugins", check_plugins, "must be True or False")
        #: the costly plug-in checks (:meth:`check_state`) after every advance, besides the kernel's cheap ones
        self.check_plugins = check_plugins
        from .controllers import Controller, get_controller

        if controller is not None and not isinstance(controller, Controller):
            raise ConfigError("controller", type(controller).__name__, "must be a swarmforage Controller")
        self.config = config
        self.seed = _check_seed(seed)
        # ``controller``: a Controller record run in place of the registered one of
        # ``config.controller.kind`` (it reads the same section; swarmforage.envs wraps one so)
        self.controller = controller or get_controller(config.controller.kind)
        if check_plugins and not self.controller.checked:  # the kernel's cheap checks compiled back in
            import dataclasses

            self.controller = dataclasses.replace(self.controller, checked=True)
        self._sensed = False  # the next step's first half is done (sense)
        prepared = None
        if self.controller.prepare is not None:
            options = {"routes": routes} if routes is not None else {}
            if prepare_progress is not None and _takes_progress(self.controller.prepare):
                options["progress"] = prepare_progress
            prepared = _call_plugin(self.controller, "prepare(config)", self.controller.prepare, config, **options)
        self.backend = backend or NumbaBackend()
        self._run = self.backend.prepare(config, self.seed, self.controller, prepared)
        self._views = self.backend.views(self._run)  # live arrays, the same for the whole run
        self._collector = None
        if collect is not None:  # per-step data (swarmforage.collect): sampled at step 0 and every k steps
            from .collect import Collector, as_collect

            spec = as_collect(collect)
            assert spec is not None
            self._collector = Collector(spec, self)
            self._collector.sample(self)

    @property
    def backend_run(self):
        """The backend's prepared run (for :class:`NumbaBackend` a :class:`NumbaRun`: the engine's records
        ``st, pr, cs, cp``). For code that drives one backend's records itself — ``swarmforage.envs``
        steps them from its own compiled loop; everything else goes through the backend's methods."""
        return self._run

    # -- running ----------------------------------------------------------------
    @property
    def max_steps(self) -> int:
        return self._views.max_steps

    @property
    def stop_count(self) -> int:
        return self._views.stop_count

    @property
    def step_count(self) -> int:
        """Steps done so far."""
        return self._run.step_count

    @property
    def done(self) -> bool:
        """Whether the stopping rule holds: ``stop_count`` targets picked, or the time limit reached."""
        from .engine.stopping import run_stopped

        return run_stopped(self.step_count, self.picked_count, self.max_steps, self.stop_count)

    def advance(self, steps: int = 1, *, sense: bool = False) -> int:
        """Advance by up to ``steps`` steps (fewer if the run stops); returns the steps made.

        ``sense``: end with the first half of the next step done, as :meth:`sense` does.
        """
        if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 0:
            raise ConfigError("steps", steps, "must be an integer >= 0")
        k0 = self.step_count
        limit = min(self.max_steps, k0 + int(steps))
        if self._sensed and k0 < limit:
            if sense and limit == k0 + 1 and self._collector is None:  # the environments' step: one kernel call
                self._sensed = self.backend.act_sense(self._run)
                if self.check_plugins:
                    self.check_state()
                return self.step_count - k0
            self.backend.act(self._run)
            self._sensed = False
            self._sample_if_due()
        if self.step_count < limit:
            self._run_to(limit)
        if sense:
            self.sense()
        if self.check_plugins:
            self.check_state()
        return self.step_count - k0

    def check_state(self) -> None:
        """The costly plug-in checks: the whole swarm's state is one a valid run can be in, else a :class:`PluginError`.

        Checks what the kernel's cheap per-hook checks do not (fields a controller must not
        write, engine/kernel.py): every position finite and inside the arena, every load in
        ``[0, capacity]``, targets conserved (``delivered + Σ carried == picked``, and
        ``picked`` equal to the targets marked picked), each seen count in ``[0, T]``. O(n + T)
        NumPy work; run after every :meth:`advance` with ``check_plugins=True``.
        """
        name = self.controller.name
        pw = self._views
        at = f"after step {self.step_count} (t = {self.time:g} s)"
        pos = self.positions
        lim = pw.half - pw.radius + 1e-9
        bad = np.flatnonzero(~(np.isfinite(pos).all(axis=1) & (np.abs(pos) <= lim).all(axis=1)))
        if bad.size:
            i = int(bad[0])
            raise PluginError(f"controller {name!r}: robot {i} is at ({float(pos[i, 0])!r}, {float(pos[i, 1])!r}) m {at}: must be "
                              f"finite and inside the arena (|x|, |y| <= {lim:g} m); only the engine moves robots",
                              name, i, self.step_count)
        carried = self.carried
        bad = np.flatnonzero((carried < 0) | (carried > pw.capacity))
        if bad.size:
            i = int(bad[0])
            raise PluginError(f"controller {name!r}: robot {i} carries {int(carried[i])} {at}: must be in "
                              f"0..{pw.capacity} (deliver is the only way to drop a load)", name, i, self.step_count)
        picked, delivered = self.picked_count, self.delivered_count
        marked = int(self.picked.sum())
        if marked != picked or delivered + int(carried.sum()) != picked:
            raise PluginError(f"controller {name!r}: {picked} picked, {marked} marked picked, {delivered} delivered "
                              f"and {int(carried.sum())} carried {at}: must be picked = marked = delivered + carried",
                              name, None, self.step_count)
        found = self.found
        bad = np.flatnonzero((found < 0) | (found > pw.T))
        if bad.size:
            i = int(bad[0])
            raise PluginError(f"controller {name!r}: robot {i} sees {int(found[i])} targets {at}: must be in 0..{pw.T}",
                              name, i, self.step_count)

    def _run_to(self, limit: int) -> None:
        """Whole steps up to ``limit``; with collection, stopping at every multiple of its interval
        (the kernel's result does not depend on the chunks)."""
        c = self._collector
        if c is None:
            self.backend.advance(self._run, limit)
            return
        if c.in_kernel and self.backend.advance_collecting(self._run, limit, c) is not None:
            return  # built-in reporters only, sampled inside the backend's loop (where it can)
        k = self.step_count
        while k < limit and not self.done:
            k = self.backend.advance(self._run, min(limit, (k // c.every + 1) * c.every))
            self._sample_if_due()

    def _sample_if_due(self) -> None:
        c = self._collector
        if c is not None and (self.step_count % c.every == 0 or self.done):
            c.sample(self)

    @property
    def collected(self):
        """The per-step data collected so far (``collect=`` given) as a long DataFrame
        (:data:`swarmforage.collect.COLUMNS`), else ``None``."""
        return None if self._collector is None else self._collector.frame()

    def sense(self) -> None:
        """Do the first half of the next step — vision, broadcasts, hearing — unless the run is done.

        The views then show what the robots decide on in that step (the filtered intensities
        and their change, who hears whom, the seen sets, :attr:`deciding`); the next
        :meth:`advance` finishes the step and goes on. A second call before it does nothing.
        """
        if not self._sensed and not self.done:
            self.backend.sense(self._run)
            self._sensed = True

    def override(self, robots, decision: int = DRIVE, heading: float | None = None) -> None:
        """Replace the decision of ``robots`` in the next step (the hook of an RL environment).

        ``decision``: a target index (head for it), ``modes.GOAL_NEST``, ``modes.DRIVE``
        (straight ahead) or ``modes.HOLD`` (stand still this step); ``heading`` (rad), if
        given, is set first. It applies to each listed robot that decides in the next step —
        robots in committed motion (pick stop, pause, turn, escape run) or parked do not —
        and only to that step; the controller is not called for those robots.
        """
        v = self._views
        ov = v.override
        oh = v.override_heading
        n = v.n
        if not isinstance(decision, (int, np.integer)) or not (
                decision in (GOAL_NEST, DRIVE, HOLD) or 0 <= decision < v.T):
            raise ConfigError("decision", decision, f"must be a target index 0..{v.T - 1}, "
                              "GOAL_NEST, DRIVE or HOLD")
        if heading is not None and not (isinstance(heading, (int, float, np.integer, np.floating))
                                        and not isinstance(heading, bool) and math.isfinite(heading)
                                        and abs(heading) <= MAX_OVERRIDE_HEADING):
            raise ConfigError("heading", heading, f"must be a finite angle in rad, |heading| <= {MAX_OVERRIDE_HEADING:g}")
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
        return self.step_count * self._views.dt

    @property
    def positions(self) -> np.ndarray:
        """(n, 2) m."""
        return readonly(self._views.xy.T)

    @property
    def headings(self) -> np.ndarray:
        """(n,) rad in [−π, π)."""
        return readonly(self._views.heading)

    @property
    def modes(self) -> np.ndarray:
        """(n,) codes of :data:`swarmforage.modes.STATE_NAMES`."""
        return readonly(self._views.mode)

    @property
    def carried(self) -> np.ndarray:
        """(n,) targets each robot carries."""
        return readonly(self._views.carried)

    @property
    def broadcasts(self) -> np.ndarray:
        """(n,) signal of the last step: 0 silent, 1 repulsion, 2 attraction."""
        return readonly(self._views.bcast)

    @property
    def intensities(self) -> np.ndarray:
        """(n, 2) filtered intensities (repulsion, attraction) at the last closed filter block."""
        return readonly(self._views.curr.T)

    @property
    def intensity_changes(self) -> np.ndarray:
        """(n, 2) ΔI of the last closed block (what RepAtt's gains follow)."""
        return readonly(self._views.dI.T)

    @property
    def heard(self) -> np.ndarray:
        """(n, 2) sources heard (repulsion, attraction) in the last hearing phase."""
        return readonly(self._views.cnt.T)

    @property
    def found(self) -> np.ndarray:
        """(n,) targets each robot sees now (the ``found`` of SPEC §3)."""
        return readonly(self._views.seen_cnt)

    @property
    def seen_table(self) -> np.ndarray:
        """(n, T) target indices: row i's first ``found[i]`` entries are the targets robot i sees (in the engine's order)."""
        return readonly(self._views.seen_list)

    @property
    def deciding(self) -> np.ndarray:
        """(n,) bool: robots that decide in the next act phase (no pick stop, pause, committed turn or escape run; not parked)."""
        from .modes import AVOID, PARKED, PICK

        sw = self._views
        m = sw.mode
        return ((m != PARKED) & (m != PICK) & (sw.pause_left == 0) & (sw.turn_left == 0.0)
                & ~((m == AVOID) & (sw.run_left > 0.0)))

    @property
    def controller_state(self):
        """The controller's own state record (its per-robot arrays, writable: a controller fed from Python reads them)."""
        return self._views.controller_state

    @property
    def controller_views(self) -> dict[str, np.ndarray]:
        """The controller's own state, read-only: ``{field: array}`` of its state record (``cs``).

        A field of a nested record is named with dots (``"base.p_t"`` for a wrapped controller's);
        a number field is a 0-d array. E.g. ``sim.controller_views["p_t"]`` is RepAtt's (n,)
        tumble probability of each robot's last search step.
        """
        out: dict[str, np.ndarray] = {}

        def add(prefix: str, record) -> None:
            for name, value in record._asdict().items():
                if hasattr(value, "_asdict"):
                    add(f"{prefix}{name}.", value)
                elif isinstance(value, np.ndarray):
                    out[prefix + name] = readonly(value)
                else:
                    out[prefix + name] = readonly(np.asarray(value))

        add("", self._views.controller_state)
        return out

    @property
    def seen(self) -> list[np.ndarray]:
        """Per robot, the indices of the targets it sees now."""
        se = self._views
        return [readonly(se.seen_list[i, :se.seen_cnt[i]]) for i in range(se.seen_cnt.shape[0])]

    @property
    def picked(self) -> np.ndarray:
        """(T,) bool, targets picked so far."""
        return readonly(self._views.picked.astype(bool))

    @property
    def picked_count(self) -> int:
        return self._run.picked_count

    @property
    def delivered_count(self) -> int:
        """Targets delivered to the nest so far."""
        return int(self._views.delivered[0])

    @property
    def targets(self) -> np.ndarray:
        """(T, 2) m."""
        return readonly(self._views.targets)

    def snapshot(self) -> tuple:
        """(step, positions, headings, modes, carried, broadcasts, picked) copies, as a recording frame."""
        sw = self._views
        return (self.step_count, sw.xy.T.copy(), sw.heading.copy(), sw.mode.astype(np.int8),
                sw.carried.astype(np.int16), self._views.bcast.astype(np.int8),
                self._views.picked.astype(bool))


def simulate(config: SimConfig, seed: int, *, record_every: float | None = None,
             progress: Callable[[Progress], None] | None = None, progress_every: float = 50.0,
             routes: np.ndarray | None = None, backend=None, collect=None, check_plugins: bool = False,
             prepare_progress=None) -> RunResult:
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
    backend : the backend (a :class:`~swarmforage.backend.Backend`; default :class:`NumbaBackend`).
    prepare_progress : told the progress of the controller's preparation step, if it takes a
        ``progress=`` callback (the route planner's ``progress(done, total, best_makespan_s, elapsed_s)``).
    collect : per-step data: every this many steps (int), or a :class:`swarmforage.collect.Collect`;
        the long DataFrame is ``result.collected`` (not part of the result's JSON, which is unchanged).
    check_plugins : also run the costly plug-in checks (:meth:`Simulation.check_state`) after every
        simulated second (the cheap ones run always); the result is the same.
    """
    if not isinstance(config, SimConfig):
        raise ConfigError("config", type(config).__name__, "must be a SimConfig")
    seed = _check_seed(seed)
    if record_every is not None:
        if not (isinstance(record_every, (int, float)) and record_every > 0 and math.isfinite(record_every)):
            raise ConfigError("record_every", record_every, "must be a positive number of seconds")
    sim = Simulation(config, seed, routes=routes, backend=backend, collect=collect, check_plugins=check_plugins,
                     prepare_progress=prepare_progress)
    dt = config.run.dt
    chunk = sim.max_steps
    if check_plugins:
        chunk = max(1, int(round(1.0 / dt)))
    if record_every is not None:
        chunk = max(1, int(round(record_every / dt)))
    if progress is not None:
        chunk = min(chunk, max(1, int(round(progress_every / dt))))
    frames: list[tuple] = []  # (*snapshot, controller state) per recorded frame
    t0 = time.perf_counter()
    if record_every is not None:
        frames.append(_frame(sim))
    n = config.swarm.n_robots
    while True:
        sim.advance(chunk)
        done = sim.done
        if record_every is not None:
            frames.append(_frame(sim))
        if progress is not None:
            k = sim.step_count
            progress(Progress(sim.picked_count, sim.stop_count, k * dt, sim.max_steps * dt,
                              time.perf_counter() - t0, k * n))
        if done:
            break
    recording = _recording(sim, frames) if frames else None
    result = sim.result(recording)
    if collect is not None:
        import dataclasses

        result = dataclasses.replace(result, collected=sim.collected)
    return result


def _frame(sim: Simulation) -> tuple:
    """One recording frame: :meth:`Simulation.snapshot` and a copy of the controller's numeric state fields."""
    from .recording import controller_frame

    return (*sim.snapshot(), controller_frame(sim.controller_views))


def _recording(sim: Simulation, frames: list[tuple]):
    from .recording import Recording

    w = sim.config.world
    assert w.arena_side is not None  # WorldConfig fills it from the named world on construction
    return Recording(
        times=np.array([f[0] for f in frames]) * sim.config.run.dt,
        pos=np.stack([f[1] for f in frames]), heading=np.stack([f[2] for f in frames]),
        state=np.stack([f[3] for f in frames]), carried=np.stack([f[4] for f in frames]),
        broadcast=np.stack([f[5] for f in frames]), picked=np.stack([f[6] for f in frames]),
        targets=np.array(sim.targets), arena_side=w.arena_side, nest_radius=w.nest_radius,
        robot_radius=sim.config.swarm.radius, config=sim.config, seed=sim.seed,
        controller={name: np.stack([f[7][name] for f in frames]) for name in frames[0][7]},
    )
