"""The ``mlp`` controller's network: its topology, its config section and its weight layout (no numba).

Every robot runs the same fixed-topology network (the compiled evaluation is
:mod:`swarmforage.controllers.mlp`; docs/design.md, "Neuroevolution", gives the whole mapping):

    h = tanh(W_h · [x; 1])            (hidden, ``hidden`` units)
    o = W_o · [h; 1]                  (outputs, linear, :data:`N_OUTPUTS`)

``x`` holds the :data:`N_INPUTS` inputs of :data:`INPUT_FIELDS` — the observation the
environments define (docs/envs.md, ``envs.OBS_FIELDS``; ``deciding`` is always 1 when the
network is asked), squashed to O(1):

==  ==================  ===========================================================
 0  ``d_repulsion``     tanh(ΔI_r / ``di_scale``)
 1  ``d_attraction``    tanh(ΔI_a / ``di_scale``)
 2  ``hears_repulsion`` 1 if some robot broadcasts repulsion this step, else 0
 3  ``hears_attraction`` the same for attraction
 4  ``found``           f / (1 + f), f the targets it sees now
 5  ``target_distance`` d / R to the nearest seen target, R the vision range (0 if none)
 6  ``target_sin``      sin of its bearing (rad, relative to the heading, + = left; 0 if none)
 7  ``target_cos``      cos of its bearing (0 if none)
 8  ``carried``         carried / capacity
 9  ``bumped``          1 if it avoided an obstacle since its last decision, else 0
10  ``nest_distance``   d / (L/2) to the nest centre, L the arena side
11  ``nest_sin``        sin of the nest's bearing
12  ``nest_cos``        cos of the nest's bearing
13  ``rare``            −ln(1 − u) / 4 with u ~ U[0, 1): P(rare > x) = e^(−4x), so a unit can
                        fire with a small per-step probability (``P_b`` = 0.0025 ⇔ x = 1.5)
14  ``noise``           v = 2·u′ − 1, uniform in [−1, 1)
==  ==================  ===========================================================

``u`` and ``u′`` are the run's own draws ``rng.uniform(robot_key, TUMBLE, 0)`` (the one
Random Walk's tumble decision uses) and ``rng.uniform(robot_key, TUMBLE, 1)`` (uniforms, not
a normal draw: two fewer transcendental functions per decision). The outputs
(:data:`OUTPUT_FIELDS`): motion logits ``acquire``, ``nest``, ``drive``, ``turn`` (argmax,
the first on ties), ``angle`` (a turn of π·tanh(o) rad), signal logits ``silent``,
``repulsion``, ``attraction`` (argmax).

Weights are one config field, ``weights``: ``hidden`` rows of ``N_INPUTS + 1`` numbers (the
hidden units: input weights, then bias), then ``N_OUTPUTS`` rows of ``hidden + 1`` (the output
units). :func:`flatten` / :func:`unflatten` convert to and from the flat vector an evolution
strategy searches.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field
from typing import Any, Iterable, Sequence

from ..core.errors import ConfigError

__all__ = ["MLPConfig", "INPUT_FIELDS", "OUTPUT_FIELDS", "MOTIONS", "N_INPUTS", "N_OUTPUTS", "n_weights",
           "flatten", "unflatten", "hand_weights", "RARE_SCALE"]

INPUT_FIELDS = ("d_repulsion", "d_attraction", "hears_repulsion", "hears_attraction", "found", "target_distance",
                "target_sin", "target_cos", "carried", "bumped", "nest_distance", "nest_sin", "nest_cos", "rare",
                "noise")
OUTPUT_FIELDS = ("acquire", "nest", "drive", "turn", "angle", "silent", "repulsion", "attraction")
#: the motion choices, in the order of their output logits (indices 0-3)
MOTIONS = ("acquire", "nest", "drive", "turn")
N_INPUTS = len(INPUT_FIELDS)
N_OUTPUTS = len(OUTPUT_FIELDS)
ANGLE_OUT = 4  # index of the turn-angle output
SIGNAL_OUT = 5  # first of the three signal logits
RARE_SCALE = 4.0  # rare = -ln(1 - u) / RARE_SCALE
MAX_HIDDEN = 64
#: the marker of config.added_field (config.ADDED; config imports this module, so it is spelled here):
#: a field added after keys existed, left out of the key while it equals its default
_ADDED = {"swarmforage_added": True}


def n_weights(hidden: int) -> int:
    """Number of weights (biases included) of the network with ``hidden`` hidden units."""
    return hidden * (N_INPUTS + 1) + N_OUTPUTS * (hidden + 1)


def flatten(weights: Sequence[Sequence[float]]) -> list[float]:
    """The rows of ``weights`` (the config layout) as one flat list, row after row."""
    return [float(w) for row in weights for w in row]


def unflatten(vector: Iterable[float], hidden: int) -> tuple[tuple[float, ...], ...]:
    """The config layout (``hidden`` rows of ``N_INPUTS + 1``, then ``N_OUTPUTS`` rows of ``hidden + 1``) of a flat vector."""
    vector = [float(v) for v in vector]
    if len(vector) != n_weights(hidden):
        raise ConfigError("controller.weights", f"{len(vector)} numbers",
                          f"must hold {n_weights(hidden)} for hidden = {hidden}")
    rows = []
    at = 0
    for width in [N_INPUTS + 1] * hidden + [hidden + 1] * N_OUTPUTS:
        rows.append(tuple(vector[at:at + width]))
        at += width
    return tuple(rows)


def hand_weights(hidden: int = 4) -> tuple[tuple[float, ...], ...]:
    """A hand-set network that forages like Random Walk: the default ``weights``.

    Hidden unit 0 ≈ "full" (tanh(20·carried/capacity − 19)), 1 ≈ "sees a target"
    (tanh(20·found/(1+found) − 5)), 2 ≈ "rare event" (tanh(20·rare − 29.45); the turn logit
    2·h2 − 1 is > 0 for rare > 1.5, probability e^−6 ≈ 0.0025 per step, Random Walk's
    ``P_b``), 3 = tanh(2·v). Motion logits: nest = 4·h0, acquire = 2·h1 − 2·h0, turn = 2·h2 − 1,
    drive = 0 (so: full → nest; a target seen → acquire; else a rare turn of
    π·tanh(2·tanh(2·v)) rad, else drive); signal: silent (its logit 1, the others 0).
    """
    if hidden < 4:
        raise ConfigError("controller.hidden", hidden, "the hand-set network needs at least 4 hidden units")
    idx = {name: q for q, name in enumerate(INPUT_FIELDS)}
    rows = [[0.0] * (N_INPUTS + 1) for _ in range(hidden)]
    rows[0][idx["carried"]], rows[0][N_INPUTS] = 20.0, -19.0
    rows[1][idx["found"]], rows[1][N_INPUTS] = 20.0, -5.0
    rows[2][idx["rare"]], rows[2][N_INPUTS] = 20.0, -29.45
    out = [[0.0] * (hidden + 1) for _ in range(N_OUTPUTS)]
    out[0][0], out[0][1] = -2.0, 2.0  # acquire
    out[1][0] = 4.0  # nest
    out[3][2], out[3][hidden] = 2.0, -1.0  # turn
    rows[3][idx["noise"]] = 2.0
    out[ANGLE_OUT][3] = 2.0
    out[SIGNAL_OUT][hidden] = 1.0  # silent
    return tuple(tuple(r) for r in rows + out)


def _check_scale(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value) or value <= 0:
        raise ConfigError(f"controller.{name}", value, "must be a finite number > 0")
    return float(value)


@dataclass(frozen=True)
class MLPConfig:
    """The ``controller`` section of the ``mlp`` controller (module docstring: the network).

    ``hidden`` hidden tanh units (1 … 64); ``weights`` the rows of the network (module
    docstring; empty: :func:`hand_weights`, or all zeros below 4 hidden units); ``di_scale``
    the ΔI that maps to tanh(1) (the same units as ΔI, SPEC §4); ``decide_every`` the control
    period k in decisions (an integer ≥ 1): a robot evaluates its network at every k-th of its
    decisions and holds its last choice in between (a held ``turn`` drives straight on, the
    turn having been made; the signal is held). 1, the default, evaluates it at every decision.
    """

    kind: str = "mlp"
    hidden: int = 4
    weights: tuple = ()
    di_scale: float = 1.0
    decide_every: int = field(default=1, metadata=_ADDED)

    def __post_init__(self):
        if isinstance(self.hidden, bool) or not isinstance(self.hidden, numbers.Integral) \
                or not 1 <= self.hidden <= MAX_HIDDEN:
            raise ConfigError("controller.hidden", self.hidden, f"must be an integer in [1, {MAX_HIDDEN}]")
        object.__setattr__(self, "hidden", int(self.hidden))
        object.__setattr__(self, "di_scale", _check_scale("di_scale", self.di_scale))
        if isinstance(self.decide_every, bool) or not isinstance(self.decide_every, numbers.Integral) \
                or self.decide_every < 1:
            raise ConfigError("controller.decide_every", self.decide_every, "must be an integer >= 1 (decisions)")
        object.__setattr__(self, "decide_every", int(self.decide_every))
        h = self.hidden
        widths = [N_INPUTS + 1] * h + [h + 1] * N_OUTPUTS
        rows = self.weights
        if isinstance(rows, Sequence) and not isinstance(rows, str) and len(rows) == 0:
            rows = hand_weights(h) if h >= 4 else tuple((0.0,) * w for w in widths)
        if isinstance(rows, (str, bytes)) or not isinstance(rows, Sequence) or len(rows) != len(widths):
            got = f"{len(rows)} rows" if isinstance(rows, Sequence) and not isinstance(rows, str) else rows
            raise ConfigError("controller.weights", got,
                              f"must be {len(widths)} rows for hidden = {h}: {h} of {N_INPUTS + 1} numbers "
                              f"(hidden units), then {N_OUTPUTS} of {h + 1} (outputs)")
        out = []
        for r, (row, width) in enumerate(zip(rows, widths)):
            if isinstance(row, (str, bytes)) or not isinstance(row, Sequence) or len(row) != width:
                got = f"{len(row)} numbers" if isinstance(row, Sequence) and not isinstance(row, str) else row
                raise ConfigError(f"controller.weights[{r}]", got,
                                  f"must be {width} numbers ({'hidden' if r < h else 'output'} unit row)")
            for w in row:
                if isinstance(w, bool) or not isinstance(w, numbers.Real) or not math.isfinite(w):
                    raise ConfigError(f"controller.weights[{r}]", w, "must be finite numbers")
            out.append(tuple(float(w) for w in row))
        object.__setattr__(self, "weights", tuple(out))
