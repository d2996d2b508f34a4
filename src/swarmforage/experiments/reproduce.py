"""Reproduce the study: run every experiment, write every table and figure and a Markdown report.

The report states, for each of the study's claims (the ``claims`` of each experiment), what
was measured and whether the claim held. Under ``quick`` every experiment uses its
:class:`~.base.QuickSettings` (fewer repetitions, coarser grids, shorter time limits), and
the report lists them, so its verdicts are indicative only.

Output folder::

    results.sqlite          the ledger (unless another store is given)
    tables/NAME.txt|.json   each experiment's table
    figures/figN_NAME.png   each experiment's figure
    report.md
"""

from __future__ import annotations

import datetime as _dt
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from ..config import ConfigError
from ..executors import Executor
from ..store import open_store
from ..version import code_version
from .base import Experiment, GridOptions
from .claims import Claim
from .figures import save_figure
from .registry import get, names
from .sweep import Progress, SweepReport, run_sweep
from .tables import select_runs

__all__ = ["ExperimentOutcome", "reproduce", "write_report"]


@dataclass(frozen=True)
class ExperimentOutcome:
    """What reproducing one experiment produced."""

    experiment: Experiment
    options: GridOptions
    sweep: SweepReport
    table_text: str | None
    figure: Path | None
    claims: tuple[tuple[Claim, str], ...]  # (claim, experiment name)
    error: str | None = None


def _figure_name(e: Experiment) -> str:
    fig = e.figure.replace("/", "-") if e.figure else "x"
    return f"fig{fig}_{e.name}.png"


def reproduce(out: str | Path, executor_factory: Callable[[], Executor], quick: bool = False,
              store: str | Path | None = None, experiments: tuple[str, ...] | None = None,
              progress: Callable[[Progress], None] | None = None, reps: int | None = None,
              max_time: float | None = None) -> Path:
    """Run ``experiments`` (default: all registered) into ``store`` and write tables, figures and the report.

    ``reps`` and ``max_time`` (s), when given, replace every experiment's own (quick) values.

    Returns the report's path. Interrupting (Ctrl-C) keeps the finished runs; rerunning
    continues.
    """
    out_dir = Path(out)
    if out_dir.exists() and not out_dir.is_dir():
        raise ConfigError("--out", str(out), "must be a folder")
    (out_dir / "tables").mkdir(parents=True, exist_ok=True)
    (out_dir / "figures").mkdir(parents=True, exist_ok=True)
    store_path = Path(store) if store else out_dir / "results.sqlite"
    chosen = [get(n) for n in (experiments or names())]
    outcomes: list[ExperimentOutcome] = []
    started = time.monotonic()
    for e in chosen:
        options = GridOptions(quick=quick, reps=reps, max_time=max_time)
        with open_store(store_path) as st:
            report = run_sweep(e, st, executor_factory(), options, progress=progress)
        if report.interrupted:
            raise KeyboardInterrupt
        outcomes.append(_tabulate(e, options, report, store_path, out_dir))
    path = out_dir / "report.md"
    path.write_text(write_report(outcomes, quick, time.monotonic() - started, store_path))
    return path


def _tabulate(e: Experiment, options: GridOptions, sweep: SweepReport, store_path: Path, out_dir: Path) -> ExperimentOutcome:
    try:
        with open_store(store_path, readonly=True) as st:
            runs = select_runs(e, st, options)
        if not runs:
            raise ConfigError("store", str(store_path), f"holds no runs of {e.name}")
        tab = e.table(runs)
        (out_dir / "tables" / f"{e.name}.txt").write_text(tab.to_text())
        (out_dir / "tables" / f"{e.name}.json").write_text(tab.to_json())
        fig_path = save_figure(e.plot(tab), out_dir / "figures" / _figure_name(e))
        claims = []
        for check in e.claims:
            try:
                claims.append((check(tab), e.name))
            except (KeyError, ValueError, ZeroDivisionError) as exc:
                claims.append((Claim(getattr(check, "__name__", "claim"), None, f"could not be checked ({exc})"), e.name))
        return ExperimentOutcome(e, options, sweep, tab.to_text(), fig_path, tuple(claims))
    except (ConfigError, KeyError, ValueError) as exc:
        return ExperimentOutcome(e, options, sweep, None, None, (), error=str(exc))


def _settings_line(e: Experiment, options: GridOptions) -> str:
    quick = options.quick
    r = e.resolve(options)
    parts = [f"{r.reps} repetitions"]
    if r.max_time is not None:
        parts.append(f"time limit {r.max_time:g} s")
    if r.worlds:
        parts.append(f"worlds {', '.join(r.worlds)}")
    if r.algorithms:
        parts.append(f"algorithms {', '.join(r.algorithms)}")
    if quick and e.quick.note:
        parts.append(e.quick.note)
    return "; ".join(parts)


def write_report(outcomes: list[ExperimentOutcome], quick: bool, elapsed: float, store_path: Path) -> str:
    """The Markdown report: settings, the claims with their verdicts, then each experiment's table and figure."""
    now = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    lines = ["# swarmforage: reproduction of the RepAtt study", "",
             f"- generated {now} by swarmforage {code_version()} on {os.cpu_count()} cores, "
             f"wall time {elapsed / 60:.1f} min",
             f"- mode: **{'quick' if quick else 'full'}**" +
             (" — fewer repetitions, coarser grids and shorter time limits than the study (below); verdicts are "
              "indicative only" if quick else " — the study's grids and 30 repetitions"),
             f"- ledger: `{store_path}` (query it with sqlite3; schema in docs/experiments.md)", ""]
    lines += ["## Claims", "", "| claim | experiment | verdict | measured |", "|---|---|---|---|"]
    for o in outcomes:
        for claim, name in o.claims:
            lines.append(f"| {claim.statement} | {name} | **{claim.verdict}** | {claim.measured} |")
        if o.error:
            lines.append(f"| (all claims of {o.experiment.name}) | {o.experiment.name} | **not measured** | {o.error} |")
    lines += ["", "## Experiments", ""]
    for o in outcomes:
        e = o.experiment
        s = o.sweep
        lines += [f"### {e.name} — {e.title}" + (f" (Fig. {e.figure})" if e.figure else ""), "",
                  f"- settings: {_settings_line(e, o.options)}",
                  f"- runs: {s.reused + s.added} of {s.total} stored ({s.added} new this time, {s.reused} reused)"
                  + (f"; **{s.failed} failed**" if s.failed else "")]
        lines += [f"  - failure: `{msg}`" for msg in s.errors]
        if o.figure is not None:
            lines += ["", f"![{e.name}](figures/{o.figure.name})"]
        if o.table_text:
            lines += ["", "```", o.table_text.rstrip(), "```"]
        if o.error:
            lines += ["", f"Table not available: {o.error}"]
        lines.append("")
    return "\n".join(lines)
