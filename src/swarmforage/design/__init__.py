"""Automatic design of controllers: search spaces, the tuning objective, racing (docs/design.md).

- :mod:`.space` — :class:`Categorical`, :class:`Integer`, :class:`Real` dimensions and
  :func:`check_space`;
- :mod:`.objective` — :class:`Objective`: a candidate's metric on instances × repetitions
  through the ledger, with common random numbers and normalisation by a reference;
- :mod:`.racing` — iterated racing (irace's method); :mod:`.tpe` — Optuna TPE with pruning;
- :mod:`.tuner` — :func:`tune` and :class:`TuneResult` (search, then validation on fresh seeds);
- :mod:`.figures` — candidates alive vs runs spent; the elites' per-instance scores.
"""

from .objective import Objective
from .space import Categorical, Integer, Real, check_space
from .tuner import TuneResult, tune

__all__ = ["Categorical", "Integer", "Real", "check_space", "Objective", "tune", "TuneResult"]
