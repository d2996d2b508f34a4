"""Reproduce the study: run every experiment, write every table and figure and a Markdown report.

The report states each of the study's claims (:mod:`.claims`: the quantitative statements of
its section IV and figure captions) with the study's number, ours with its 95 % CI, the
verdict (:data:`.claim_rules.VERDICTS`) and the rule that decided it, one column pair per profile:
``paper`` (the study's text) and ``original`` (the authors' code), so a reader sees what each
gives. Under ``quick`` every experiment uses its :class:`~.base.QuickSettings` (fewer
repetitions, coarser grids, shorter time limits), and the report lists them, so its verdicts
are indicative only.

Output folder::

    results.sqlite                  the ledger (unless another store is given)
    tables/NAME[_PROFILE].txt|.json each experiment's table (no suffix for the paper profile)
    figures/figN_NAME[_PROFILE].png each experiment's figure
    report.md
"""

from __future__ import annotations

import datetime as _dt
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

from ..config import PROFILES, ConfigError
from ..executors import Executor
from ..store import Store, open_store
from ..version import code_version
from .base import Experiment, GridOptions
from .claim_rules import VERDICTS
from .claims import ClaimResult, check_claims, claims_of
from .figures import save_figure
from .registry import get, names
from .sweep import Progress, SweepReport, run_sweep
from .tables import select_runs

__all__ = ["ExperimentOutcome", "reproduce", "write_report"]


@dataclass(frozen=True)
class ExperimentOutcome:
    """What reproducing one experiment under one profile produced."""

    experiment: Experiment
    options: GridOptions
    sweep: SweepReport
    table_text: str | None
    figure: Path | None
    claims: tuple[ClaimResult, ...]
    error: str | None = None

    @property
    def profile(self) -> str:
        return self.options.profile


def _suffix(profile: str) -> str:
    return "" if profile == "paper" else f"_{profile}"


def _figure_name(e: Experiment, profile: str = "paper") -> str:
    fig = e.figure.replace("/", "-") if e.figure else "x"
    return f"fig{fig}_{e.name}{_suffix(profile)}.png"


def reproduce(out: str | Path, executor_factory: Callable[[], Executor], quick: bool = False,
              store: str | Path | None = None, experiments: tuple[str, ...] | None = None,
              progress: Callable[[Progress], None] | None = None, reps: int | None = None,
              max_time: float | None = None, profiles: Sequence[str] = ("paper",),
              prepare: Callable[[Experiment, Store, GridOptions], None] | None = None,
              stored_only: bool = False) -> Path:
    """Run ``experiments`` (default: all registered) under each of ``profiles`` into ``store``; write tables,
    figures and the report.

    ``reps`` and ``max_time`` (s), when given, replace every experiment's own (quick) values.
    ``prepare(experiment, store, options)``, when given, is called before each sweep (the CLI
    plans missing ALNS routes there, with progress).

    ``stored_only``: run nothing; report each experiment whose runs are all in ``store`` and list
    the others as incomplete, with how many of their runs are stored (a report of a ledger that a
    long full-size study is still filling; the store is opened read-only, so the study may keep
    writing to it).

    Returns the report's path. Interrupting (Ctrl-C) keeps the finished runs; rerunning
    continues.
    """
    profiles = tuple(dict.fromkeys(profiles))
    for p in profiles:
        if p not in PROFILES:
            raise ConfigError("--profiles", p, "must be among " + ", ".join(PROFILES))
    if not profiles:
        raise ConfigError("--profiles", "", "must name at least one of " + ", ".join(PROFILES))
    out_dir = Path(out)
    if out_dir.exists() and not out_dir.is_dir():
        raise ConfigError("--out", str(out), "must be a folder")
    (out_dir / "tables").mkdir(parents=True, exist_ok=True)
    (out_dir / "figures").mkdir(parents=True, exist_ok=True)
    store_path = Path(store) if store else out_dir / "results.sqlite"
    chosen = [get(n) for n in (experiments or names())]
    outcomes: list[ExperimentOutcome] = []
    started = time.monotonic()
    if stored_only:
        if not store_path.is_file():
            raise ConfigError("--store", str(store_path), "must be an existing ledger with --stored-only")
    else:
        with open_store(store_path):  # refuse an unwritable ledger (or a second writer) before any run
            pass
    for profile in profiles:
        for e in chosen:
            options = GridOptions(quick=quick, reps=reps, max_time=max_time, profile=profile)
            if stored_only:
                report = _stored_sweep(e, store_path, options)
                outcomes.append(_tabulate(e, options, report, store_path, out_dir) if report.complete else
                                _incomplete(e, options, report))
                continue
            with open_store(store_path) as st:
                if prepare is not None:
                    prepare(e, st, options)
                report = run_sweep(e, st, executor_factory(), options, progress=progress)
            if report.interrupted:
                raise KeyboardInterrupt
            outcomes.append(_tabulate(e, options, report, store_path, out_dir))
    path = out_dir / "report.md"
    path.write_text(write_report(outcomes, quick, time.monotonic() - started, store_path))
    return path


def _stored_sweep(e: Experiment, store_path: Path, options: GridOptions) -> SweepReport:
    """What a sweep of ``e`` would find in the ledger now, without running anything: its runs and how
    many of them are stored."""
    keys = {s.run_key for s in e.specs(options)}
    with open_store(store_path, readonly=True) as st:
        stored = len(keys & st.keys(e.namespace))
    return SweepReport(e.name, len(keys), stored, 0, 0, 0.0)


def _incomplete(e: Experiment, options: GridOptions, sweep: SweepReport) -> ExperimentOutcome:
    """An experiment left out of a ``stored_only`` report because the ledger lacks some of its runs."""
    why = (f"incomplete in the ledger: {sweep.reused:,} of {sweep.total:,} runs stored (a report with "
           "--stored-only runs nothing; run the experiment into the same ledger to finish it)")
    return ExperimentOutcome(e, options, sweep, None, None, (), error=why)


def _tabulate(e: Experiment, options: GridOptions, sweep: SweepReport, store_path: Path, out_dir: Path) -> ExperimentOutcome:
    suffix = _suffix(options.profile)
    try:
        with open_store(store_path, readonly=True) as st:
            runs = select_runs(e, st, options)
        if not runs:
            raise ConfigError("store", str(store_path), f"holds no runs of {e.name}")
        tab = e.table(runs)
        (out_dir / "tables" / f"{e.name}{suffix}.txt").write_text(tab.to_text())
        (out_dir / "tables" / f"{e.name}{suffix}.json").write_text(tab.to_json())
        fig_path = save_figure(e.plot(tab), out_dir / "figures" / _figure_name(e, options.profile))
        return ExperimentOutcome(e, options, sweep, tab.to_text(), fig_path, tuple(check_claims(e.name, tab)))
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


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def _summary(outcomes: list[ExperimentOutcome], profiles: Sequence[str]) -> list[str]:
    """'What reproduces and what does not': counts per profile and the claims that differ."""
    lines = ["## What reproduces and what does not", ""]
    for p in profiles:
        results = [c for o in outcomes if o.profile == p for c in o.claims]
        counts = {v: sum(c.finding.verdict == v for c in results) for v in VERDICTS}
        differ = [c.claim.key for c in results if c.finding.verdict == "differs"]
        lines.append(f"- **{p}** profile, {len(results)} claims: {counts['agrees']} agree, {counts['differs']} differ, "
                     f"{counts['undecided']} undecided (the 95 % CI cannot tell), {counts['not measured']} not measured, "
                     f"{counts['not testable']} not testable here" + (f"; differ: {', '.join(differ)}" if differ else ""))
        incomplete = [(o, len(claims_of(o.experiment.name))) for o in outcomes
                      if o.profile == p and not o.claims and not o.sweep.complete]
        if incomplete:
            lines.append(f"  - incomplete in the ledger under {p}, so not in these counts: " + ", ".join(
                f"{o.experiment.name} ({k} claims; {o.sweep.reused:,} of {o.sweep.total:,} runs stored)"
                for o, k in incomplete))
        left_out = _left_out(outcomes, p)
        if left_out:
            lines.append(f"  - not in this report under {p}: " + ", ".join(f"{n} ({k} claims)" for n, k in left_out)
                         + " — run them into the same ledger and rerun `reproduce` to add their verdicts")
    lines += ["", "Verdicts: *agrees* / *differs* — our 95 % CI (with the rule's stated margin) supports / contradicts the "
                  "study's statement; *undecided* — the CI holds both (more repetitions would decide); *not measured* — "
                  "the runs lack a world, size or grid the statement needs, or censored runs leave it open; *not "
                  "testable* — the statement has no quantity these runs record (the rule says why)."]
    return lines + [""]


def _left_out(outcomes: list[ExperimentOutcome], profile: str) -> list[tuple[str, int]]:
    """The registered experiments with claims that this report did not run under ``profile``, with their
    claim counts (a report of some experiments must not read as a report of the study)."""
    covered = {o.experiment.name for o in outcomes if o.profile == profile}
    return [(n, len(claims_of(n))) for n in names() if claims_of(n) and n not in covered]


#: The full-study timings that ``benchmarks/bench_study_time.py --record`` measured (shipped with the package).
STUDY_TIME_RECORD = Path(__file__).with_name("study_time.json")


def _duration(seconds: float) -> str:
    """``-`` for nothing, minutes below two hours, else hours."""
    if not seconds:
        return "-"
    return f"{seconds / 60:.1f} min" if seconds < 7200 else f"{seconds / 3600:.2f} h"


def _timings(outcomes: list[ExperimentOutcome]) -> list[str]:
    """'How long it took': per experiment and profile, this run's wall time, new runs and runs/s,
    then the recorded full-size timings of the whole study, if the package has them."""
    import json

    lines = ["## How long it took", "",
             "This reproduction, per experiment (wall time of its sweep; runs already in the ledger cost nothing):", "",
             "| experiment | profile | new runs | wall time | runs/s |", "|---|---|---|---|---|"]
    for o in outcomes:
        s = o.sweep
        rate = f"{s.added / s.elapsed:.2f}" if s.elapsed > 0 and s.added else "-"
        lines.append(f"| {o.experiment.name} | {o.profile} | {s.added} | {s.elapsed / 60:.1f} min | {rate} |")
    lines.append("")
    try:
        record = json.loads(STUDY_TIME_RECORD.read_text())
    except (OSError, ValueError):
        return lines
    lines += [f"The whole study at full size (`benchmarks/bench_study_time.py`, {record['cores']} cores, "
              f"{record['workers']} workers, profile {record['profile']}, swarmforage {record['version']}, "
              f"measured {record['date']}):", "",
              "| experiment | runs | wall time | runs/s | note |", "|---|---|---|---|---|"]
    for row in record["rows"]:
        rate = f"{row['runs_per_s']:.2f}" if row["runs_per_s"] else "-"
        lines.append(f"| {row['experiment']} | {row['runs']} | {_duration(row['wall_s'])} | {rate} | "
                     f"{row.get('note', '')} |")
    lines += [f"| total | | {_duration(record['total_s'])} | | |", ""]
    return lines


def write_report(outcomes: list[ExperimentOutcome], quick: bool, elapsed: float, store_path: Path) -> str:
    """The Markdown report: settings, the study's claims with ours and the verdicts per profile, then each
    experiment's table and figure."""
    now = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    profiles = list(dict.fromkeys(o.profile for o in outcomes)) or ["paper"]
    lines = ["# swarmforage: reproduction of the RepAtt study", "",
             f"- generated {now} by swarmforage {code_version()} on {os.cpu_count()} cores, "
             f"wall time {elapsed / 60:.1f} min",
             f"- mode: **{'quick' if quick else 'full'}**" +
             (" — fewer repetitions, coarser grids and shorter time limits than the study (below); verdicts are "
              "indicative only" if quick else " — the study's grids and 30 repetitions"),
             "- profiles: " + ", ".join(f"**{p}**" for p in profiles) +
             " (paper = the study's text, original = the authors' code; the switches are in the README)",
             f"- ledger: `{store_path}` (query it with sqlite3; schema in docs/experiments.md)", ""]
    lines += _summary(outcomes, profiles)
    lines += _timings(outcomes)
    lines += ["## The study's claims", "",
              "Every quantitative statement of the study's section IV and figure captions. Ours: value [95 % CI]; "
              "`>=` / `<=` where censored runs (or a subset of the worlds) make it a bound. Each claim's verdict "
              "follows the rule in its row; the notes give the reading used where the study's words are ambiguous "
              "and the other reading's verdict.", ""]
    head = "| claim | the study | " + " | ".join(f"ours ({p}) | verdict ({p})" for p in profiles) + " | rule |"
    by_key = {(o.profile, c.claim.key): c for o in outcomes for c in o.claims}
    errors = {(o.profile, o.experiment.name): o.error for o in outcomes if o.error}
    for e in dict.fromkeys(o.experiment for o in outcomes):
        claims = claims_of(e.name)
        if not claims:
            continue
        lines += [f"### {e.name}" + (f" (the study's Fig. {e.figure})" if e.figure else ""), "", head,
                  "|---|---|" + "---|---|" * len(profiles) + "---|"]
        notes = []
        for claim in claims:
            cells = [_cell(claim.statement), _cell(claim.study)]
            for p in profiles:
                r = by_key.get((p, claim.key))
                if r is None:
                    why = errors.get((p, e.name), "not run")
                    cells += ["-", "**not measured**"]
                    notes.append(f"- {claim.key} ({p}): {why}")
                    continue
                cells += [_cell(r.finding.ours), f"**{r.finding.verdict}**"]
                if r.finding.note:
                    notes.append(f"- {claim.key} ({p}): {r.finding.note}")
            cells.append(_cell(claim.rule))
            lines.append(f"| {claim.key}: " + " | ".join(cells) + " |")
            verdicts = {p: by_key[(p, claim.key)].finding.verdict for p in profiles if (p, claim.key) in by_key}
            if {"agrees", "differs"} <= set(verdicts.values()):
                agree = [p for p, v in verdicts.items() if v == "agrees"]
                notes.append(f"- {claim.key}: agrees under {', '.join(agree)} only: the profile switches (the study's "
                             "text against its code; README, Profiles) change this result"
                             + (", unless it is the sampling noise of the quick settings" if quick else ""))
        lines += [""] + (["Notes:", ""] + notes + [""] if notes else [])
    lines += ["## Experiments", ""]
    for o in outcomes:
        e = o.experiment
        s = o.sweep
        lines += [f"### {e.name} ({o.profile}) — {e.title}" + (f" (the study's Fig. {e.figure})" if e.figure else ""),
                  "",
                  f"- settings: {_settings_line(e, o.options)}",
                  f"- runs: {s.reused + s.added} of {s.total} stored ({s.added} new this time, {s.reused} reused)"
                  + (f"; **{s.failed} failed**" if s.failed else "")]
        lines += [f"  - failure: `{msg}`" for msg in s.errors]
        if o.figure is not None:
            lines += ["", f"![{e.name} ({o.profile})](figures/{o.figure.name})"]
        if o.table_text:
            lines += ["", "```", o.table_text.rstrip(), "```"]
        if o.error:
            lines += ["", f"Table not available: {o.error}"]
        lines.append("")
    return "\n".join(lines)
