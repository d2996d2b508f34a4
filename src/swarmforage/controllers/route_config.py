"""The config class of route following (``controller.kind = "alns"``), beside its controller (:mod:`.route`).

Numba-free: :mod:`swarmforage.config` finds it through the controller registry
(:data:`swarmforage.core.registry.CONTROLLERS`) without loading the compiled controller. Its
fields are its own plus the committed-motion ones of
:class:`~swarmforage.config.CommittedMotionConfig`, which checks them; as a built-in it
serialises the legacy field set (docs/architecture.md, "Stable keys").
"""

from __future__ import annotations

from dataclasses import dataclass

from ..config import CommittedMotionConfig

__all__ = ["RouteConfig"]


@dataclass(frozen=True)
class RouteConfig(CommittedMotionConfig):
    """Route following of the centralised ALNS plan (SPEC §7): its planner's settings.

    ``plan_targets`` targets the plan collects (``None``: the run's stopping count),
    ``plan_iterations`` ALNS iterations, ``plan_seed`` the planner's own seed (plans are
    cached per world, robots, k and seed).
    """

    kind: str = "alns"
    plan_targets: int | None = None
    plan_iterations: int = 25_000
    plan_seed: int = 0
