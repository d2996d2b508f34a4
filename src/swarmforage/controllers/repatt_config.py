"""The config class of RepAtt (``controller.kind = "repatt"``), beside its controller (:mod:`.repatt`).

Numba-free: :mod:`swarmforage.config` finds it through the controller registry
(:data:`swarmforage.core.registry.CONTROLLERS`) without loading the compiled controller. Its
fields are its own plus the committed-motion ones of
:class:`~swarmforage.config.CommittedMotionConfig`, which checks them; as a built-in it
serialises the legacy field set (docs/architecture.md, "Stable keys").
"""

from __future__ import annotations

from dataclasses import dataclass

from ..config import CommittedMotionConfig, format_gains

__all__ = ["RepAttConfig"]


@dataclass(frozen=True)
class RepAttConfig(CommittedMotionConfig):
    """RepAtt, Algorithm 1 of the study (SPEC §5): ``P_t = min(1, P_b · G_r · G_a)``.

    ``G_r ∈ {r_m, 1, 1/r_d}``, ``G_a ∈ {1/a_d, 1, a_m}`` by the sign of the last change of the
    filtered repulsion and attraction; ``base_tumble`` is ``P_b`` per 25 ms step; tumble angles
    ``N(tumble_mean_deg, tumble_std_deg)``; ``broadcast_rule`` who broadcasts what (§9).
    """

    kind: str = "repatt"
    a_m: float = 4.0
    a_d: float = 100.0
    r_m: float = 1.0
    r_d: float = 10.0
    base_tumble: float = 0.0025  # P_b per 25 ms step
    tumble_mean_deg: float = 180.0
    tumble_std_deg: float = 90.0
    broadcast_rule: str = "paper"
    home_when_none_left: bool = False

    @property
    def gains(self) -> str:
        """The gains in the study's notation, e.g. ``A4m100d-R1m10d``."""
        return format_gains(self.a_m, self.a_d, self.r_m, self.r_d)
