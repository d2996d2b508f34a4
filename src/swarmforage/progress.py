"""Progress bars in one place, on ``tqdm`` (``tqdm.auto``: a widget in Jupyter, text elsewhere).

Every long piece of work — ``run``, ``plan``, the experiment sweeps (``experiment``,
``reproduce``, ``demo``, :func:`swarmforage.sweep`) and ``animate`` — reports through
:func:`bar`, one format for all::

    animate run.gif: 120/400 frames |######          | 31.50 frames/s, ETA 00:09, <note>

How often it writes depends on where it writes (see ``docs/progress.md``):

* a terminal (or a Jupyter widget): the line is redrawn in place at most 10 times a second;
* anything else (a CI log, a pipe, a file): one plain line (no carriage returns) when the
  work starts, then at most one every :data:`LOG_INTERVAL` seconds, and always the final line
  when the bar closes — a log shows that the work is alive without being flooded.

The first ETA of a fresh process would include numba's one-off compilation, so callers
check :func:`needs_compiling` first, say so with :func:`compiling_note` and start their bar
only once the compiled kernel runs (the rate and ETA then measure the work, not the compiler).
"""

from __future__ import annotations

import os
import sys
import time
from typing import IO, Any

__all__ = ["LOG_INTERVAL", "COMPILING", "bar", "advance", "SweepBar", "compiling_note", "needs_compiling"]

#: seconds between two lines of a bar that does not write to a terminal
LOG_INTERVAL = 10.0
#: what a fresh process says while numba compiles the kernel
COMPILING = "compiling the kernel (first use, ~10 s)"

_FORMAT = "{desc}: {n_fmt}/{total_fmt}{unit} |{bar:16}| {rate_fmt}, ETA {remaining}{postfix}"


class _Lines:
    """A text stream for tqdm that turns its carriage-return redraws into whole lines.

    tqdm redraws with ``"\\r" + line + padding``; into a log that would be one endless line.
    Each redraw becomes ``line + "\\n"`` instead (trailing padding dropped), a redraw that
    repeats the line before it is left out, and tqdm's closing newline is dropped because the
    last line already ended.
    """

    def __init__(self, stream: IO[str]):
        self._stream = stream
        self._ended = True
        self._last = ""

    def write(self, text: str) -> int:
        line = text.replace("\r", "").rstrip()
        if line:
            if line != self._last:
                self._stream.write(line + "\n")
                self._last = line
            self._ended = True
        elif "\n" in text and not self._ended:
            self._stream.write("\n")
        return len(text)

    def flush(self) -> None:
        self._stream.flush()


def _is_terminal(stream: IO[str]) -> bool:
    """A terminal that tqdm can redraw in: a tty with a known width (a pseudo-terminal of width 0 is not)."""
    isatty = getattr(stream, "isatty", None)
    try:
        if isatty is None or not isatty():
            return False
        return os.get_terminal_size(stream.fileno()).columns > 0
    except (ValueError, OSError):  # a closed stream, or no size to be had
        return False


def _in_notebook(tqdm_class: type) -> bool:
    """Whether ``tqdm.auto`` chose the Jupyter widget (it ignores ``file``).

    ``tqdm.auto`` imports ``tqdm.notebook`` only when it picks it; importing it here would
    pull in IPython (a quarter of a second) for nothing.
    """
    notebook = sys.modules.get("tqdm.notebook")
    return notebook is not None and issubclass(tqdm_class, notebook.tqdm)


def bar(total: int, desc: str, unit: str = "runs", initial: int = 0, disable: bool = False,
        stream: IO[str] | None = None, **kwargs: Any) -> Any:
    """A ``tqdm.auto`` bar: ``desc: done/total unit |####| rate unit/s, ETA mm:ss, postfix``.

    Parameters
    ----------
    total : how many units the work has.
    desc : what is being done (e.g. the experiment's name).
    unit : the plural noun of a unit (``"runs"``, ``"frames"``, ``"iterations"``).
    initial : units already done before this bar started (not counted in the rate).
    disable : no output at all (e.g. ``--quiet`` or ``--json``).
    stream : where the text goes (default ``sys.stderr``); a terminal is redrawn in place,
        anything else gets whole lines at most every :data:`LOG_INTERVAL` s (module docstring).
    kwargs : passed to ``tqdm``.
    """
    from tqdm.auto import tqdm

    out = stream if stream is not None else sys.stderr
    notebook = _in_notebook(tqdm)
    live = notebook or _is_terminal(out)
    fmt = _FORMAT.replace("{bar:16}", "{bar}") if notebook else _FORMAT  # the widget draws its own bar at "{bar}"
    options: dict[str, Any] = dict(
        total=total, desc=desc, unit=" " + unit, initial=initial, disable=disable, bar_format=fmt,
        file=out if live else _Lines(out), dynamic_ncols=live, smoothing=0.1,
        miniters=0,  # static: every update is weighed against mininterval alone, so a slow count still shows
        mininterval=0.1 if live else LOG_INTERVAL)
    options.update(kwargs)
    return tqdm(**options)


def advance(progress_bar: Any, n: int, note: str | None = None) -> None:
    """Move ``progress_bar`` to ``n`` done, with ``note`` after the ETA; writes only as often as the bar allows.

    ``tqdm.refresh`` would write every time; ``update`` honours ``mininterval``, which keeps
    a log from flooding.
    """
    if note is not None:
        progress_bar.set_postfix_str(note, refresh=False)
    progress_bar.update(n - progress_bar.n)


def compiling_note(stream: IO[str] | None = None) -> None:
    """Say what the first seconds of a fresh process are spent on (:data:`COMPILING`)."""
    print(COMPILING, file=stream or sys.stderr, flush=True)


def needs_compiling(dispatcher: Any) -> bool:
    """Whether the first call of the numba ``dispatcher`` will compile it (seconds) rather than load it.

    True when no signature has been compiled in this process *and* numba's on-disk cache
    holds no fresh index for the function (missing, from another numba version, or older
    than the source file). A fresh index whose entries are for other argument types still
    counts as cached: a rare miss that costs one wrong silence, never a wrong note. False for
    anything that is not a caching numba dispatcher.
    """
    if getattr(dispatcher, "signatures", None):
        return False
    cache_file = getattr(getattr(dispatcher, "_cache", None), "_cache_file", None)  # numba's Cache (cache=True)
    load_index = getattr(cache_file, "_load_index", None)
    if load_index is None:
        return False
    index_path = getattr(cache_file, "_index_path", None)
    if index_path is not None and not os.path.exists(index_path):
        return True
    try:
        return not load_index()
    except Exception:  # an unreadable index: numba will recompile, and so say we
        return True


class SweepBar:
    """A sweep's progress as a :func:`~swarmforage.progress.bar` on stderr::

        foraging: 120/400 runs |####            | 2.10 runs/s, ETA 02:13, 40 already stored, 1 failed

    Called with the sweep's :class:`~swarmforage.experiments.sweep.Progress` (``progress=`` of
    :func:`~swarmforage.experiments.sweep.run_sweep`). Runs found in
    the store are the bar's starting count, not part of its rate; the bar's clock follows
    the sweep's (which starts once the workers are ready), so rate and ETA leave out the
    workers' start and kernel compilation.
    """

    def __init__(self, stream: IO[str] | None = None):
        self.stream = stream
        self._bar: Any = None
        self._for: tuple[str, int] = ("", 0)  # the (experiment, total) the bar shows

    def __call__(self, p: Any) -> None:
        if self._bar is not None and self._for != (p.experiment, p.total):  # the next sweep of `reproduce`
            self.close()
        if self._bar is None:
            self._for = (p.experiment, p.total)
            self._bar = bar(p.total, p.experiment, unit="runs", initial=p.reused, stream=self.stream,
                            smoothing=0,  # the average over the sweep: runs finish in bursts of a chunk
                            postfix=self._note(p))
        if p.elapsed > 0:  # tqdm's clock is time.time; a bar never drawn since its start would not draw its end
            self._bar.start_t = time.time() - p.elapsed
            self._bar.last_print_t = max(self._bar.last_print_t, self._bar.start_t)
        advance(self._bar, p.done + p.failed, self._note(p))
        if p.done + p.failed >= p.total:
            self.close()

    @staticmethod
    def _note(p: Any) -> str:
        return f"{p.reused} already stored" + (f", {p.failed} failed" if p.failed else "")

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None
