"""Loading a user's object from ``"path/to/file.py:NAME"`` or ``"package.module:NAME"``, or a whole file or module.

A file is imported under a module name fixed by its resolved path (the same in every process,
which numba's cache needs for compiled closures), at most once per process.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import sys
from pathlib import Path
from types import ModuleType

from .errors import ConfigError

__all__ = ["load_spec", "load_module", "loaded_file"]

_FILES: dict[str, Path] = {}  # module name -> the file it was loaded from by path, in this process


def loaded_file(module_name: str) -> Path | None:
    """The file the module ``module_name`` was loaded from by :func:`load_module`, or ``None``
    (an importable module: another process imports it by its name)."""
    return _FILES.get(module_name)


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
    sys.modules[module_name] = module
    _FILES[module_name] = path  # known before its code runs: it may register a controller at import
    try:
        file_spec.loader.exec_module(module)
    except Exception as exc:
        del sys.modules[module_name], _FILES[module_name]
        raise ConfigError(field, given, f"importing it failed at {_where_in(exc, path)}: "
                                        f"{type(exc).__name__}: {exc}") from exc
    _pickle_by_value(module)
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
