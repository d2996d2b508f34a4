"""Run digests: what an experiment's table reads of its runs, small enough to keep in a repository.

A full-size study runs for hours across sittings, and its ledger (about 1.3 KB a run, each
run's whole result) lives on one machine: a fresh machine starts it again from nothing. A
*digest* keeps, of every stored run of one experiment's grid, exactly what that experiment's
table reads -- ``t_90``, ``t_end``, ``censored`` -- with the run's grid labels, repetition, code
version and finishing time, in gzip'd CSV of about 10 bytes a run (measured: see
docs/reproduction.md). A sitting's progress can so be committed, and the next machine carries
on from it::

    swarmforage ledger digest study.sqlite --experiment gains --profile paper --out gains-paper-1.csv.gz
    swarmforage ledger restore gains-paper-*.csv.gz --into study.sqlite
    swarmforage experiment gains --profile paper --store study.sqlite     # runs only what is missing

Only experiments whose tables read no more than the times (``needs_results`` false: gains,
queue, foraging, robustness, vision-foraging) can be digested; scalability and vision-1d read
whole results and are refused, naming the field.

**Restoring recomputes, never trusts.** Each row's configuration, seed and run key are rebuilt
from the *current* grid (:func:`~.base.run_seed`, :func:`~.base.run_key`), so a digest restores
only runs the current code would make: a row whose configuration (the first
:data:`CONFIG_PREFIX` hex digits of its ``config_key``, kept in the row) is not the current grid
point's is refused with the row's line, labels and both keys (the configuration's defaults
changed since; those runs must be made again). A run the ledger already holds must agree on
``t_90``, ``t_end`` and ``censored`` (the simulator is deterministic, so a disagreement means
other code made one of them) or the restore stops before writing anything of that digest.

A restored run's stored result is the *lean* record ``{"censored", "config", "digest", "seed",
"t_90", "t_end", "version"}`` (``digest``: the file it came from): the tables, ``reproduce`` and
a resumed ``experiment`` read it like any run; its pick times and tracks are not kept, and are
reproducible from its stored configuration and seed.

File format (version :data:`DIGEST_VERSION`), gzip'd UTF-8 CSV whose first lines are comments::

    # swarmforage run digest 1
    # experiment: gains
    # options: {"algorithms":null,"max_time":null,"profile":"paper","quick":false,"reps":null,"worlds":null}
    # written: 2026-12-25T05:00:00Z by swarmforage 0.9.0 from study.sqlite, 12345 runs
    labels,config,rep,t_90,t_end,censored,code_version,finished_at
    "{""algorithm"":""A1m1d-R1m1d"",...}",3f0c9a1b2c3d4e5f,0,431.525,431.525,0,0.9.0,2026-12-21T01:35:12.345+00:00

one row per run in grid order; ``t_90`` / ``t_end`` in s as Python's shortest round-trip
``repr`` (so they come back bit for bit), empty for none; ``options`` the grid options
(:class:`~.base.GridOptions`) the runs were selected by. ``pandas.read_csv(path, comment="#")``
reads it.
"""

from __future__ import annotations

import csv
import dataclasses
import datetime as _dt
import gzip
import io
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator, Sequence

from ..atomic import atomic_path
from ..config import ConfigError
from ..store import NewRun, Store
from ..version import code_version
from .base import GridOptions, RunSpec, canonical_json
from .registry import get, names
from .tables import select_runs

__all__ = ["DIGEST_VERSION", "COLUMNS", "CONFIG_PREFIX", "DigestRow", "Digest", "digestible", "write_digest",
           "read_digest", "restore_digests", "RestoreReport"]

DIGEST_VERSION = 1
_MAGIC = f"# swarmforage run digest {DIGEST_VERSION}"
#: The CSV columns of a digest's runs.
COLUMNS = ("labels", "config", "rep", "t_90", "t_end", "censored", "code_version", "finished_at")
#: Hex digits of a run's ``config_key`` kept in its row (64 bits: a changed configuration is caught).
CONFIG_PREFIX = 16
#: Runs written to the ledger per transaction when restoring.
_BATCH = 2000


@dataclass(frozen=True)
class DigestRow:
    """One run of a digest: its grid labels (canonical JSON), configuration prefix, repetition and times (s)."""

    labels_json: str
    config_prefix: str
    rep: int
    t_90: float | None
    t_end: float | None
    censored: bool
    code_version: str
    finished_at: str  # ISO-8601 UTC with ms, as the ledger gives it


@dataclass(frozen=True)
class Digest:
    """A digest file read back: the experiment, the grid options its runs belong to, and its rows."""

    path: Path
    experiment: str
    options: GridOptions
    rows: list[DigestRow]


@dataclass(frozen=True)
class RestoreReport:
    """What :func:`restore_digests` did: runs added, runs the ledger held already (and agreed with)."""

    added: int
    present: int


def digestible() -> tuple[str, ...]:
    """The registered experiments whose tables read only the times, so a digest can feed them."""
    return tuple(n for n in names() if not get(n).needs_results)


def _experiment(name: str, field: str):
    experiment = get(name) if name in names() else None
    if experiment is None or experiment.needs_results:
        why = "reads whole results in its table, which a digest does not keep; " if experiment else ""
        raise ConfigError(field, name, f"{why}must be one of {', '.join(digestible())}")
    return experiment


def _options_json(options: GridOptions) -> str:
    return canonical_json({k: list(v) if isinstance(v, tuple) else v for k, v in dataclasses.asdict(options).items()})


def _options_of(text: str, where: str) -> GridOptions:
    try:
        data = json.loads(text)
        if not isinstance(data, dict) or set(data) != {f.name for f in dataclasses.fields(GridOptions)}:
            raise ValueError("must name exactly the fields " + ", ".join(f.name for f in dataclasses.fields(GridOptions)))
        fields: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v for k, v in data.items()}
        return GridOptions(**fields)
    except (ValueError, TypeError) as exc:
        raise ConfigError(where, text, f"is not a digest's grid options ({exc})") from None


def _number(x: float | None) -> str:
    return "" if x is None else repr(float(x))


def _number_of(text: str, where: str) -> float | None:
    if text == "":
        return None
    try:
        return float(text)
    except ValueError:
        raise ConfigError(where, text, "must be a number of seconds or empty") from None


# --------------------------------------------------------------------------- writing
def write_digest(store: Store, name: str, out: str | Path, options: GridOptions | None = None,
                 after: Sequence[str | Path] = ()) -> int:
    """Write the digest of the stored runs of experiment ``name`` in the grid of ``options`` to ``out``.

    ``after``: earlier digests of the same experiment and options, whose runs are left out (so
    each sitting's file holds only its own runs). Returns the runs written; a selection of none
    is an error (no file is written), and an existing ``out`` is replaced only on success.
    """
    experiment = _experiment(name, "--experiment")
    options = options or GridOptions()
    done: set[tuple[str, int]] = set()
    for earlier in after:
        d = read_digest(earlier)
        if d.experiment != name or d.options != options:
            raise ConfigError("--after", str(earlier), f"is a digest of {d.experiment} {_options_json(d.options)}, "
                                                       f"not of {name} {_options_json(options)}")
        done.update((r.labels_json, r.rep) for r in d.rows)
    order = {canonical_json(dict(p.labels)): i for i, p in enumerate(experiment.points(options))}
    provenance = store.provenance(experiment.namespace)
    runs = [r for r in select_runs(experiment, store, options) if (canonical_json(r.labels), r.rep) not in done]
    if not runs:
        raise ConfigError("--store", str(store.path), f"holds no runs of {name} {_options_json(options)}"
                          + (" that the --after digests lack" if after else ""))
    runs.sort(key=lambda r: (order[canonical_json(r.labels)], r.rep))
    header = [_MAGIC, f"# experiment: {name}", f"# options: {_options_json(options)}",
              f"# written: {_dt.datetime.now(_dt.timezone.utc).strftime('%Y-%m-%dT%H:%M:%SZ')} by swarmforage "
              f"{code_version()} from {Path(store.path).name}, {len(runs)} runs"]
    with atomic_path(out) as tmp:  # an existing digest is kept if anything fails
        with open(tmp, "wb") as raw, gzip.GzipFile(fileobj=raw, mode="wb", compresslevel=9, mtime=0) as z:
            text = io.TextIOWrapper(z, encoding="utf-8", newline="")
            text.write("\n".join(header) + "\n")
            writer = csv.writer(text, lineterminator="\n")
            writer.writerow(COLUMNS)
            for r in runs:
                version, finished = provenance[r.run_key]
                writer.writerow((canonical_json(r.labels), r.config_key[:CONFIG_PREFIX], r.rep, _number(r.t_90),
                                 _number(r.t_end), int(r.censored), version, finished))
            text.flush()
            text.detach()
    return len(runs)


# --------------------------------------------------------------------------- reading
def _lines(path: Path) -> Iterator[str]:
    try:
        with gzip.open(path, "rt", encoding="utf-8", newline="") as f:
            yield from f
    except (OSError, EOFError, UnicodeDecodeError) as exc:
        raise ConfigError("DIGEST", str(path), f"is not a readable gzip'd run digest ({exc})") from None


def read_digest(path: str | Path) -> Digest:
    """Read a digest written by :func:`write_digest`; anything malformed is a :class:`ConfigError` naming the line."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError("DIGEST", str(path), "does not exist or is not a file")
    lines = _lines(path)
    head = [next(lines, "").rstrip("\n") for _ in range(4)]
    if head[0] != _MAGIC:
        raise ConfigError("DIGEST", str(path), f"does not start with {_MAGIC!r} (found {head[0][:60]!r})")
    fields = {}
    for i, line in enumerate(head[1:], start=2):
        key, sep, value = line[2:].partition(": ")
        if not line.startswith("# ") or not sep:
            raise ConfigError(f"{path} line {i}", line[:60], "must be a '# key: value' header line")
        fields[key] = value
    experiment = fields.get("experiment", "")
    _experiment(experiment, f"{path} line 2 (experiment)")
    options = _options_of(fields.get("options", ""), f"{path} line 3 (options)")
    reader = csv.reader(lines)
    if tuple(next(reader, ())) != COLUMNS:
        raise ConfigError(f"{path} line 5", "columns", "must be " + ",".join(COLUMNS))
    rows = []
    for n, cells in enumerate(reader, start=6):
        where = f"{path} line {n}"
        if len(cells) != len(COLUMNS):
            raise ConfigError(where, ",".join(cells)[:80], f"must have the {len(COLUMNS)} columns " + ",".join(COLUMNS))
        labels, prefix, rep, t90, tend, cens, version, finished = cells
        if not rep.isdigit() or cens not in ("0", "1"):
            raise ConfigError(where, f"rep={rep} censored={cens}", "rep must be an integer >= 0 and censored 0 or 1")
        rows.append(DigestRow(labels, prefix, int(rep), _number_of(t90, f"{where} (t_90)"),
                              _number_of(tend, f"{where} (t_end)"), cens == "1", version, finished))
    return Digest(path, experiment, options, rows)


# --------------------------------------------------------------------------- restoring
def _lean_result(spec: RunSpec, row: DigestRow, source: str) -> str:
    """The stored result of a restored run: its times, configuration, seed and version, and where it came from."""
    return canonical_json({"censored": row.censored, "config": json.loads(spec.config_json), "digest": source,
                           "seed": spec.seed, "t_90": row.t_90, "t_end": row.t_end, "version": row.code_version})


def _new_run(spec: RunSpec, row: DigestRow, source: str) -> tuple[NewRun, str]:
    """The ledger row of a restored run, with the time it first finished at."""
    return (NewRun(run_key=spec.run_key, experiment=spec.experiment, labels_json=spec.labels_json, rep=spec.rep,
                   config_key=spec.config_key, config_json=spec.config_json, seed=spec.seed, t_90=row.t_90,
                   t_end=row.t_end, censored=row.censored, result_json=_lean_result(spec, row, source),
                   code_version=row.code_version), row.finished_at)


def _checked_runs(digest: Digest, store: Store) -> tuple[list[tuple[RunSpec, DigestRow]], int]:
    """The new runs of ``digest`` (their grid runs and rows) and how many the ledger already holds.

    Raises before anything is written when a row is not a point of the current grid, was made
    with another configuration, repeats, or disagrees with the run the ledger holds.
    """
    experiment = get(digest.experiment)
    specs = {(s.labels_json, s.rep): s for s in experiment.specs(digest.options)}
    chosen: dict[str, tuple[int, RunSpec, DigestRow]] = {}
    for n, row in enumerate(digest.rows, start=6):
        where = f"{digest.path} line {n}"
        spec = specs.get((row.labels_json, row.rep))
        if spec is None:
            raise ConfigError(where, f"{row.labels_json} rep {row.rep}", f"is not a run of the current "
                              f"{digest.experiment} grid {_options_json(digest.options)}")
        if spec.config_key[:CONFIG_PREFIX] != row.config_prefix:
            raise ConfigError(where, row.labels_json, f"was run with configuration {row.config_prefix}…, but the "
                              f"current grid's is {spec.config_key[:CONFIG_PREFIX]}… (its defaults changed since): "
                              "these runs must be made again, not restored")
        if spec.run_key in chosen:
            raise ConfigError(where, f"{row.labels_json} rep {row.rep}", f"repeats line {chosen[spec.run_key][0]}")
        chosen[spec.run_key] = (n, spec, row)
    held = {r.run_key: r for r in store.runs(experiment.namespace, config_keys={s.config_key for _, s, _ in
                                                                                  chosen.values()})}
    out = []
    for key, (n, spec, row) in chosen.items():
        old = held.get(key)
        if old is None:
            out.append((spec, row))
        elif (old.t_90, old.t_end, old.censored) != (row.t_90, row.t_end, row.censored):
            raise ConfigError(f"{digest.path} line {n}", f"t_90={row.t_90} t_end={row.t_end} censored={row.censored}",
                              f"disagrees with the ledger's run ({old.t_90}, {old.t_end}, {old.censored}) of "
                              f"{row.labels_json} rep {row.rep}: other code made one of them")
    return out, len(chosen) - len(out)


def restore_digests(paths: Iterable[str | Path], store: Store,
                    progress: Callable[[int, int], None] | None = None) -> RestoreReport:
    """Add the runs of the digests at ``paths`` that ``store`` lacks (see the module docstring for the checks).

    Each digest is checked whole before any of its runs is written; ``progress(done, total)``
    is called after each batch of a digest's new runs.
    """
    added = present = 0
    for path in paths:
        digest = read_digest(path)
        runs, held = _checked_runs(digest, store)
        present += held
        if runs and progress is not None:
            progress(0, len(runs))
        for i in range(0, len(runs), _BATCH):  # each batch's results made as it is written (they hold the config)
            added += store.add_finished([_new_run(spec, row, digest.path.name) for spec, row in runs[i:i + _BATCH]])
            if progress is not None:
                progress(min(i + _BATCH, len(runs)), len(runs))
    return RestoreReport(added, present)
