"""The detector as a two-state Markov chain per (robot, target), and the named detector presets.

At each vision update a target in view is seen with probability ``P_s2s`` if it was seen
at the previous update, else ``P_u2s`` (SPEC §3). The chain's stationary detection
probability is

    P_s = P_u2s / (P_u2s + 1 − P_s2s).                                  (SPEC §3)

The presets (:data:`PRESETS`, :func:`get_preset`; the study's measured chains and the user's
saved ones) live in :mod:`.vision_presets_store` and are re-exported here; ``stationary_p_s``
is :func:`swarmforage.config.stationary_p_s` (the vision section's ``p_s`` needs it).

Detector models as plug-ins. The chain is one entry, ``markov``, of :data:`DETECTORS`; a
:class:`DetectorModel` registered with :func:`register_detector` adds another, selected by
``vision.detector``, with its own fields in ``vision.detector_params`` (its own frozen
dataclass, validated on construction). The engine calls the model's compiled ``detect`` at
exactly one place — for each target in view at a vision update
(:func:`swarmforage.engine.perception.make_update_vision`) — and is compiled around
whichever model a run uses, so a new model touches no file under ``engine/``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from ..config import stationary_p_s
from ..core import rng
from ..core.jit import CompiledIdentities, kernel_jit
from ..core.registry import DETECTORS as _REGISTRY
from .vision_presets_store import PRESETS, DetectorPreset, get_preset, register_preset

__all__ = ["DetectorPreset", "PRESETS", "stationary_p_s", "chain_next", "get_preset", "register_preset",
           "DetectorModel", "DETECTORS", "BUILT_IN", "register_detector", "detector_model", "markov_detect"]


@kernel_jit
def chain_next(was_seen, k_robot, target, p_s2s, p_u2s):
    """Next state of the (robot, target) chain for a target in view at a vision update.

    Seen with probability ``P_s2s`` if ``was_seen`` else ``P_u2s``, using the draw
    ``rng.uniform(k_robot, VISION, target)``; probabilities 0 and 1 are exact (no draw made).
    """
    p = p_s2s if was_seen else p_u2s
    if p >= 1.0:
        return True
    if p <= 0.0:
        return False
    return rng.uniform(k_robot, rng.VISION, target) < p


@kernel_jit(inline="always")
def markov_detect(was_seen, k_robot, target, det):
    """The ``markov`` model's ``detect``: :func:`chain_next` with ``det = (P_s2s, P_u2s)``."""
    return chain_next(was_seen, k_robot, target, det[0], det[1])


def _markov_params(vision) -> tuple:
    return (vision.p_s2s, vision.p_u2s)


def _markov_draws(det: tuple) -> bool:
    """The chain needs random draws unless both probabilities are 0 or 1."""
    return bool((0.0 < det[0] < 1.0) or (0.0 < det[1] < 1.0))


def _always_draws(det: tuple) -> bool:
    return True


@dataclass(frozen=True)
class DetectorModel(CompiledIdentities):
    """One detector model: whether a target in view is seen at a vision update.

    Attributes
    ----------
    name : the ``vision.detector`` value that selects it.
    params : ``params(vision_config) -> tuple`` of numbers, the engine's ``VisionParams.detector``
        (read only by ``detect``); for a registered model its fields are
        ``vision_config.detector_params``, an instance of ``config``.
    detect : compiled ``detect(was_seen, k_robot, target, det) -> bool``: the next state of the
        (robot, target) pair, ``was_seen`` its state at the previous update, ``k_robot`` the
        robot's key of this step (draw with ``rng.uniform(k_robot, rng.VISION, target)``), ``det``
        the tuple from ``params``. Decorate with ``kernel_jit(inline="always")``; no allocation.
    draws : ``draws(det) -> bool``: whether ``detect`` makes random draws (else the engine
        skips computing the robot's key).
    config : the frozen dataclass of the model's own fields (``None`` for ``markov``, whose
        fields are ``vision.p_s2s`` and ``vision.p_u2s`` — the legacy layout, kept for keys).
    """

    name: str
    params: Callable
    detect: object
    draws: Callable = _always_draws
    config: type | None = None

    def _identity(self, of: Callable[..., str]) -> str:
        """The identity (by ``of``) of ``detect`` and its helpers: a model registered again under the
        same name with other code compiles another engine (:class:`~swarmforage.core.jit.CompiledIdentities`)."""
        return of(self.detect)


MARKOV = DetectorModel("markov", _markov_params, markov_detect, _markov_draws)

#: name -> detector model: the registry of :mod:`swarmforage.core.registry`; ``markov`` (the
#: study's chain, declared there as ``MARKOV`` of this module) is the default.
DETECTORS = _REGISTRY
#: The built-in models' names.
BUILT_IN: tuple[str, ...] = DETECTORS.built_in


def register_detector(model: DetectorModel) -> None:
    """Add a detector model for this process: its name becomes a valid ``vision.detector`` (checks:
    :mod:`swarmforage.core.registry`; the built-in name ``markov`` is refused)."""
    DETECTORS.register(model)


def detector_model(name: str) -> DetectorModel:
    """The registered detector model ``name`` (a ConfigError naming the registered ones if unknown)."""
    return DETECTORS.lookup(name)
