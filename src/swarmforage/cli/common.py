"""Options and checks shared by several commands: the world (``--world``, ``--layout``,
``--starts``), ``--plugin`` on every command that reads a configuration, and the rule that no
command writes over one of its own inputs."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from ..config import ConfigError, WorldConfig
from ..worlds import WORLDS, load_layout_csv, load_starts_csv, targets_follow_world


def add_world_options(parser: argparse.ArgumentParser, default: str | None = "One50m") -> None:
    """``--world NAME``, ``--layout targets.csv`` (x,y) and ``--starts poses.csv`` (x,y,yaw)."""
    parser.add_argument("--world", default=default, help=f"named world ({', '.join(WORLDS)})")
    parser.add_argument("--layout", default=None, metavar="CSV",
                        help="replace the world's targets with x,y rows from CSV (keeps its arena; the world is "
                             "named 'custom' unless the targets follow the named world's rule)")
    parser.add_argument("--starts", default=None, metavar="CSV", help="replace the start poses with x,y,yaw rows from CSV")


def world_from_args(args: argparse.Namespace, name: str | None = None) -> WorldConfig:
    """The :class:`WorldConfig` the world options describe (``name`` overrides ``--world``).

    A ``--layout`` whose targets do not follow the named world's rule (count and boxes of
    SPEC §1) makes a ``custom`` world in that world's arena: ``world.name`` never claims a
    layout it does not hold.
    """
    name = name or args.world
    if name not in WORLDS:
        raise ConfigError("--world", name, "must be one of " + ", ".join(WORLDS))
    targets = None
    starts = None
    if getattr(args, "layout", None):
        targets = tuple(map(tuple, load_layout_csv(args.layout)))
    if getattr(args, "starts", None):
        starts = tuple(map(tuple, load_starts_csv(args.starts)))
    arena = WORLDS[name].arena_side
    if targets is not None and not targets_follow_world(name, targets):
        name = "custom"
    return WorldConfig(name=name, arena_side=arena, targets=targets, starts=starts)


def _same_file(a: str | os.PathLike, b: str | os.PathLike) -> bool:
    pa, pb = Path(a), Path(b)
    try:
        if pa.exists() and pb.exists():
            return os.path.samefile(pa, pb)
    except OSError:
        pass
    return pa.resolve() == pb.resolve()


def refuse_overwriting_inputs(outputs: dict[str, str | os.PathLike | None],
                              inputs: dict[str, str | os.PathLike | None]) -> None:
    """Raise :class:`ConfigError` before anything runs when an output path is one of the inputs.

    ``outputs`` and ``inputs`` map a flag (``"--out"``, ``"--store"``) to its path (``None``:
    not given). Paths are compared resolved (symbolic links, ``..``) and by inode when both
    exist, so ``--out ./x/../runs.sqlite`` is caught as well as hard links.
    """
    for out_flag, out in outputs.items():
        if out is None:
            continue
        for in_flag, src in inputs.items():
            if src is not None and _same_file(out, src):
                raise ConfigError(out_flag, str(out), f"is the input {in_flag} of this command; "
                                                      "choose another output path (nothing was written)")


def require_folder(flag: str, path: str | os.PathLike) -> Path:
    """``path`` as an output folder: existing folders are fine, a file there is an error."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise ConfigError(flag, str(path), "must be a folder, but a file is there")
    return p


def require_writable_folder(what: str, path: str | os.PathLike) -> Path:
    """Fail before long work, not after it, when the folder ``path`` cannot be created or written."""
    p = Path(path)
    probe = p
    while not probe.exists() and probe.parent != probe:
        probe = probe.parent
    if probe.exists() and not probe.is_dir():
        raise ConfigError(what, str(path), f"must be a folder, but {probe} is a file")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise ConfigError(what, str(path), f"must be a writable folder ({probe} is read-only)")
    return p


def add_plugin_option(p: argparse.ArgumentParser, what: str) -> None:
    """``--plugin FILE.py|MODULE`` (repeatable): imported first for the plug-ins it registers."""
    p.add_argument("--plugin", action="append", default=[], metavar="FILE.py|MODULE",
                   help=f"import this file or module first, for the controllers, noise forms or detectors {what} "
                        "(repeatable)")


def import_plugins(specs: list[str]) -> None:
    """Import each ``--plugin`` file or module: its ``register_*`` calls run, and each controller,
    noise form or detector it defines at its top level under a name not registered yet is
    registered (:func:`swarmforage.plugins.register_defined`); a bad one is a ConfigError."""
    from ..core.imports import load_module
    from ..plugins import register_defined

    for spec in specs:
        register_defined(load_module(spec, "--plugin", "swarmforage_plugins")[0])


#: Commands that read a configuration (from flags, a recording, a ledger or a TOML experiment):
#: each takes ``--plugin`` (:func:`add_plugin_options`).
PLUGIN_COMMANDS = ("run", "show-config", "experiment", "table", "plot", "export", "view", "animate", "serve", "ledger")

#: The configuration fields that name a plug-in.
PLUGIN_FIELDS = ("controller.kind", "comm.noise_form", "vision.detector")


def add_plugin_options(subparsers) -> None:
    """Give each command of :data:`PLUGIN_COMMANDS` (and each of its own sub-commands) ``--plugin``
    where it has none, imported before the command runs; and make a configuration that names a
    plug-in not registered say so (:func:`naming_missing_plugins`)."""
    for name, parser in subparsers.choices.items():
        if name not in PLUGIN_COMMANDS:
            continue
        nested = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
        for p in [parser] if not nested else [q for a in nested for q in a.choices.values()]:
            if not any("--plugin" in a.option_strings for a in p._actions):
                add_plugin_option(p, "its configurations name")
            handler = p.get_default("handler")
            if handler is not None:
                p.set_defaults(handler=naming_missing_plugins(handler))


def naming_missing_plugins(handler):
    """``handler(args)`` after importing ``args.plugin``; a :class:`ConfigError` on a field of
    :data:`PLUGIN_FIELDS` whose value is not registered (a recording or ledger made with a
    plug-in; the field may carry the file's name before it) becomes
    ``controller.kind = 'sitefid': is not registered: load the file or module that defines it with --plugin FILE``."""
    import functools

    @functools.wraps(handler)
    def run(args: argparse.Namespace) -> int:
        try:
            import_plugins(getattr(args, "plugin", None) or [])
            return handler(args)
        except ConfigError as exc:
            named = next((f for f in PLUGIN_FIELDS if str(exc.field_name).endswith(f)), None)
            if named is not None and isinstance(exc.value, str) and not _registered(named, exc.value):
                raise ConfigError(exc.field_name, exc.value,
                                  "is not registered: load the file or module that defines it with --plugin FILE "
                                  f"({exc.allowed})") from None
            raise
    return run


def _registered(field_name: str, name: str) -> bool:
    from ..config import CONTROLLER_CONFIGS, DETECTOR_CONFIGS, NOISE_FORMS

    known = {"controller.kind": CONTROLLER_CONFIGS, "comm.noise_form": NOISE_FORMS, "vision.detector": DETECTOR_CONFIGS}
    return name in known[field_name]
