"""The ``swarmforage`` command: parse, call the API, print.

Each command group lives in its own module under ``swarmforage.cli`` and exposes
``register(subparsers)``; this module only assembles them and turns configuration errors
into a one-line message with exit code 2 (no traceback).
"""

from __future__ import annotations

import argparse
import importlib
import sys

from ..config import ConfigError
from ..version import code_version

#: Modules that contribute commands, in the order ``--help`` lists them.
COMMAND_MODULES = (
    "run",  # run, worlds, show-config, bench, demo
    "experiments",  # experiment, table, plot, export, reproduce
    "modelling",  # vision table|fit, comm fit
    "plan",  # plan
    "viz",  # animate, show-world
)


class UsageError(Exception):
    """A command-line value is invalid (the message names it); exit code 2."""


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
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        code = args.handler(args)
    except (ConfigError, UsageError) as exc:
        print(f"swarmforage {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"swarmforage {args.command}: interrupted", file=sys.stderr)
        return 130
    return int(code or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
