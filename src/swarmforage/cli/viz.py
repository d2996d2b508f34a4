"""``animate``, ``show-world``, ``view`` and ``serve``: thin wrappers over :mod:`swarmforage.viz`.

::

    swarmforage view run.npz --out run.html       # self-contained interactive player page
    swarmforage serve --store results.sqlite [--port 8000] [--record-every 0.5]

    swarmforage animate run.npz --out run.mp4 [--fps 20] [--speed 30] [--size 800] [--quiet]
    swarmforage show-world One50m --out world.png [--robots 36] [--layout CSV] [--starts CSV]
    swarmforage show-world all --out DIR          # DIR/One50m.png ... DIR/Uniform100m.png
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ..config import ConfigError
from ..worlds import WORLDS
from . import UsageError
from .common import add_plugin_option, import_plugins, world_from_args


def register(subparsers) -> None:
    """Add the ``animate``, ``show-world``, ``view`` and ``serve`` commands."""
    p = subparsers.add_parser("animate", help="render a recording (.npz) as a GIF or MP4 video",
                              description="Render a recording written by `swarmforage run --record` as a video. "
                                          "Frames: ceil(duration x fps / speed), each showing the nearest earlier snapshot.")
    p.add_argument("recording", metavar="RUN.npz", help="recording file")
    p.add_argument("--out", required=True, metavar="VIDEO", help="output .gif or .mp4")
    p.add_argument("--fps", type=float, default=20.0, help="video frames per second (default 20)")
    p.add_argument("--speed", type=float, default=30.0, help="simulated seconds per video second (default 30)")
    p.add_argument("--size", type=int, default=800, help="width = height in pixels, even (default 800)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(handler=_animate)

    p = subparsers.add_parser("show-world", help="picture a world's initial state (arena, targets, start formation)",
                              description="Draw a world like the study's Fig. 4. WORLD is a name or `all` "
                                          "(then --out is a folder and every world is written as NAME.png).")
    p.add_argument("world", metavar="WORLD", help=f"{', '.join(WORLDS)} or all")
    p.add_argument("--out", required=True, metavar="PATH", help="image file (.png, .svg, .pdf), or a folder with `all`")
    p.add_argument("--robots", type=int, default=None, help="robots in the ring formation (default 36)")
    p.add_argument("--size", type=int, default=800, help="image height in pixels (default 800)")
    p.add_argument("--layout", default=None, metavar="CSV", help="replace the targets with x,y rows from CSV")
    p.add_argument("--starts", default=None, metavar="CSV", help="replace the start poses with x,y,yaw rows from CSV")
    p.set_defaults(handler=_show_world)

    p = subparsers.add_parser("view", help="write a recording (.npz) as a self-contained interactive HTML player",
                              description="Write one HTML file (no server, no network) that plays a recording: "
                                          "play/pause, step, scrub, speed, layers, robot details on hover.")
    p.add_argument("recording", metavar="RUN.npz", help="recording file (swarmforage run --record)")
    p.add_argument("--out", required=True, metavar="HTML", help="output .html")
    p.set_defaults(handler=_view)

    p = subparsers.add_parser("serve", help="browse a results ledger in a local web page and replay any stored run",
                              description="Serve a read-only page over a ledger: experiments, grid points and runs "
                                          "(filter by label, sort by t_90); a chosen run is re-simulated from its "
                                          "stored configuration and seed and played.")
    p.add_argument("--store", required=True, metavar="SQLITE", help="results ledger")
    p.add_argument("--port", type=int, default=8000, help="TCP port (default 8000; 0 = any free port)")
    p.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1; localhost only)")
    p.add_argument("--record-every", type=float, default=0.5, metavar="S",
                   help="replay recording interval, simulated s (default 0.5)")
    add_plugin_option(p, "the stored runs name")
    p.set_defaults(handler=_serve)


def _animate(args: argparse.Namespace) -> int:
    from ..viz.animate import animate

    info = animate(args.recording, args.out, fps=args.fps, speed=args.speed, size=args.size, progress=not args.quiet)
    print(f"wrote {info.path}: {info.n_frames} frames, {info.width}x{info.height} px, {info.video_seconds:.1f} s of "
          f"video at {info.fps:g} fps ({info.speed:g} simulated s per video s), rendered in {info.render_seconds:.1f} s")
    return 0


def _view(args: argparse.Namespace) -> int:
    from ..viz.player import write_player

    info = write_player(args.recording, args.out)
    print(f"wrote {info.path}: {info.n_frames} frames, {info.bytes / 1e6:.2f} MB, built in {info.build_seconds:.2f} s")
    return 0


def _serve(args: argparse.Namespace) -> int:
    from ..viz.server import check_record_every, serve

    if not 0 <= args.port <= 65535:
        raise UsageError(f"--port {args.port}: must be in [0, 65535]")
    check_record_every(args.record_every)  # inf or nan would fail every replay: refused before serving
    import_plugins(args.plugin)
    serve(args.store, host=args.host, port=args.port, record_every=args.record_every,
          announce=lambda line: print(line, flush=True))
    return 0


def _show_world(args: argparse.Namespace) -> int:
    from ..viz.world_plot import save_world

    if args.robots is not None and args.robots < 1:
        raise UsageError(f"--robots {args.robots}: must be >= 1")
    if not 100 <= args.size <= 4096:
        raise UsageError(f"--size {args.size}: must be in [100, 4096] pixels")
    names = list(WORLDS) if args.world == "all" else [args.world]
    if args.world != "all" and args.world not in WORLDS:
        raise ConfigError("WORLD", args.world, "must be one of " + ", ".join(WORLDS) + " or all")
    out = Path(args.out)
    if args.world == "all":
        if out.suffix:
            raise UsageError(f"--out {args.out}: with `all`, give a folder (the files are named NAME.png)")
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ConfigError("--out", args.out, f"must be a folder that can be created ({exc.strerror})") from None
        targets = [out / f"{name}.png" for name in names]
    else:
        targets = [out]
    for name, path in zip(names, targets):
        world = world_from_args(args, name)
        n = len(world.starts) if world.starts is not None else (args.robots or 36)
        if world.starts is not None and args.robots is not None and args.robots != n:
            raise UsageError(f"--robots {args.robots}: --starts holds {n} poses")
        save_world(world, path, n_robots=n, size=args.size)
        print(f"wrote {path}")
    return 0
