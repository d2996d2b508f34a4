"""The stopping rule of a run (SPEC §6), written once for every loop that stops a run.

A run stops after the step in which its ``stop_count``-th target is picked
(``stop_count = ceil(run.stop_fraction · T)``, 90 % by default: the ``t_90`` metric), or when
``max_steps = round(run.max_time / dt)`` steps are done, whichever comes first.

:func:`run_stopped` is plain Python (numba-free: :class:`swarmforage.simulation.Simulation`
and any backend call it); the compiled loops (``engine.kernel``'s ``run_until`` and
``act_sense``, ``collect``'s sampling loop) use :data:`run_stopped_kernel`, the same function
compiled and inlined, so the rule cannot differ between them.
"""

from __future__ import annotations

__all__ = ["run_stopped", "stop_reason", "RUNNING", "STOPPED_PICKED", "STOPPED_TIME"]

RUNNING = 0  # the run goes on
STOPPED_PICKED = 1  # stop_count targets picked
STOPPED_TIME = 2  # the time limit (max_steps) reached


def stop_reason(steps, picked, max_steps, stop_count):
    """Why a run with ``steps`` steps done and ``picked`` targets picked stops: :data:`STOPPED_PICKED`
    (``picked >= stop_count``, checked first), :data:`STOPPED_TIME` (``steps >= max_steps``) or
    :data:`RUNNING`."""
    if picked >= stop_count:
        return STOPPED_PICKED
    if steps >= max_steps:
        return STOPPED_TIME
    return RUNNING


def run_stopped(steps, picked, max_steps, stop_count):
    """Whether the stopping rule holds: ``picked >= stop_count`` or ``steps >= max_steps``."""
    return picked >= stop_count or steps >= max_steps
