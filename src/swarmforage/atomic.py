"""Atomic file writes: readers see the old file or the whole new one, never half of it.

Every output of the project goes through here: the data is written to a temporary file in
the destination's own folder (so the final ``os.replace`` is a rename on one file system,
atomic on POSIX) and moved onto the destination only once it is complete. If anything fails
— the disk is full, the file-size limit is hit, the folder is read-only, a folder stands at
that path, or the process is interrupted — the temporary file is removed and the old file,
if any, is left untouched.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path
from typing import IO, Callable, Iterator

__all__ = ["atomic_write", "atomic_path", "OutputError"]


class OutputError(OSError):
    """An output file could not be written; the message names the file and the reason (one line)."""

    def __init__(self, path: str | os.PathLike, reason: str):
        self.path = str(path)
        self.reason = reason
        super().__init__(f"cannot write {self.path}: {reason} (nothing was changed there)")


def _reason(exc: BaseException) -> str:
    if isinstance(exc, OSError) and exc.strerror:
        return exc.strerror
    return f"{type(exc).__name__}: {exc}"


def _make_temp(path: Path) -> tuple[int, str]:
    if path.is_dir():
        raise OutputError(path, "a folder is there")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        # keep the suffix last: writers such as matplotlib choose the format by it
        return tempfile.mkstemp(prefix=f".{path.stem}.", suffix=f".tmp{path.suffix}", dir=path.parent)
    except OSError as exc:
        raise OutputError(path, _reason(exc)) from None


def _remove(tmp: str) -> None:
    with contextlib.suppress(OSError):
        os.unlink(tmp)


def _commit(tmp: str, path: Path) -> None:
    try:
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except OSError as exc:
        raise OutputError(path, _reason(exc)) from None


def atomic_write(path: str | os.PathLike, write: Callable[[IO], object], binary: bool = True) -> Path:
    """Call ``write(fh)`` on a temporary file beside ``path``, then ``os.replace`` it onto ``path``.

    The temporary file is removed if anything fails; a failure of the file system raises
    :class:`OutputError` (an ``OSError`` naming the file). The result is readable by others
    (0644), unlike ``mkstemp``'s 0600, so caches and recordings can be shared.
    """
    with atomic_path(path) as tmp:
        with (open(tmp, "wb") if binary else open(tmp, "w", newline="")) as fh:
            write(fh)
    return Path(path)


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """A temporary path beside ``path`` for writers that want a file name (pyarrow, matplotlib, numpy).

    ``with atomic_path("runs.parquet") as tmp: write_table(table, tmp)`` — on a clean exit
    the temporary file is moved onto ``path``; on any exception it is removed and ``path``
    is left as it was. The temporary name keeps ``path``'s suffix.
    """
    path = Path(path)
    fd, tmp = _make_temp(path)
    os.close(fd)
    try:
        yield Path(tmp)
        if not os.path.isfile(tmp) or os.path.islink(tmp):
            raise OutputError(path, "the writer did not produce the file")
        _commit(tmp, path)
    except OSError as exc:
        _remove(tmp)
        if isinstance(exc, OutputError):
            raise
        raise OutputError(path, _reason(exc)) from None
    except BaseException:
        _remove(tmp)
        raise
