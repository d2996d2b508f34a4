"""The decorator of every function of the simulation kernel: numba, cached, no reference counting.

numba's runtime (NRT) counts references to each array a compiled function holds: an atomic
increment and decrement each time an array is bound to a variable, passed to a function or
read from a tuple. In the kernel that was one fifth of the run time (measured with
``perf``: ``NRT_incref``/``NRT_decref`` at 20 % of the samples of the standard scenario).
The kernel never allocates, returns or keeps an array: every array it touches belongs to the
``State`` and ``Params`` tuples that the Python caller holds for the whole call. So it is
compiled without the runtime (numba's ``_nrt=False`` flag), which removes the counting and
leaves every result bit for bit the same. A kernel function therefore must not create
arrays (``np.empty``, ``np.zeros``, array expressions); numba refuses to compile one that does.
"""

from __future__ import annotations

from numba import njit

__all__ = ["kernel_jit"]


def kernel_jit(fn=None, **options):
    """``numba.njit(cache=True, _nrt=False, **options)``, usable bare or with options."""
    decorate = njit(cache=True, _nrt=False, **options)
    return decorate if fn is None else decorate(fn)
