"""Algorithm labels of the study and the configuration each one stands for.

==========  ====================================================================
label       configuration
==========  ====================================================================
``rw``      Random Walk: ``controller.kind = "rw"`` (silent, so comm N0-Q1)
``nXqY``    RepAtt with the study's best gains A4m100d-R1m10d and comm ``NX-QY``:
            noise level X % (``comm.noise = X/100``), average filter of Y samples;
            ``n0q1`` = N0-Q1, ``n100q40`` = N100-Q40, ``n100q8`` … for the queue study
``alns``    route following of the centralised ALNS plan (``controller.kind = "alns"``)
``NAME``    a registered controller (``swarmforage.register_controller``), its defaults:
            ``controller.kind = NAME``; comm as in the base configuration
==========  ====================================================================
"""

from __future__ import annotations

import re
from typing import Any

from ..config import CONTROLLERS, ConfigError, SimConfig, format_comm, parse_gains
from ..core.registry import CONTROLLERS as CONTROLLER_CONFIGS  # kind -> Controller, its names are the kinds

__all__ = ["BEST_GAINS", "RW_GAINS", "STUDY_ALGORITHMS", "algorithm_overrides", "apply_algorithm",
           "display_name", "algorithm_order", "comm_label"]

#: The study's best gains (SPEC §5).
BEST_GAINS = "A4m100d-R1m10d"
#: All four gains 1: RepAtt that behaves as Random Walk.
RW_GAINS = "A1m1d-R1m1d"
#: The four algorithms of the main comparison, in the study's order.
STUDY_ALGORITHMS = ("rw", "n0q1", "n100q40", "alns")

_COMM_LABEL = re.compile(r"^n(\d+(?:\.\d+)?)q(\d+)$")
_KIND_LABELS: dict[str, dict[str, dict[str, Any]]] = {
    "rw": {"controller": {"kind": "rw"}, "comm": {"noise": 0.0, "queue": 1}},
    "alns": {"controller": {"kind": "alns"}, "comm": {"noise": 0.0, "queue": 1}},
}


def comm_label(noise: float, queue: int) -> str:
    """``(1.0, 40)`` -> ``"n100q40"``."""
    return format_comm(noise, queue).lower().replace("-", "")


def _parse_comm_label(label: str) -> tuple[float, int] | None:
    m = _COMM_LABEL.match(label)
    if not m:
        return None
    return float(m.group(1)) / 100.0, int(m.group(2))


def algorithm_overrides(label: str, gains: str = BEST_GAINS) -> dict[str, dict[str, Any]]:
    """The config sections an algorithm label sets (see the module table)."""
    if label in _KIND_LABELS:
        return {k: dict(v) for k, v in _KIND_LABELS[label].items()}
    if isinstance(label, str) and label not in CONTROLLER_CONFIGS and _parse_comm_label(label) is None:
        _load_listed_controllers()
    if label in CONTROLLER_CONFIGS and label not in CONTROLLERS:  # a registered controller
        return {"controller": {"kind": label}}
    comm = _parse_comm_label(label)
    if comm is None or comm[1] < 1:
        registered = [k for k in CONTROLLER_CONFIGS if k not in CONTROLLERS]
        raise ConfigError("algorithm", label, "must be rw, alns, nXqY (RepAtt with comm NX-QY, e.g. n100q40)"
                          + "".join(f", {k}" for k in registered) + " or a registered controller")
    a_m, a_d, r_m, r_d = parse_gains(gains)
    return {"controller": {"kind": "repatt", "a_m": a_m, "a_d": a_d, "r_m": r_m, "r_d": r_d},
            "comm": {"noise": comm[0], "queue": comm[1]}}


def _load_listed_controllers() -> None:
    """Register the controllers ``$SWARMFORAGE_CONTROLLERS`` lists (a worker, or a command after
    ``--controller``), as reading a ``controller.kind`` does: a label may name one of them."""
    import os

    from ..controllers import ENV, load_controllers_from_env

    if os.environ.get(ENV):
        load_controllers_from_env()


def apply_algorithm(base: SimConfig, label: str, gains: str = BEST_GAINS) -> SimConfig:
    """``base`` with the algorithm's sections replaced (validated again)."""
    return base.replace(**algorithm_overrides(label, gains))


def display_name(label: str) -> str:
    """``rw`` -> ``RW``, ``n100q40`` -> ``N100-Q40``, ``alns`` -> ``ALNS``; other text unchanged."""
    if label in _KIND_LABELS:
        return label.upper()
    comm = _parse_comm_label(label)
    return format_comm(*comm) if comm else label


def algorithm_order(label: str) -> tuple:
    """Sort key: RW, then RepAtt by noise and queue, then ALNS, then anything else by name."""
    if label == "rw":
        return (0, 0.0, 0, "")
    comm = _parse_comm_label(label)
    if comm is not None:
        return (1, comm[0], comm[1], "")
    if label == "alns":
        return (2, 0.0, 0, "")
    return (3, 0.0, 0, label)
