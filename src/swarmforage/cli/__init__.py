"""The ``swarmforage`` command: parse, call the API, print.

Each command group lives in its own module under ``swarmforage.cli`` and exposes
``register(subparsers)``; this module only assembles them and turns failures into one line
on stderr, never a traceback (docs/reliability.md):

======================================  =====  ==========================================
what happened                           exit   message
======================================  =====  ==========================================
bad input (``ConfigError``, usage)      2      ``swarmforage CMD: error: FIELD = VALUE: …``
an output could not be written          1      ``swarmforage CMD: error: cannot write …``
the executor cannot go on (no worker)   1      ``… stopped with N of M runs stored …``
a ledger that is not SQLite / damaged   2      ``swarmforage CMD: error: … is damaged …``
Ctrl-C                                  130    ``swarmforage CMD: interrupted``
SIGTERM (treated like Ctrl-C)           143    ``swarmforage CMD: terminated``
closed output pipe (``| head``)         0      nothing
======================================  =====  ==========================================
"""

from __future__ import annotations

import argparse
import importlib
import os
import re
import signal
import sqlite3
import sys

from ..config import ConfigError
from ..executors import ExecutorError
from ..version import code_version

#: Modules that contribute commands, in the order ``--help`` lists them.
COMMAND_MODULES = (
    "run",  # run, worlds, show-config, bench
    "experiments",  # experiment, table, plot, export, reproduce, demo
    "modelling",  # vision table|fit, comm fit
    "plan",  # plan
    "viz",  # animate, show-world
    "tune",  # tune
    "evolve",  # evolve
)

#: Exit code after SIGTERM (128 + 15), as shells report a process it ended.
EXIT_TERMINATED = 128 + signal.SIGTERM


class UsageError(Exception):
    """A command-line value is invalid (the message names it); exit code 2."""


class Terminated(KeyboardInterrupt):
    """SIGTERM arrived: handled exactly like Ctrl-C (finish the stored batch, say what remains)."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="swarmforage", description="Swarm foraging simulator and experiment toolkit (RepAtt study).")
    parser.add_argument("--version", action="version", version=f"swarmforage {code_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(f"{__name__}.{name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"{__name__}.{name}":
                continue  # command group not installed in this build
            raise
        module.register(sub)
    from .common import add_plugin_options

    add_plugin_options(sub)
    return parser


_NEGATIVE_VALUE = re.compile(r"^-[0-9.]")


def _join_negative_values(argv: list[str]) -> list[str]:
    """``--vision -0.1,0.5`` → ``--vision=-0.1,0.5``: argparse takes a value that starts with
    ``-`` for an option unless it is a plain number; joined, the value reaches the check that
    names what is wrong with it."""
    out: list[str] = []
    i = 0
    while i < len(argv):
        a = argv[i]
        if (a.startswith("--") and "=" not in a and i + 1 < len(argv) and _NEGATIVE_VALUE.match(argv[i + 1])):
            out.append(f"{a}={argv[i + 1]}")
            i += 2
            continue
        out.append(a)
        i += 1
    return out


_terminated = False


def _on_sigterm(signum, frame):  # noqa: ARG001 - signal handler signature
    global _terminated
    _terminated = True
    raise Terminated()


def _quiet_broken_pipe() -> int:
    """The reader closed our stdout (``| head``): not an error. Point stdout at /dev/null so the
    interpreter's final flush does not complain."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass
    return 0


def main(argv: list[str] | None = None) -> int:
    """The ``swarmforage`` command: runs ``argv`` (default ``sys.argv[1:]``), returns the exit code."""
    code = _main(argv)
    if argv is None:
        _leave_no_thread_behind(code)
    return code


#: Seconds the command waits at its end for a helper thread still running (a process pool's).
EXIT_GRACE_S = 5.0


def _leave_no_thread_behind(code: int) -> None:
    """Exit now with ``code`` if a non-daemon thread is still alive ``EXIT_GRACE_S`` s after the command ended.

    Every executor is closed before this point, so a thread left is stuck: a process pool's
    manager thread can stay blocked reading from a worker the pool stopped (seen in the test
    suite after a Ctrl-C of a two-worker sweep whose workers were still compiling), and
    Python's exit would wait for it for good. Whatever was to be stored is stored; the process leaves.
    """
    import threading
    import time

    deadline = time.monotonic() + EXIT_GRACE_S
    for thread in threading.enumerate():
        if thread is threading.main_thread() or thread.daemon:
            continue
        thread.join(timeout=max(0.0, deadline - time.monotonic()))
        if thread.is_alive():
            for stream in (sys.stdout, sys.stderr):
                try:
                    stream.flush()
                except (OSError, ValueError):
                    pass
            os._exit(code)


def _main(argv: list[str] | None) -> int:
    parser = build_parser()
    args = parser.parse_args(_join_negative_values(list(sys.argv[1:] if argv is None else argv)))
    name = getattr(args, "command", "swarmforage")
    previous = {}
    if argv is None:  # the real command: own the signals (not when called from Python or tests)
        previous[signal.SIGTERM] = signal.signal(signal.SIGTERM, _on_sigterm)
        if hasattr(signal, "SIGXFSZ"):  # file-size limit: a failed write (EFBIG), not a dead process
            previous[signal.SIGXFSZ] = signal.signal(signal.SIGXFSZ, signal.SIG_IGN)

    def fail(message: str, code: int) -> int:
        try:
            print(f"swarmforage {name}: error: {message}", file=sys.stderr)
        except OSError:
            pass
        return code

    global _terminated
    _terminated = False
    try:
        code = int(args.handler(args) or 0)
        sys.stdout.flush()
        return EXIT_TERMINATED if _terminated else code  # a sweep that stopped cleanly on SIGTERM
    except (ConfigError, UsageError) as exc:
        return fail(str(exc), 2)
    except BrokenPipeError:
        return _quiet_broken_pipe()
    except Terminated:
        print(f"swarmforage {name}: terminated", file=sys.stderr)
        return EXIT_TERMINATED
    except KeyboardInterrupt:
        print(f"swarmforage {name}: interrupted", file=sys.stderr)
        return 130
    except ExecutorError as exc:
        return fail(str(exc), 1)
    except sqlite3.DatabaseError as exc:
        return fail(f"the ledger is not a readable swarmforage store, or is damaged ({exc})", 2)
    except UnicodeDecodeError as exc:
        return fail(f"an input file is not UTF-8 text ({exc.reason} at byte {exc.start})", 2)
    except OSError as exc:  # a write or read the file system refused (disk full, read-only, EFBIG, …)
        where = f"{exc.filename}: " if getattr(exc, "filename", None) else ""
        return fail(f"{where}{exc.strerror or exc}", 1)
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
