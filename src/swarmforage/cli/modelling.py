"""``swarmforage vision table|fit|oned`` and ``swarmforage comm fit``: the noise-model toolkit.

::

    swarmforage vision table [--objects 100] [--steps 1000] [--seed S] [--grid v1,v2,...] [--json] [--plot out.png]
    swarmforage vision fit FILE [--fps 50] [--resample-fps 1] [--undefined zero|skip|drop]
                               [--save-preset NAME] [--json]
    swarmforage vision oned [--seconds 5000] [--seed S] [--rule paper|original] [--json] [--plot out.png]
    swarmforage comm fit FILE [--fix-ae AE] [--bin-width 1] [--json] [--plot out.png]

Thin: parse, call :mod:`swarmforage.models.vision_table`, :mod:`~swarmforage.models.vision_fit`,
:mod:`~swarmforage.models.comm_fit` or :mod:`swarmforage.experiments.vision_1d`, print.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

from . import UsageError


def register(subparsers) -> None:
    """Add the ``vision`` and ``comm`` command groups."""
    vision = subparsers.add_parser("vision", help="vision model: P_s table, fit a detector, 1-D consistency experiment",
                                   description="The detector's two-state Markov chain (SPEC §3, §8 vision-mc, vision-fit, vision-1d).")
    vsub = vision.add_subparsers(dest="vision_command", metavar="SUBCOMMAND")
    vsub.required = True

    p = vsub.add_parser("table", help="P_s over the P_s2s x P_u2s grid: Monte Carlo, SE, exact, stationary (Fig. 3)",
                        description="For each (P_s2s, P_u2s): OBJECTS objects observed STEPS steps each (first step seen "
                                    "with P_u2s). Rows are P_s2s, columns P_u2s.")
    p.add_argument("--objects", type=int, default=100, help="objects per cell (default 100)")
    p.add_argument("--steps", type=int, default=1000, help="steps per object (default 1000)")
    p.add_argument("--seed", type=int, default=0, help="seed of the Monte Carlo (default 0)")
    p.add_argument("--grid", default=None, metavar="V1,V2,...", help="probabilities for both axes (default: the study's 14)")
    p.add_argument("--json", action="store_true", help='print {"grid", "mc", "se", "exact", "stationary", ...} as JSON')
    p.add_argument("--plot", default=None, metavar="OUT.png", help="write the heat map of the Monte Carlo P_s")
    p.set_defaults(handler=_vision_table)

    p = vsub.add_parser("fit", help="fit P_s2s, P_u2s, P_s to per-object detection sequences",
                        description="FILE: one row per tracked object, one column per frame; 1 = detected, 0 = missed, "
                                    "blank/NaN = not visible. An optional first column of object names and a header row "
                                    "are detected. Transitions count only between consecutive visible frames.")
    p.add_argument("file", metavar="FILE", help="detection CSV")
    p.add_argument("--fps", type=float, default=50.0, help="frame rate of FILE (default 50)")
    p.add_argument("--resample-fps", type=float, default=None, help="analyse every k-th frame, k = fps / resample-fps (an integer)")
    p.add_argument("--undefined", default="zero", choices=("zero", "skip", "drop"),
                   help="undefined ratios: zero (authors' nafilter_0, default), skip (nafilter_None), drop")
    p.add_argument("--save-preset", default=None, metavar="NAME",
                   help="save the mean chain as detector preset NAME (usable as --vision-preset NAME)")
    p.add_argument("--json", action="store_true", help='print {"mean", "std", "pooled", "objects", ...} as JSON')
    p.set_defaults(handler=_vision_fit)

    p = vsub.add_parser("oned", help="1-D signal-consistency experiment: share of forward moves vs P_s (Fig. 9)",
                        description="One listener, one source that attracts while its vision chain is 'seen' and repels "
                                    "while 'unseen'; chain redrawn at 40/4/1 Hz; RepAtt N0-Q1 A4m100d-R1m10d.")
    p.add_argument("--seconds", type=float, default=5000.0, help="simulated seconds per run (default 5000)")
    p.add_argument("--seed", type=int, default=0, help="base seed; each cell gets its own (default 0)")
    p.add_argument("--rule", default="paper", choices=("paper", "original"),
                   help="silent signal type: gain 1 (paper, default) or filtered like the authors' code (original)")
    p.add_argument("--json", action="store_true", help='print {"rows": [...]} as JSON')
    p.add_argument("--plot", default=None, metavar="OUT.png", help="write the figure (three panels)")
    p.set_defaults(handler=_vision_oned)

    comm = subparsers.add_parser("comm", help="sound model: fit A = A0 exp(-alpha d) + Ae to samples",
                                 description="The sound model of SPEC §4 (§8 comm-fit).")
    csub = comm.add_subparsers(dest="comm_command", metavar="SUBCOMMAND")
    csub.required = True
    p = csub.add_parser("fit", help="fit A0, alpha, Ae (95%% CI) and the relative noise to distance,intensity samples",
                        description="FILE: CSV with a header holding distance (m) and intensity (or soundIntensity).")
    p.add_argument("file", metavar="FILE", help="samples CSV")
    p.add_argument("--fix-ae", type=float, default=None, metavar="AE",
                   help="hold Ae at this ambient level and fit A0, alpha only (the authors used 48.1824)")
    p.add_argument("--bin-width", type=float, default=1.0, help="distance bins for the noise estimate, m (default 1)")
    p.add_argument("--json", action="store_true", help='print {"A0", "alpha", "Ae", "ci95", "noise_rel", ...} as JSON')
    p.add_argument("--plot", default=None, metavar="OUT.png", help="write samples, bin means, the fit and the study's curves")
    p.set_defaults(handler=_comm_fit)


# --------------------------------------------------------------------------- helpers
def _clean(x: Any) -> Any:
    """JSON without NaN/Infinity (they become null)."""
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    return x


def _print_json(data: Any) -> None:
    print(json.dumps(_clean(data), indent=None, allow_nan=False))


def _parse_grid(text: str) -> tuple[float, ...]:
    try:
        values = tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise UsageError(f"--grid {text}: must be comma-separated probabilities, e.g. 0.1,0.5,0.9") from None
    if not values:
        raise UsageError(f"--grid {text!r}: must hold at least one probability")
    return values


def _check_plot_path(path: str | None) -> None:
    """Refuse (exit 2) a ``--plot`` path that is a folder or in a missing or read-only folder, before any work."""
    if path is not None:
        from ..recording import check_writable

        check_writable(Path(path), "--plot")


def _save(ax_or_fig, path: str) -> None:
    """Write the figure atomically: a failed write leaves an older file at ``path`` untouched."""
    from ..atomic import atomic_path

    fig = getattr(ax_or_fig, "figure", ax_or_fig)
    fmt = Path(path).suffix.lstrip(".").lower() or None
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=120, bbox_inches="tight", format=fmt)
    except (OSError, ValueError) as exc:
        raise UsageError(f"--plot {path}: cannot write the figure ({exc})") from None


def _fmt(x: float, spec: str = ".4f") -> str:
    return "nan" if x is None or not math.isfinite(x) else format(x, spec)


# --------------------------------------------------------------------------- handlers
def _vision_table(args: argparse.Namespace) -> int:
    from ..models.vision_table import GRID, mc_table, plot_table

    grid = _parse_grid(args.grid) if args.grid else GRID
    _check_plot_path(args.plot)
    table = mc_table(grid, objects=args.objects, steps=args.steps, seed=args.seed)
    if args.plot:
        _save(plot_table(table), args.plot)
    if args.json:
        _print_json(table.to_dict())
        return 0
    print(f"P_s of the vision chain: {table.objects} objects x {table.steps} steps, seed {table.seed}")
    print("cells: Monte Carlo ± SE | exact over the steps | stationary")
    width = 34
    corner = "P_s2s \\ P_u2s"
    print(f"{corner:>13} " + " ".join(f"{u:>{width}g}" for u in table.grid))
    for i, s in enumerate(table.grid):
        cells = [f"{table.mc[i, j]:.4f}±{table.se[i, j]:.4f} | {table.exact[i, j]:.4f} | {table.stationary[i, j]:.4f}"
                 for j in range(len(table.grid))]
        print(f"{s:>13g} " + " ".join(f"{c:>{width}}" for c in cells))
    if args.plot:
        print(f"wrote {args.plot}")
    return 0


def _vision_fit(args: argparse.Namespace) -> int:
    from ..models.vision_fit import fit_csv
    from ..models.vision_presets_store import save_user_preset

    if not Path(args.file).is_file():
        raise UsageError(f"FILE {args.file}: no such file")
    fit = fit_csv(args.file, undefined=args.undefined, fps=args.fps, resample_fps=args.resample_fps)
    saved = None
    if args.save_preset:
        saved = save_user_preset(fit.to_preset(args.save_preset, source=f"swarmforage vision fit {Path(args.file).name}"))
    for warning in fit.warnings:
        print(f"swarmforage vision fit: warning: {warning}", file=sys.stderr)
    if args.json:
        data = fit.to_dict()
        if saved is not None:
            data["saved_preset"] = {"name": args.save_preset, "path": str(saved)}
        _print_json(data)
        return 0
    print(f"{args.file}: {fit.objects} objects used ({fit.ignored} never visible, {fit.dropped} dropped), "
          f"undefined={fit.undefined}, {fit.fps:g} fps" + (f" (every {fit.stride}th frame)" if fit.stride > 1 else ""))
    print(f"{'':>8} {'P_s2s':>8} {'P_u2s':>8} {'P_s':>8}")
    for label, est in (("mean", fit.mean), ("std", fit.std), ("pooled", fit.pooled)):
        print(f"{label:>8} {_fmt(est.p_s2s):>8} {_fmt(est.p_u2s):>8} {_fmt(est.p_s):>8}")
    totals = fit.to_dict()["tallies"]
    print("tallies: " + ", ".join(f"{k}={v}" for k, v in totals.items()))
    if saved is not None:
        print(f"saved preset {args.save_preset!r} to {saved}")
    return 0


def _vision_oned(args: argparse.Namespace) -> int:
    from ..experiments.vision_1d import plot, run_grid, table

    if args.seed < 0:
        raise UsageError(f"--seed {args.seed}: must be >= 0")
    _check_plot_path(args.plot)
    rows = run_grid(seconds=args.seconds, seed=args.seed, rule=args.rule)
    if args.plot:
        try:
            plot(rows, args.plot)
        except (OSError, ValueError) as exc:
            raise UsageError(f"--plot {args.plot}: cannot write the figure ({exc})") from None
    if args.json:
        _print_json({"rows": rows})
        return 0
    print(f"1-D signal consistency: {args.seconds:g} s per run, rule={args.rule}, base seed {args.seed}")
    print(table(rows))
    if args.plot:
        print(f"wrote {args.plot}")
    return 0


def _comm_fit(args: argparse.Namespace) -> int:
    from ..models.comm_fit import STUDY_PARAMETERS, fit_sound_model, load_sound_samples, plot_fit
    from .common import refuse_overwriting_inputs

    refuse_overwriting_inputs({"--plot": args.plot}, {"FILE": args.file})
    _check_plot_path(args.plot)

    distance, intensity = load_sound_samples(args.file)
    fit = fit_sound_model(distance, intensity, ae=args.fix_ae, bin_width=args.bin_width)
    if args.plot:
        _save(plot_fit(fit, distance, intensity), args.plot)
    if args.json:
        _print_json(fit.to_dict())
        return 0
    s = STUDY_PARAMETERS
    print(f"{args.file}: {fit.n} samples, {fit.distinct_distances} distinct distances; "
          + ("Ae held at the given ambient level" if fit.ae_fixed else "A0, alpha, Ae all fitted"))
    print(f"{'':>8} {'estimate':>10} {'95% CI':>24} {'study':>8}")
    for name, value, study in (("A0", fit.a0, f"{s['A0']:g}"), ("alpha", fit.alpha, f"{s['alpha']:g}/{s['alpha_original']:g}"),
                               ("Ae", fit.ae, f"{s['Ae']:g}")):
        lo, hi = fit.ci95[name]
        print(f"{name:>8} {value:>10.4f} {f'[{lo:.4f}, {hi:.4f}]':>24} {study:>8}")
    print(f"rmse {fit.rmse:.3f}; relative noise sigma {_fmt(fit.noise_rel)} (pooled within {fit.bin_width:g} m bins; "
          f"{_fmt(fit.noise_rel_total)} incl. curve misfit); study 0.06")
    if args.plot:
        print(f"wrote {args.plot}")
    return 0
