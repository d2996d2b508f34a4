"""Progress bars in one place, on ``tqdm`` (``tqdm.auto``: a widget in Jupyter, text elsewhere).

Every long piece of work reports counts, rate and ETA through :func:`bar`. The first ETA of
a fresh process would include numba's one-off compilation, so callers that know the kernel
is not compiled yet say so with :func:`compiling_note` instead of a misleading estimate.
"""

from __future__ import annotations

import sys
from typing import Any

__all__ = ["bar", "compiling_note"]


def bar(total: int, desc: str, unit: str = "run", initial: int = 0, disable: bool = False, **kwargs: Any):
    """A ``tqdm.auto`` bar on stderr: ``desc: done/total [elapsed<ETA, rate unit/s]``."""
    from tqdm.auto import tqdm

    return tqdm(total=total, desc=desc, unit=unit, initial=initial, disable=disable, file=sys.stderr,
                dynamic_ncols=True, smoothing=0.1, **kwargs)


def compiling_note(stream=None) -> None:
    """Say what the first seconds of a fresh process are spent on."""
    print("compiling the kernel (first use, ~10 s)", file=stream or sys.stderr, flush=True)
