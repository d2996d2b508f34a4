"""The decorator of every function of the simulation kernel: numba, cached, no reference counting.

numba's runtime (NRT) counts references to each array a compiled function holds: an atomic
increment and decrement each time an array is bound to a variable, passed to a function or
read from a tuple. In the kernel that was one fifth of the run time (measured with
``perf``: ``NRT_incref``/``NRT_decref`` at 20 % of the samples of the standard scenario).
The kernel never allocates, returns or keeps an array: every array it touches belongs to the
state and parameter tuples that the Python caller holds for the whole call. So it is
compiled without the runtime (numba's ``_nrt=False`` flag), which removes the counting and
leaves every result bit for bit the same. A kernel function therefore must not create
arrays (``np.empty``, ``np.zeros``, array expressions); numba refuses to compile one that does.

Stable identities. The engine is compiled per controller by a factory whose functions close
over the controller's compiled functions (:mod:`swarmforage.engine.kernel`). numba's disk
cache keys a closure by the pickled contents of its cells, and a dispatcher pickles with an
identity that is random per process (``uuid4``), so a closure over dispatchers would miss
the cache in every new process. :func:`stable_dispatcher` gives a dispatcher an identity
derived from its module, name and source instead, which every process computes alike;
:func:`kernel_jit` does it for every kernel function.
"""

from __future__ import annotations

import hashlib
import inspect
from functools import cached_property

from numba import njit

__all__ = ["kernel_jit", "stable_dispatcher", "digest", "code_identity", "source_identity", "CompiledIdentities",
           "python_function", "is_compiled", "stable_identity"]


def _source_hash(fn) -> str:
    """16 hex digits of the SHA-256 of ``fn``'s source (of its bytecode when there is no source)."""
    try:
        src = inspect.getsource(fn)
    except (OSError, TypeError):
        src = fn.__code__.co_code.hex()
    return hashlib.sha256(src.encode()).hexdigest()[:16]


def stable_dispatcher(dispatcher, label: str | None = None):
    """Give ``dispatcher`` a process-independent identity (from ``label`` or its module, name and source).

    With ``NUMBA_DISABLE_JIT=1`` numba's decorators return the plain Python function: it keeps
    that identity as an attribute instead (:func:`stable_identity`), so everything runs, slowly,
    under a Python debugger.
    """
    fn = python_function(dispatcher)
    if label is None:
        label = f"{fn.__module__}.{fn.__qualname__}:{_source_hash(fn)}"
    if not hasattr(dispatcher, "_set_uuid"):  # NUMBA_DISABLE_JIT: a plain function
        if getattr(dispatcher, _LABEL, None) is None:
            setattr(dispatcher, _LABEL, "swarmforage:" + label)
        return dispatcher
    if getattr(dispatcher, "_MemoMixin__uuid", None) is None:
        dispatcher._set_uuid("swarmforage:" + label)
    return dispatcher


_LABEL = "_swarmforage_label"  # the stable identity of a kernel function that numba left uncompiled


def python_function(compiled):
    """The Python function of a compiled function (itself under ``NUMBA_DISABLE_JIT=1``)."""
    return getattr(compiled, "py_func", compiled)


def is_compiled(obj) -> bool:
    """Whether ``obj`` is a compiled function: a numba dispatcher, or a :func:`kernel_jit` function
    that numba left as Python (``NUMBA_DISABLE_JIT=1``)."""
    from numba.core.dispatcher import Dispatcher

    return isinstance(obj, Dispatcher) or getattr(obj, _LABEL, None) is not None


def stable_identity(compiled) -> str:
    """The process-independent identity :func:`stable_dispatcher` gave ``compiled``."""
    return str(getattr(compiled, "_uuid", None) or getattr(compiled, _LABEL))


def digest(text: str) -> str:
    """16 hex digits of ``sha256(text)``: a short identity."""
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def code_identity(*dispatchers) -> str:
    """The identity of compiled code: of each of ``dispatchers`` and, recursively, of every
    compiled function it names as a global or holds in a closure (its helpers), each by its
    stable identity (module, name and source: :func:`stable_dispatcher`) and the values of the
    module-level constants it reads (numba freezes them into the compiled code: an edited
    ``P_TURN = 0.1`` is other code, though no function's source changed).

    Two equal ones compile alike, so an engine is built per code identity: a plug-in whose
    helper was edited (a notebook cell run again) gets a new engine. Remembered on each
    dispatcher, which itself never recompiles against a redefined helper.
    """
    return digest("|".join(_deep_identity(d) for d in dispatchers))


def source_identity(*dispatchers) -> str:
    """The identity of what compiled code computes: like :func:`code_identity`, over the same
    functions and helpers, but of each one's name and source only, not the module it was
    defined in. The same file loaded from another folder (whose module name follows its path)
    has the same one; an edit to the source of any of the functions, or to a module-level
    constant one of them reads (:func:`code_identity`), has another. What the
    results ledger records of a plug-in (:meth:`swarmforage.plugins.Plugins.identities`)."""
    return digest("|".join(digest("|".join(sorted(_with_constants(f"{python_function(d).__qualname__}:"
                                                                   f"{_source_hash(python_function(d))}",
                                                                   python_function(d))
                                                     for d in _compiled_helpers(d0))))
                           for d0 in dispatchers))


class CompiledIdentities:
    """The two identities of a frozen record of compiled functions (a controller, a noise form,
    a detector model), from its ``_identity(of)``, which applies ``of`` to its functions:

    - ``identity``: by :func:`code_identity`; the key its engine is compiled under.
    - ``source_identity``: by :func:`source_identity`; what the results ledger records.

    Remembered per record (the functions of a frozen record never change).
    """

    def _identity(self, of) -> str:
        raise NotImplementedError

    @cached_property
    def identity(self) -> str:
        return self._identity(code_identity)

    @cached_property
    def source_identity(self) -> str:
        return self._identity(source_identity)


def _names(fn) -> list[str]:
    """The global and attribute names ``fn``'s code reads, and those of the code objects nested in it."""
    codes, names = [fn.__code__], []
    while codes:
        code = codes.pop()
        names += code.co_names
        codes += [c for c in code.co_consts if inspect.iscode(c)]
    return names


def _references(fn) -> list[tuple[str, object]]:
    """``(name, value)`` of each global ``fn`` names (resolved in its module) and each closure cell it holds."""
    refs = [(n, fn.__globals__[n]) for n in dict.fromkeys(_names(fn)) if n in fn.__globals__]
    for k, cell in enumerate(fn.__closure__ or ()):
        try:
            refs.append((f"<cell {k}>", cell.cell_contents))
        except ValueError:  # an empty cell
            pass
    return refs


def _compiled_helpers(dispatcher) -> list:
    """``dispatcher`` and every compiled function it reaches, recursively, as a global name or a closure cell."""
    seen: set[int] = set()
    found = []
    stack = [dispatcher]
    while stack:
        d = stack.pop()
        if id(d) in seen:
            continue
        seen.add(id(d))
        found.append(d)
        stack += [r for _, r in _references(python_function(d)) if is_compiled(r)]
    return found


def _value_text(value) -> str | None:
    """A text that changes when ``value`` does, for the constants numba freezes into compiled code
    (numbers, strings, ``None``, NumPy scalars and arrays, tuples of those); ``None`` for anything
    else (a module, a function, a class: code, identified by its own identity or not at all)."""
    import numpy as np

    if value is None or isinstance(value, (bool, int, float, complex, str, bytes, np.generic)):
        return repr(value) if not isinstance(value, np.generic) else f"{value.dtype}:{value!r}"
    if isinstance(value, np.ndarray):
        return f"array {value.dtype} {value.shape} {hashlib.sha256(np.ascontiguousarray(value).tobytes()).hexdigest()}"
    if isinstance(value, tuple):
        parts = [_value_text(v) for v in value]
        return None if any(p is None for p in parts) else f"({', '.join(parts)},)"  # type: ignore[arg-type]
    return None


def _constants(fn) -> str:
    """The values of the module-level constants (and closure values) ``fn`` reads, as one text:
    ``""`` when it reads none (so the identity of such a function is as before)."""
    texts = [f"{name}={text}" for name, value in _references(fn) if (text := _value_text(value)) is not None]
    return digest(";".join(texts)) if texts else ""


def _with_constants(text: str, fn) -> str:
    constants = _constants(fn)
    return f"{text}+{constants}" if constants else text


def _deep_identity(dispatcher) -> str:
    known = getattr(dispatcher, "_swarmforage_code_identity", None)
    if known is not None:
        return known
    identity = digest("|".join(sorted(_with_constants(stable_identity(d), python_function(d))
                                      for d in _compiled_helpers(dispatcher))))
    dispatcher._swarmforage_code_identity = identity
    return identity


def kernel_jit(fn=None, *, label: str | None = None, **options):
    """``numba.njit(cache=True, _nrt=False, **options)``, usable bare or with options, with a stable identity."""
    # _nrt is a private numba flag (module docstring) that numba's type hints do not list
    decorate = njit(cache=True, _nrt=False, **options)  # type: ignore[call-overload]

    def wrap(f):
        return stable_dispatcher(decorate(f), label)

    return wrap if fn is None else wrap(fn)
