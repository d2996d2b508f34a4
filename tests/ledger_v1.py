"""The version-1 ledger writer, frozen as main had it before schema 2 (commit 342f55a), for the conversion tests.

Not collected (no ``test_`` prefix). Do not edit: it is the format old ledgers are in.
"""

from __future__ import annotations

import datetime as _dt
import json
import sqlite3
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Iterator

from swarmforage.config import ConfigError

__all__ = ["APPLICATION_ID", "SCHEMA_VERSION", "RUN_COLUMNS", "EXPORT_FORMATS", "StoredRun", "NewRun", "Store",
           "open_store", "export_runs"]

#: ``PRAGMA application_id`` of a swarmforage store: the ASCII bytes "SWFR".
APPLICATION_ID = 0x53574652
#: ``PRAGMA user_version``: bumped whenever the schema changes incompatibly.
SCHEMA_VERSION = 1

#: Columns of ``runs`` in order.
RUN_COLUMNS = ("run_key", "experiment", "labels_json", "rep", "config_key", "config_json", "seed",
               "t_90", "t_end", "censored", "result_json", "code_version", "finished_at")

_SCHEMA = """
CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE runs (
    run_key TEXT PRIMARY KEY,
    experiment TEXT NOT NULL,
    labels_json TEXT NOT NULL,
    rep INTEGER NOT NULL,
    config_key TEXT NOT NULL,
    config_json TEXT NOT NULL,
    seed INTEGER NOT NULL,
    t_90 REAL,
    t_end REAL,
    censored INTEGER NOT NULL,
    result_json TEXT NOT NULL,
    code_version TEXT NOT NULL,
    finished_at TEXT NOT NULL
);
CREATE INDEX runs_experiment ON runs (experiment);
"""

_SQLITE_MAGIC = b"SQLite format 3\x00"
#: File formats of :func:`export_runs`.
EXPORT_FORMATS = ("parquet", "csv")


@dataclass(frozen=True)
class NewRun:
    """A finished run on its way into the ledger (everything but ``finished_at``)."""

    run_key: str
    experiment: str
    labels_json: str
    rep: int
    config_key: str
    config_json: str
    seed: int
    t_90: float | None
    t_end: float | None
    censored: bool
    result_json: str
    code_version: str


@dataclass(frozen=True)
class StoredRun:
    """One row of ``runs`` as tables read it (``result`` only when asked for)."""

    run_key: str
    experiment: str
    labels: dict[str, Any]
    rep: int
    seed: int
    config_key: str
    t_90: float | None
    t_end: float | None
    censored: bool
    result: dict[str, Any] | None = None

    @property
    def time(self) -> float | None:
        """``t_90`` (s), or the time limit ``t_end`` for a censored run (a lower bound on its t_90)."""
        return self.t_end if self.censored else self.t_90


def _utc_now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="milliseconds")


def _inspect(path: Path) -> None:
    """Raise :class:`ConfigError` unless ``path`` is absent, empty or a compatible store; never writes."""
    if not path.exists() or path.stat().st_size == 0:
        return
    if path.is_dir():
        raise ConfigError("--store", str(path), "is a directory; must be a swarmforage store file")
    with path.open("rb") as fh:
        head = fh.read(len(_SQLITE_MAGIC))
    if head != _SQLITE_MAGIC:
        raise ConfigError("--store", str(path), "is not a swarmforage store (not an SQLite file); refusing to touch it")
    try:
        con = sqlite3.connect(f"{path.resolve().as_uri()}?mode=ro", uri=True)
        try:
            app = con.execute("PRAGMA application_id").fetchone()[0]
            version = con.execute("PRAGMA user_version").fetchone()[0]
        finally:
            con.close()
    except sqlite3.DatabaseError as exc:
        raise ConfigError("--store", str(path), f"is not a readable swarmforage store ({exc})") from None
    if app != APPLICATION_ID:
        raise ConfigError("--store", str(path),
                          f"is an SQLite database but not a swarmforage store (application_id {app:#x}, "
                          f"expected {APPLICATION_ID:#x}); refusing to touch it")
    if version != SCHEMA_VERSION:
        raise ConfigError("--store", str(path),
                          f"has store schema version {version}; this swarmforage reads version {SCHEMA_VERSION}")


class Store:
    """An open ledger. Use :func:`open_store`; close with :meth:`close` or ``with``."""

    def __init__(self, con: sqlite3.Connection, path: Path, readonly: bool):
        self._con = con
        self.path = path
        self.readonly = readonly

    # -- lifecycle ----------------------------------------------------------------
    def close(self) -> None:
        self._con.close()

    def __enter__(self) -> "Store":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- writing ------------------------------------------------------------------
    def add(self, runs: Iterable[NewRun]) -> int:
        """Insert a batch in one transaction; runs already present are ignored. Returns rows added."""
        if self.readonly:
            raise ConfigError("--store", str(self.path), "was opened read-only")
        now = _utc_now()
        rows = [(r.run_key, r.experiment, r.labels_json, int(r.rep), r.config_key, r.config_json, int(r.seed),
                 r.t_90, r.t_end, int(bool(r.censored)), r.result_json, r.code_version, now) for r in runs]
        if not rows:
            return 0
        before = self._con.total_changes
        self._con.execute("BEGIN IMMEDIATE")  # one transaction: all of the batch or none of it
        try:
            self._con.executemany(
                f"INSERT OR IGNORE INTO runs ({', '.join(RUN_COLUMNS)}) VALUES ({', '.join('?' * len(RUN_COLUMNS))})",
                rows)
        except BaseException:
            self._con.execute("ROLLBACK")
            raise
        self._con.execute("COMMIT")
        return self._con.total_changes - before

    # -- reading ------------------------------------------------------------------
    def keys(self, experiment: str | None = None) -> set[str]:
        """``run_key`` of every stored run (of one experiment namespace when given)."""
        if experiment is None:
            cur = self._con.execute("SELECT run_key FROM runs")
        else:
            cur = self._con.execute("SELECT run_key FROM runs WHERE experiment = ?", (experiment,))
        return {k for (k,) in cur}

    def count(self, experiment: str | None = None) -> int:
        if experiment is None:
            return self._con.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
        return self._con.execute("SELECT COUNT(*) FROM runs WHERE experiment = ?", (experiment,)).fetchone()[0]

    def experiments(self) -> list[str]:
        return [e for (e,) in self._con.execute("SELECT DISTINCT experiment FROM runs ORDER BY experiment")]

    def runs(self, experiment: str, with_results: bool = False) -> list[StoredRun]:
        """Every stored run of ``experiment``, ordered by ``run_key`` (independent of finishing order)."""
        cols = "run_key, experiment, labels_json, rep, seed, config_key, t_90, t_end, censored"
        if with_results:
            cols += ", result_json"
        cur = self._con.execute(f"SELECT {cols} FROM runs WHERE experiment = ? ORDER BY run_key", (experiment,))
        out = []
        for row in cur:
            out.append(StoredRun(run_key=row[0], experiment=row[1], labels=json.loads(row[2]), rep=row[3],
                                 seed=row[4], config_key=row[5], t_90=row[6], t_end=row[7], censored=bool(row[8]),
                                 result=json.loads(row[9]) if with_results else None))
        return out

    def rows(self, experiment: str | None = None) -> Iterator[dict[str, Any]]:
        """Raw ``runs`` rows as dicts of :data:`RUN_COLUMNS` (for export), ordered by ``run_key``."""
        where, args = ("WHERE experiment = ?", (experiment,)) if experiment else ("", ())
        cur = self._con.execute(f"SELECT {', '.join(RUN_COLUMNS)} FROM runs {where} ORDER BY run_key", args)
        for row in cur:
            yield dict(zip(RUN_COLUMNS, row))

    def meta(self) -> dict[str, str]:
        return dict(self._con.execute("SELECT key, value FROM meta"))


def open_store(path: str | Path, readonly: bool = False) -> Store:
    """Open (or, unless ``readonly``, create) the ledger at ``path``.

    Raises
    ------
    ConfigError
        The file exists but is not a swarmforage store of this schema version (the file is
        not modified), or ``readonly`` and the file does not exist.
    """
    from swarmforage.version import code_version

    p = Path(path)
    _inspect(p)
    exists = p.exists() and p.stat().st_size > 0
    if readonly:
        if not exists:
            raise ConfigError("--store", str(path), "does not exist (run an experiment with --store first)")
        con = sqlite3.connect(f"{p.resolve().as_uri()}?mode=ro", uri=True)
        return Store(con, p, readonly=True)
    if not p.parent.exists():
        raise ConfigError("--store", str(path), f"folder {p.parent} does not exist")
    # autocommit mode: every transaction below is explicit
    con = sqlite3.connect(str(p), timeout=30.0, isolation_level=None)
    try:
        con.execute("PRAGMA journal_mode=WAL")
        con.execute("PRAGMA synchronous=NORMAL")
        if not exists:
            con.execute("BEGIN IMMEDIATE")
            for statement in filter(str.strip, _SCHEMA.split(";")):
                con.execute(statement)
            con.execute(f"PRAGMA application_id = {APPLICATION_ID}")
            con.execute(f"PRAGMA user_version = {SCHEMA_VERSION}")
            con.executemany("INSERT INTO meta (key, value) VALUES (?, ?)",
                            [("app", "swarmforage"), ("schema_version", str(SCHEMA_VERSION)),
                             ("created_at", _utc_now()), ("created_by", code_version())])
            con.execute("COMMIT")
    except BaseException:
        con.close()
        raise
    return Store(con, p, readonly=False)


def export_runs(store: Store, path: str | Path, fmt: str = "parquet", experiment: str | None = None) -> int:
    """Write the ``runs`` rows (all, or one experiment's) to Parquet or CSV; returns the row count.

    Columns: :data:`RUN_COLUMNS`, then one ``label_<name>`` column per label name found
    (null where a run lacks that label), ordered by ``run_key``.
    """
    import pyarrow as pa

    if fmt not in EXPORT_FORMATS:
        raise ConfigError("--format", fmt, "must be one of " + ", ".join(EXPORT_FORMATS))
    out = Path(path)
    if not out.parent.exists():
        raise ConfigError("--out", str(path), f"folder {out.parent} does not exist")
    rows = list(store.rows(experiment))
    labels = [json.loads(r["labels_json"]) for r in rows]
    label_names = sorted({k for lab in labels for k in lab})
    columns: dict[str, list[Any]] = {c: [r[c] for r in rows] for c in RUN_COLUMNS}
    columns["censored"] = [bool(v) for v in columns["censored"]]
    for name in label_names:
        values = [lab.get(name) for lab in labels]
        kinds = {type(v) for v in values if v is not None}
        if len(kinds) > 1:  # mixed types (e.g. int and float): keep them comparable as text
            values = [None if v is None else str(v) for v in values]
        columns[f"label_{name}"] = values
    table = pa.table(columns)
    if fmt == "parquet":
        import pyarrow.parquet as pq

        pq.write_table(table, out)
    else:
        import pyarrow.csv as pcsv

        pcsv.write_csv(table, out)
    return len(rows)
