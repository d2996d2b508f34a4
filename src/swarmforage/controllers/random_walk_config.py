"""The config class of Random Walk (``controller.kind = "rw"``), beside its controller (:mod:`.random_walk`).

Numba-free: :mod:`swarmforage.config` finds it through the controller registry
(:data:`swarmforage.core.registry.CONTROLLERS`) without loading the compiled controller. Its
fields are its own plus the committed-motion ones of
:class:`~swarmforage.config.CommittedMotionConfig`, which checks them; as a built-in it
serialises the legacy field set (docs/architecture.md, "Stable keys").
"""

from __future__ import annotations

from dataclasses import dataclass

from ..config import CommittedMotionConfig

__all__ = ["RandomWalkConfig"]


@dataclass(frozen=True)
class RandomWalkConfig(CommittedMotionConfig):
    """Random Walk (SPEC §5): silent, tumbling with the base probability ``P_b`` per step."""

    kind: str = "rw"
    base_tumble: float = 0.0025  # P_b per 25 ms step
    tumble_mean_deg: float = 180.0
    tumble_std_deg: float = 90.0
    home_when_none_left: bool = False
