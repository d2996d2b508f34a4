"""A second, deliberately simple backend: the plain-Python/NumPy reference step (tests/reference.py).

It implements :class:`swarmforage.backend.Backend` with no numba: ``prepare`` builds the same
start (engine.state's records, the controller's ``params``/``state``) and copies every array
into the reference's flat dict; ``advance`` calls :func:`tests.reference.reference_step` until
the one stopping rule (:func:`swarmforage.engine.stopping.run_stopped`) holds; ``result`` goes
through :func:`swarmforage.simulation.run_result`. Where the reference is exact (no sound
filter, whose float sums it computes in another order), its runs equal NumbaBackend's bit for
bit: tests/test_backend.py.

It is importable (``tests.numpy_backend.NumpyBackend``), so it pickles by reference and reaches
sweep workers. It ignores the step API's overrides and plug-in checks (the kernel's work).
"""

from __future__ import annotations

import numpy as np

from swarmforage.backend import RunViews
from swarmforage.engine.stopping import run_stopped
from swarmforage.simulation import run_result

from .engine_helpers import Flat
from .reference import reference_act, reference_params, reference_sense

STEP, PICKED, DELIVERED = 0, 1, 2  # counters entries (engine.state)


class NumpyRun:
    """One prepared run: the reference's flat state dict ``s``, its parameters ``p``, and the views' records."""

    def __init__(self, config, seed: int, controller, prepared):
        from swarmforage.engine.state import build_params, initial_state

        self.config, self.seed, self.controller = config, seed, controller
        pr = build_params(config, seed, controller.committed_motion)
        st = initial_state(config, pr)
        cp = controller.params(config, prepared)
        cs = controller.state(config, cp, pr.world.n, pr.world.T)
        self.s = {k: np.array(v, copy=True) for k, v in Flat(st, cs)._asdict().items()}
        routes = getattr(cp, "routes", None)
        self.p = reference_params(config, seed, routes)
        self.world = pr.world
        # the controller's record over the dict's arrays (flat controllers: every field an array of ``s``)
        self.cs = type(cs)(**{f: self.s[f] for f in cs._fields})

    @property
    def step_count(self) -> int:
        return int(self.s["counters"][STEP])

    @property
    def picked_count(self) -> int:
        return int(self.s["counters"][PICKED])

    def stopped(self) -> bool:
        return run_stopped(self.step_count, self.picked_count, self.world.max_steps, self.world.stop_count)


class NumpyBackend:
    """:class:`~swarmforage.backend.Backend` stepping tests/reference.py's Python step."""

    name = "numpy-reference"

    def prepare(self, config, seed: int, controller, prepared) -> NumpyRun:
        return NumpyRun(config, seed, controller, prepared)

    def advance(self, run: NumpyRun, step_limit: int) -> int:
        while run.step_count < step_limit and not run.stopped():
            reference_sense(run.s, run.p)
            reference_act(run.s, run.p)
        return run.step_count

    def advance_collecting(self, run: NumpyRun, step_limit: int, collector) -> None:
        return None  # no sampling loop of its own: Simulation samples between advances

    def sense(self, run: NumpyRun) -> None:
        reference_sense(run.s, run.p)

    def act(self, run: NumpyRun) -> None:
        reference_act(run.s, run.p)

    def act_sense(self, run: NumpyRun) -> bool:
        reference_act(run.s, run.p)
        if run.stopped():
            return False
        reference_sense(run.s, run.p)
        return True

    def result(self, run: NumpyRun, recording=None):
        s, w = run.s, run.world
        return run_result(run.config, run.seed, steps=run.step_count, picked=run.picked_count,
                          delivered=int(s["counters"][DELIVERED]), pick_time=s["pick_time"], picked_by=s["picked_by"],
                          dist=s["dist"], picks=s["picks"], tis=s["tis"], bct=s["bct"], dt=w.dt,
                          stop_count=w.stop_count, recording=recording)

    def views(self, run: NumpyRun) -> RunViews:
        s, w = run.s, run.world
        return RunViews(
            xy=s["xy"], heading=s["heading"], mode=s["mode"], carried=s["carried"], pause_left=s["pause_left"],
            turn_left=s["turn_left"], run_left=s["run_left"], bcast=s["bcast"], curr=s["curr"], dI=s["dI"],
            cnt=s["cnt"], seen_cnt=s["seen_cnt"], seen_list=s["seen_list"], picked=s["picked"],
            delivered=s["counters"][DELIVERED:DELIVERED + 1], targets=w.targets, override=s["override"],
            override_heading=s["override_heading"], controller_state=run.cs, n=int(w.n), T=int(w.T), dt=float(w.dt),
            max_steps=int(w.max_steps), stop_count=int(w.stop_count), half=float(w.half), radius=float(w.radius),
            capacity=int(w.capacity))


class RefusingBackend(NumpyBackend):
    """A backend whose every run fails in ``prepare``: shows that a sweep's workers run the backend given."""

    name = "refusing"

    def prepare(self, config, seed: int, controller, prepared) -> NumpyRun:
        raise RuntimeError("RefusingBackend.prepare was called")
