"""The registry of the study's experiments (SPEC §8): name -> module holding its ``EXPERIMENT``.

Modules are imported on first use, so listing names imports nothing heavy. A name given as
a path to a ``.toml`` file is a user experiment (:mod:`.user`, whose ``resolve_experiment``
takes either; this module does not import it).
"""

from __future__ import annotations

import importlib

from ..config import ConfigError
from .base import Experiment

__all__ = ["names", "get", "REGISTRY"]

#: name -> module path; each module defines ``EXPERIMENT``.
REGISTRY: dict[str, str] = {
    "gains": "swarmforage.experiments.gains",
    "queue": "swarmforage.experiments.queue",
    "foraging": "swarmforage.experiments.foraging",
    "robustness": "swarmforage.experiments.robustness",
    "scalability": "swarmforage.experiments.scalability",
    "vision-foraging": "swarmforage.experiments.vision_foraging",
    "vision-1d": "swarmforage.experiments.vision_1d_sweep",
}


def names() -> tuple[str, ...]:
    """Registered experiment names, in the study's order."""
    return tuple(REGISTRY)


def get(name: str) -> Experiment:
    """The registered experiment ``name``."""
    if name not in REGISTRY:
        raise ConfigError("experiment", name, "must be one of " + ", ".join(REGISTRY) + " or a user experiment .toml file")
    experiment = importlib.import_module(REGISTRY[name]).EXPERIMENT
    if experiment.name != name:  # a registry typo would otherwise mix two experiments' runs
        raise ConfigError("experiment", name, f"module {REGISTRY[name]} defines {experiment.name!r}")
    return experiment
