"""The backend seam: what :class:`~swarmforage.simulation.Simulation` asks of the code that steps a run.

A backend owns a run's arrays and the code that advances them; ``Simulation`` (and through it
``simulate``, ``sweep`` and the store, which see only :class:`~swarmforage.result.RunResult`)
talks to it through :class:`Backend` alone: ``prepare`` → (``advance`` | ``sense`` / ``act``)\\*
→ ``result``, and ``views`` for every array the step API shows. Nothing else of a backend's run
is read by the package (``swarmforage.envs``, which drives the numba backend's records from its
own compiled step, reaches them through the documented ``Simulation.backend_run``).

:class:`~swarmforage.simulation.NumbaBackend` is the compiled CPU engine; tests/numpy_backend.py
is a second, deliberately simple one (plain Python / NumPy, after tests/reference.py) that runs
through ``Simulation``, ``simulate``, ``sweep`` and the store unchanged.
"""

from __future__ import annotations

from typing import Any, NamedTuple, Protocol, runtime_checkable

import numpy as np

__all__ = ["Backend", "BackendRun", "RunViews"]


class RunViews(NamedTuple):
    """The live arrays of one prepared run (not copies: they change as the run advances).

    ``Simulation`` wraps each in a read-only view for its users; it writes only ``override``
    and ``override_heading`` (the step API's :meth:`~swarmforage.simulation.Simulation.override`).
    Shapes use ``n`` robots and ``T`` targets; units as in SPEC.
    """

    xy: np.ndarray  # (2, n) float64, m
    heading: np.ndarray  # (n,) float64, rad in [−π, π)
    mode: np.ndarray  # (n,) int, swarmforage.modes codes
    carried: np.ndarray  # (n,) int, targets carried
    pause_left: np.ndarray  # (n,) int, steps of the pause before a turn left
    turn_left: np.ndarray  # (n,) float64, rad of committed in-place turn left
    run_left: np.ndarray  # (n,) float64, m of escape run left
    bcast: np.ndarray  # (n,) int, signal of the last step: 0 silent, 1 repulsion, 2 attraction
    curr: np.ndarray  # (2, n) float64, filtered intensities (repulsion, attraction) of the last closed block
    dI: np.ndarray  # (2, n) float64, their change over that block
    cnt: np.ndarray  # (2, n) int, sources heard in the last hearing phase
    seen_cnt: np.ndarray  # (n,) int, targets each robot sees
    seen_list: np.ndarray  # (n, T) int, row i's first seen_cnt[i] entries are the targets robot i sees
    picked: np.ndarray  # (T,) int 0/1, targets picked
    delivered: np.ndarray  # (1,) int: counters[2:3], the targets delivered so far (a live view)
    targets: np.ndarray  # (T, 2) float64, m
    override: np.ndarray  # (n + 1,) int64: the step API's decisions; entry n is the step they are for
    override_heading: np.ndarray  # (n,) float64, rad or NaN (no new heading)
    controller_state: Any  # the controller's own state record (a NamedTuple of arrays), writable
    n: int
    T: int
    dt: float  # s
    max_steps: int  # the time limit, in steps (engine.stopping)
    stop_count: int  # targets picked that stop the run (engine.stopping)
    half: float  # m, half the arena side
    radius: float  # m, robot radius
    capacity: int  # targets a robot can carry


@runtime_checkable
class BackendRun(Protocol):
    """A run prepared by a backend: whatever records it needs, plus these."""

    config: Any  # the SimConfig
    seed: int
    controller: Any  # the Controller record

    @property
    def step_count(self) -> int:
        """Steps done so far (0 after ``prepare``)."""

    @property
    def picked_count(self) -> int:
        """Targets picked so far."""


@runtime_checkable
class Backend(Protocol):
    """What ``Simulation`` needs of a backend. Every method takes the run ``prepare`` returned.

    The stopping rule is :func:`swarmforage.engine.stopping.run_stopped`; a backend must not step
    a run for which it holds, and must give, for the same (config, seed), the same run whatever
    the sizes of the ``advance`` calls (``Simulation`` cuts a run into chunks freely).
    """

    name: str

    def prepare(self, config, seed: int, controller, prepared) -> BackendRun:
        """A fresh run of ``config`` and ``seed`` at step 0 (starts placed, nothing sensed).

        ``controller`` is the :class:`~swarmforage.controllers.base.Controller` to run and
        ``prepared`` what its ``prepare`` returned (``None`` if it has none): the backend makes
        the controller's parameter and state records from them (``controller.params`` / ``.state``).
        """

    def advance(self, run, step_limit: int) -> int:
        """Whole steps until ``step_limit`` steps are done or the stopping rule holds; returns the step count.

        ``step_limit`` never exceeds the run's ``max_steps``. A fault of a plug-in raises
        :class:`~swarmforage.core.errors.PluginError` (the run keeps what it computed).
        """

    def advance_collecting(self, run, step_limit: int, collector) -> int | None:
        """:meth:`advance` with ``collector``'s built-in reporters sampled inside the backend's loop
        (``collector.every``; ``collector.take_rows``), returning the step count — or ``None``, having
        done nothing, when the backend cannot: ``Simulation`` then advances to each sampling step and
        samples from Python (same data)."""

    def sense(self, run) -> None:
        """The first half of the next step: vision, broadcasts and hearing (phases 0–1 of engine.kernel)."""

    def act(self, run) -> None:
        """The second half of the step :meth:`sense` began (decisions and motion); the step count rises by one."""

    def act_sense(self, run) -> bool:
        """:meth:`act`, then :meth:`sense` of the next step unless the stopping rule holds; returns whether it sensed."""

    def result(self, run, recording=None):
        """The :class:`~swarmforage.result.RunResult` of the run so far (``recording`` attached as given)."""

    def views(self, run) -> RunViews:
        """The run's live arrays (:class:`RunViews`); the same arrays for the whole run."""
