"""Commands ``run``, ``worlds``, ``show-config`` and ``bench``."""

from __future__ import annotations

import argparse
import json
import sys
import time

from ..config import ConfigError, SimConfig, parse_comm, parse_gains
from ..worlds import WORLDS
from .common import add_plugin_option, add_world_options, import_plugins, refuse_overwriting_inputs, world_from_args


def register(sub) -> None:
    p = sub.add_parser("run", help="run one simulation")
    add_config_options(p)
    p.add_argument("--seed", type=int, default=0, help="the run's seed (default 0)")
    p.add_argument("--json", action="store_true", help="print exactly one JSON object")
    p.add_argument("--record", metavar="NPZ", default=None, help="save a recording of the run (see 'animate')")
    p.add_argument("--record-every", type=float, default=0.5, metavar="S", help="recording interval, simulated s")
    p.add_argument("--view", metavar="HTML", default=None, help="write an interactive player page of the run (see 'view')")
    p.add_argument("--collect", type=int, default=None, metavar="STEPS",
                   help="collect the built-in reporters every STEPS steps (40 = 1 s); see docs/data.md")
    p.add_argument("--collect-out", default=None, metavar="PATH.csv|PATH.parquet",
                   help="write the collected long table there (default: print each reporter's last value)")
    p.set_defaults(handler=cmd_run)

    p = sub.add_parser("worlds", help="list the named worlds")
    p.set_defaults(handler=cmd_worlds)

    p = sub.add_parser("show-config", help="print the resolved configuration as TOML")
    add_config_options(p)
    p.set_defaults(handler=cmd_show_config)

    p = sub.add_parser("bench", help="throughput of the standard scenario (One50m, 36 robots, A4m100d-R1m10d, N100-Q40)")
    p.add_argument("--cores", type=int, default=1, help="worker processes (default 1)")
    p.add_argument("--seconds", type=float, default=10.0, help="measure for at least this long after compilation")
    p.add_argument("--json", action="store_true")
    p.set_defaults(handler=cmd_bench)


# --------------------------------------------------------------------------- config from flags
def add_config_options(p: argparse.ArgumentParser) -> None:
    """Flags that describe one simulation; each overrides ``--config`` and the profile."""
    p.add_argument("--config", metavar="TOML", default=None, help="start from this config file")
    add_plugin_option(p, "the flags name")
    p.add_argument("--profile", choices=("paper", "original"), default=None, help="switch set of SPEC §9 (default paper)")
    add_world_options(p, default=None)
    p.add_argument("--controller", default=None, metavar="NAME|FILE.py:NAME",
                   help="rw, repatt, alns, a registered controller, or a Controller in a file, e.g. "
                        "examples/controllers/levy.py:LEVY")
    p.add_argument("--gains", default=None, help="e.g. A4m100d-R1m10d")
    p.add_argument("--comm", default=None, help="noise and filter, e.g. N100-Q40")
    p.add_argument("--robots", type=int, default=None)
    p.add_argument("--capacity", type=int, default=None)
    p.add_argument("--vision", default=None, metavar="P_S2S,P_U2S", help="detector chain, e.g. 0.9,0.1 (1,1 = perfect)")
    p.add_argument("--vision-preset", default=None, metavar="NAME", help="a detector preset, e.g. mSSD-220@50fps")
    p.add_argument("--vision-rate", type=float, default=None, metavar="HZ", help="vision updates per second: 40, 4, 1, ...")
    p.add_argument("--fov", type=float, default=None, metavar="DEG", help="field of view (default 360)")
    p.add_argument("--max-time", type=float, default=None, metavar="S", help="time limit, simulated s (default 36000)")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.FIELD=VALUE",
                   help="set any field, e.g. --set comm.alpha=0.1039 (repeatable)")


def _parse_value(text: str):
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def config_from_args(args: argparse.Namespace) -> SimConfig:
    """The :class:`SimConfig` the flags describe: config file or profile, then each given flag."""
    import_plugins(args.plugin)
    if args.config:
        data = SimConfig.from_toml(args.config).to_dict()
        if args.profile:
            raise ConfigError("--profile", args.profile, "cannot be combined with --config (the file holds every switch)")
    else:
        data = {"profile": args.profile or "paper"}
    sec = lambda name: data.setdefault(name, {})  # noqa: E731
    if args.world or args.layout or args.starts:
        name = args.world or data.get("world", {}).get("name", "One50m")
        w = world_from_args(args, name)
        world = sec("world")
        if args.world:  # a named world brings its own arena, targets and formation
            world.pop("targets", None)
            world.pop("starts", None)
            world["arena_side"] = w.arena_side
        world["name"] = w.name  # "custom" for a --layout that does not follow the named world
        if w.targets is not None:
            world["targets"] = w.targets
        if w.starts is not None:
            world["starts"] = w.starts
    if args.controller:
        kind = args.controller
        if ":" in kind:
            from ..controllers import load_controller

            kind = load_controller(kind).name
        from ..config import controller_config_class

        if controller_config_class(kind) is not controller_config_class(sec("controller").get("kind", "repatt")):
            data["controller"] = {}  # another controller's section: its own fields only
        sec("controller")["kind"] = kind
    if args.gains:
        a_m, a_d, r_m, r_d = parse_gains(args.gains)
        sec("controller").update(a_m=a_m, a_d=a_d, r_m=r_m, r_d=r_d)
    if args.comm:
        noise, queue = parse_comm(args.comm)
        sec("comm").update(noise=noise, queue=queue)
    if args.robots is not None:
        sec("swarm")["n_robots"] = args.robots
    if args.capacity is not None:
        sec("swarm")["capacity"] = args.capacity
    if args.vision_preset:
        from ..models.vision import get_preset

        preset = get_preset(args.vision_preset)
        sec("vision").update(p_s2s=preset.p_s2s, p_u2s=preset.p_u2s, preset=preset.name)
    if args.vision:
        parts = args.vision.split(",")
        try:
            s2s, u2s = (float(x) for x in parts)
        except ValueError:
            raise ConfigError("--vision", args.vision, "must be two probabilities P_s2s,P_u2s, e.g. 0.9,0.1") from None
        sec("vision").update(p_s2s=s2s, p_u2s=u2s)
    if args.vision_rate is not None:
        sec("vision")["rate_hz"] = args.vision_rate
    if args.fov is not None:
        sec("vision")["fov_deg"] = args.fov
    if args.max_time is not None:
        sec("run")["max_time"] = args.max_time
    for item in args.set:
        key, eq, value = item.partition("=")
        section, dot, fld = key.partition(".")
        if not eq or not dot:
            raise ConfigError("--set", item, "must look like SECTION.FIELD=VALUE, e.g. comm.alpha=0.1039")
        if not isinstance(data.get(section, {}), dict):
            raise ConfigError("--set", item, f"{section} is not a section (set the profile with --profile)")
        table, dot2, sub = fld.partition(".")
        if dot2:  # a field of a sub-table: --set comm.noise_params.p=0.3
            if not isinstance(sec(section).get(table) or {}, dict):
                raise ConfigError("--set", item, f"{section}.{table} is not a table")
            sec(section)[table] = {**(sec(section).get(table) or {}), sub: _parse_value(value)}
        else:
            sec(section)[fld] = _parse_value(value)
    return SimConfig.from_dict(data)


# --------------------------------------------------------------------------- commands
def cmd_run(args) -> int:
    from ..simulation import simulate

    config = config_from_args(args)
    if args.seed < 0:
        raise ConfigError("--seed", args.seed, "must be a non-negative integer")
    record_every = args.record_every if args.record or args.view else None
    if args.record:
        _check_writable(args.record)
    if args.record or args.view or args.collect_out:  # an output is never one of the command's inputs
        refuse_overwriting_inputs({"--record": args.record, "--view": args.view, "--collect-out": args.collect_out},
                                  {"--config": args.config, "--layout": args.layout, "--starts": args.starts})
    if args.view:
        from ..viz.player import check_html_out

        check_html_out(args.view, "--view")
    if args.collect is not None or args.collect_out is not None:
        from ..collect import check_collect_out

        check_collect_out(args.collect, args.collect_out, args.json)
    # the controller's preparation step (e.g. alns plans its routes) runs inside simulate, as from
    # Python; a step that takes ``progress`` is shown the planner's progress bar
    from ..controllers import get_controller
    from .plan import PlanProgress

    printer = None if args.json or get_controller(config.controller.kind).prepare is None else PlanProgress()
    bar = None if args.json else RunProgress(config)

    def progress(p) -> None:  # the run's bar follows the planner's
        if printer is not None:
            printer.finish()
        if bar is not None:
            bar(p)

    try:
        result = simulate(config, args.seed, record_every=record_every, progress=None if args.json else progress,
                          collect=args.collect, prepare_progress=printer)
    finally:
        if printer is not None:
            printer.finish()
        if bar is not None:
            bar.close()
    if args.collect_out:
        from ..collect import write_collected

        write_collected(result.collected, args.collect_out)
    if args.record:
        from ..recording import save

        save(result.recording, args.record)
    if args.view:
        from ..viz.player import write_player

        write_player(result.recording, args.view)
    if args.json:
        print(result.to_json())
        return 0
    t90 = f"{result.t_90:.1f} s" if result.t_90 is not None else "not reached (censored)"
    print(f"{config.label} on {config.world.name}, {config.swarm.n_robots} robots, seed {args.seed}")
    print(f"  {result.time_metric:<9} {t90}")
    print(f"  picked    {result.picked} of {len(result.pick_times)} (delivered {result.delivered})")
    print(f"  censored  {result.censored}")
    print(f"  simulated {result.t_end:.1f} s in {result.steps} steps")
    if args.record:
        print(f"  recording {args.record}")
    if args.view:
        print(f"  player    {args.view}")
    if args.collect is not None:
        from ..collect import summary_lines

        print("\n".join(summary_lines(result.collected, args.collect_out)))
    return 0


def _check_writable(path: str) -> None:
    """Fail before a long run, not after it, when the recording cannot be written."""
    import os
    from pathlib import Path

    parent = Path(path).resolve().parent
    if not parent.is_dir() or not os.access(parent, os.W_OK):
        raise ConfigError("--record", path, f"must be a writable path (folder {parent} does not exist or is read-only)")
    if not path.endswith(".npz"):
        raise ConfigError("--record", path, "must end in .npz")


def kernel_needs_compiling(config: SimConfig) -> bool:
    """Whether this process will compile ``config``'s engine on its first step (see :func:`~swarmforage.progress.needs_compiling`)."""
    from ..controllers import get_controller
    from ..progress import needs_compiling
    from ..simulation import engine_for

    return needs_compiling(engine_for(config, get_controller(config.controller.kind)).run_until)


class RunProgress:
    """The live progress of one run, a :func:`~swarmforage.progress.bar` on stderr::

        picked: 42/180 targets |####            | 0.61 targets/s, ETA 03:46, t = 310.0 s, 4.5e+03x real time, 6.10 M robot-steps/s

    Called with the simulation's :class:`~swarmforage.simulation.Progress`. The bar starts at
    the first report (after the first ``progress_every`` simulated seconds), so its rate, ETA
    and speeds measure the running kernel, never numba's one-off compilation or cache load;
    when the kernel has to be compiled first, :data:`~swarmforage.progress.COMPILING` is said
    before the run starts instead of a misleading estimate.
    """

    def __init__(self, config: SimConfig, stream=None):
        import tqdm.auto  # noqa: F401  imported now (asyncio with it, ~0.1 s), not inside the measured run

        from ..progress import compiling_note

        self._stream = stream
        self._bar = None
        self._since: tuple[float, float, int] = (0.0, 0.0, 0)  # (sim s, perf_counter s, robot-steps) at the first report
        if kernel_needs_compiling(config):
            compiling_note(stream)

    def __call__(self, p) -> None:
        from ..progress import advance, bar

        if self._bar is None:
            self._bar = bar(p.stop_count, "picked", unit="targets", initial=p.picked, stream=self._stream)
            advance(self._bar, p.picked, f"t = {p.sim_time:.1f} s")
            self._since = (p.sim_time, time.perf_counter(), p.robot_steps)  # the bar's clock starts about now too
            return
        sim0, wall0, steps0 = self._since
        wall = max(time.perf_counter() - wall0, 1e-9)
        advance(self._bar, p.picked, f"t = {p.sim_time:.1f} s, {(p.sim_time - sim0) / wall:.3g}x real time, "
                                     f"{(p.robot_steps - steps0) / wall / 1e6:.2f} M robot-steps/s")

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


def cmd_worlds(args) -> int:
    print(f"{'name':<12} {'arena (m)':>9} {'targets':>7}  distribution")
    for name, spec in WORLDS.items():
        rules = "; ".join(f"{c} in [{b[0]:g},{b[1]:g}]x[{b[2]:g},{b[3]:g}]" for c, b in spec.distribution.rules)
        print(f"{name:<12} {spec.arena_side:>9g} {spec.distribution.n_targets:>7}  {rules}")
    return 0


def cmd_show_config(args) -> int:
    print(config_from_args(args).to_toml(), end="")
    return 0


def cmd_bench(args) -> int:
    from ..bench import run_bench

    if args.cores < 1:
        raise ConfigError("--cores", args.cores, "must be an integer >= 1")
    if not args.seconds > 0:
        raise ConfigError("--seconds", args.seconds, "must be > 0")
    out = run_bench(cores=args.cores, seconds=args.seconds, log=None if args.json else sys.stderr)
    if args.json:
        print(json.dumps(out))
        return 0
    print(f"standard scenario: {out['scenario']}")
    print(f"  cores                 {out['cores']}")
    print(f"  simulations           {out['sims']} in {out['wall_s']:.1f} s")
    print(f"  robot-steps per s     {out['robot_steps_per_s'] / 1e6:.2f} M")
    print(f"  simulations per hour  {out['sims_per_hour']:.0f}")
    print(f"  gain search (540,000 runs) projected: {out['gain_search_hours']:.1f} h")
    print(f"  first call (compile or cache load): {out['first_call_s']:.2f} s")
    return 0
