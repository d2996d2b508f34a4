"""Loading a user's object from ``"path/to/file.py:NAME"`` or ``"package.module:NAME"``, or a whole file or module.

A file is imported under a module name fixed by its resolved path (the same in every process,
which numba's cache needs for compiled closures), at most once per process.

Such a module cannot be imported by name in another process, so its functions and classes
pickle by value (:func:`_pickle_by_value`). cloudpickle gives a class pickled by value a
tracker id, and a process that unpickles the same id twice gets one class; the id is random
per process (``uuid4``) unless set. numba's disk cache pickles each entry's signature, which
names the plug-in's record classes (a controller's ``NamedTuple`` params and state): with
random ids, every later process read them back as new classes, matched no entry, compiled
again and appended one more (issue 22: 17–20 s per process, one cache file more each time).
:func:`_stable_class_ids` gives each class of the file an id from its module name (its
path), qualified name and the file's content, the same in every process and worker.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import sys
from pathlib import Path
from types import ModuleType

from .errors import ConfigError

__all__ = ["load_spec", "load_module", "loaded_file", "loaded_file_identity", "load_file_if_unchanged"]

_FILES: dict[str, Path] = {}  # module name -> the file it was loaded from by path, in this process
_DIGESTS: dict[str, str] = {}  # module name -> the SHA-256 of that file's content when it was loaded


def loaded_file(module_name: str) -> Path | None:
    """The file the module ``module_name`` was loaded from by :func:`load_module`, or ``None``
    (an importable module: another process imports it by its name)."""
    return _FILES.get(module_name)


def loaded_file_identity(module_name: str) -> tuple[str, str, str] | None:
    """``(module name, file path, SHA-256 of the content it was loaded with)`` of a module loaded
    by path by :func:`load_module`, or ``None``: what another process needs to load the very same
    code (:func:`load_file_if_unchanged`)."""
    path = _FILES.get(module_name)
    return None if path is None or module_name not in _DIGESTS else (module_name, str(path), _DIGESTS[module_name])


def load_file_if_unchanged(module_name: str, path: str, content_digest: str) -> ModuleType | None:
    """The module ``module_name`` loaded from ``path`` as :func:`load_module` loads it, if the
    file still holds the content of SHA-256 ``content_digest``; else (edited, gone, failing, or
    a name that is not this file's) ``None``.

    A sweep's worker uses it to run a plug-in from its own file rather than from the copy by
    value it was sent: the code is the same, and numba's disk cache matches only the former
    (the pickled copy of a function differs from the original in pickle's memo, and numba keys
    a compiled closure by those bytes).
    """
    file = Path(path)
    module = sys.modules.get(module_name)
    if module is not None:
        return module if _DIGESTS.get(module_name) == content_digest else None
    try:
        if hashlib.sha256(file.read_bytes()).hexdigest() != content_digest:
            return None
    except OSError:
        return None
    suffix = f"_{file.stem}_{hashlib.sha256(str(file).encode()).hexdigest()[:12]}"
    if not module_name.endswith(suffix):
        return None
    try:
        return load_module(str(file), "plug-in", module_name[:-len(suffix)])[0]
    except ConfigError:
        return None


def load_spec(spec: str, field: str, prefix: str) -> tuple[ModuleType, str, Path | None, bool]:
    """``(module, NAME, file path or None, newly imported)`` of ``spec``; a bad spec is a :class:`ConfigError` on ``field``."""
    if not isinstance(spec, str) or ":" not in spec:
        raise ConfigError(field, spec, "must be path/to/file.py:NAME or package.module:NAME")
    where, _, name = spec.rpartition(":")
    module, path, new = load_module(where, field, prefix, spec)
    return module, name, path, new


def load_module(where: str, field: str, prefix: str, given: str | None = None) -> tuple[ModuleType, Path | None, bool]:
    """``(module, file path or None, newly imported)`` of ``"path/to/file.py"`` or ``"package.module"``.

    A bad one is a :class:`ConfigError` on ``field`` that shows ``given`` (default ``where``).
    """
    given = where if given is None else given
    if not where.endswith(".py"):
        try:
            return importlib.import_module(where), None, False
        except ImportError as exc:
            raise ConfigError(field, given, f"cannot import {where} ({exc})") from None
    path = Path(where).expanduser().resolve()
    if not path.is_file():
        raise ConfigError(field, given, f"no such file: {path}")
    module_name = f"{prefix}_{path.stem}_{hashlib.sha256(str(path).encode()).hexdigest()[:12]}"
    module = sys.modules.get(module_name)
    if module is not None:
        return module, path, False
    file_spec = importlib.util.spec_from_file_location(module_name, path)
    if file_spec is None or file_spec.loader is None:
        raise ConfigError(field, given, f"{path} cannot be imported as a Python module")
    module = importlib.util.module_from_spec(file_spec)
    content = path.read_bytes()
    sys.modules[module_name] = module
    _FILES[module_name] = path  # known before its code runs: it may register a controller at import
    _DIGESTS[module_name] = hashlib.sha256(content).hexdigest()
    try:
        file_spec.loader.exec_module(module)
    except Exception as exc:
        del sys.modules[module_name], _FILES[module_name], _DIGESTS[module_name]
        raise ConfigError(field, given, f"importing it failed at {_where_in(exc, path)}: "
                                        f"{type(exc).__name__}: {exc}") from exc
    _pickle_by_value(module)
    _stable_class_ids(module, _DIGESTS[module_name])
    return module, path, True


def _where_in(exc: Exception, path: Path) -> str:
    """``path:line`` of the deepest frame of ``exc`` in the user's file (a syntax error's own line)."""
    import traceback

    if isinstance(exc, SyntaxError) and exc.lineno is not None:
        return f"{path}:{exc.lineno}"
    frames = [f for f in traceback.extract_tb(exc.__traceback__) if Path(f.filename) == path]
    return f"{path}:{frames[-1].lineno}" if frames else str(path)


def _pickle_by_value(module: ModuleType) -> None:
    """Pickle the file's functions by value (worker processes cannot import it by its name):
    with cloudpickle for plain functions and classes, and with numba's own copy of it for the
    Python source of compiled functions."""
    import cloudpickle
    from numba import cloudpickle as numba_cloudpickle

    cloudpickle.register_pickle_by_value(module)
    numba_cloudpickle.register_pickle_by_value(module)


def _classes_of(module: ModuleType) -> list[type]:
    """The classes defined in ``module`` (at its top level and nested in those), each once."""
    found: list[type] = []
    stack = [v for v in vars(module).values() if isinstance(v, type)]
    while stack:
        cls = stack.pop()
        if cls.__module__ != module.__name__ or any(cls is c for c in found):
            continue
        found.append(cls)
        stack += [v for v in vars(cls).values() if isinstance(v, type)]
    return found


def _stable_class_ids(module: ModuleType, content_digest: str) -> None:
    """Set the cloudpickle tracker id of each class of ``module`` (loaded from a file whose
    content has SHA-256 ``content_digest``) to
    ``swarmforage:<module name>.<qualified name>:<16 hex digits of content_digest>``, in
    cloudpickle and in numba's copy of it (which pickles the disk cache's index).

    A process that unpickles that id (a cache index, a sweep's plug-ins in a worker) then gets
    this very class, so a cached signature naming it matches; an edited file has other ids.
    cloudpickle has no public call for this: its two tracker dictionaries are set directly,
    under its lock, as its own ``_get_or_create_tracker_id`` does.
    """
    import cloudpickle
    from numba.cloudpickle import cloudpickle as numba_cloudpickle_impl

    cloudpickle_impl = cloudpickle.cloudpickle  # the implementation module, which holds the trackers

    content = content_digest[:16]
    for cls in _classes_of(module):
        tracker_id = f"swarmforage:{module.__name__}.{cls.__qualname__}:{content}"
        for impl in (cloudpickle_impl, numba_cloudpickle_impl):
            with impl._DYNAMIC_CLASS_TRACKER_LOCK:
                impl._DYNAMIC_CLASS_TRACKER_BY_CLASS[cls] = tracker_id
                impl._DYNAMIC_CLASS_TRACKER_BY_ID[tracker_id] = cls
