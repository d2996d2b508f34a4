"""Automatic design of controllers: search spaces, the tuning objective, racing (docs/design.md).

- :mod:`.space` — :class:`Categorical`, :class:`Integer`, :class:`Real` dimensions and
  :func:`check_space`;
- :mod:`.objective` — :class:`Objective`: a candidate's metric on instances × repetitions
  through the ledger, with common random numbers and normalisation by a reference.
"""

from .objective import Objective
from .space import Categorical, Integer, Real, check_space

__all__ = ["Categorical", "Integer", "Real", "check_space", "Objective"]
