"""Options shared by several commands: the world (``--world``, ``--layout``, ``--starts``) and the swarm."""

from __future__ import annotations

import argparse

from ..config import ConfigError, WorldConfig
from ..worlds import WORLDS, load_layout_csv, load_starts_csv


def add_world_options(parser: argparse.ArgumentParser, default: str | None = "One50m") -> None:
    """``--world NAME``, ``--layout targets.csv`` (x,y) and ``--starts poses.csv`` (x,y,yaw)."""
    parser.add_argument("--world", default=default, help=f"named world ({', '.join(WORLDS)})")
    parser.add_argument("--layout", default=None, metavar="CSV", help="replace the world's targets with x,y rows from CSV (keeps its arena)")
    parser.add_argument("--starts", default=None, metavar="CSV", help="replace the start poses with x,y,yaw rows from CSV")


def world_from_args(args: argparse.Namespace, name: str | None = None) -> WorldConfig:
    """The :class:`WorldConfig` the world options describe (``name`` overrides ``--world``)."""
    name = name or args.world
    if name not in WORLDS:
        raise ConfigError("--world", name, "must be one of " + ", ".join(WORLDS))
    targets = None
    starts = None
    if getattr(args, "layout", None):
        targets = tuple(map(tuple, load_layout_csv(args.layout)))
    if getattr(args, "starts", None):
        starts = tuple(map(tuple, load_starts_csv(args.starts)))
    return WorldConfig(name=name, arena_side=WORLDS[name].arena_side, targets=targets, starts=starts)
