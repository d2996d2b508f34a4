"""The results ledger: one SQLite file holding every finished run of every experiment.

Only the coordinating process writes, in batched transactions (``INSERT OR IGNORE``, so a
run is stored at most once whatever happens). The file is in WAL mode with
``synchronous=NORMAL``: a committed batch survives ``kill -9`` of the coordinator, a batch in
progress is rolled back, so a crash loses at most the runs not yet committed and never
corrupts or duplicates anything. A writer holds an exclusive ``flock`` on the file for as long
as it is open, so a second writer is refused at once (one line) instead of computing runs the
first one is already computing.

Schema version 2 (``PRAGMA application_id`` = :data:`APPLICATION_ID`, ``PRAGMA user_version``
= :data:`SCHEMA_VERSION`) stores what repeats once and results packed
(:mod:`swarmforage.result_packing`), about 1.3 KB a simulation run instead of 9 KB::

    configs(config_key TEXT PRIMARY KEY,      -- sha256 of config_json
            config_json TEXT)                 -- the full resolved configuration, canonical JSON
    points(point INTEGER PRIMARY KEY,         -- one grid point of one experiment namespace
           experiment TEXT,                   -- namespace of the seeds (e.g. "foraging")
           config_key TEXT,                   -- -> configs
           labels_json TEXT)                  -- grid coordinates, e.g. {"algorithm":"rw","world":"One50m"}
    layouts(layout INTEGER PRIMARY KEY, layout_json TEXT)  -- shapes of packed results
    runs(run_key,                             -- sha256 of {"config": <config>, "seed": <seed>}: 32-byte BLOB
                                              --   (TEXT if it is not 64 lower-case hex digits)
         point INTEGER,                       -- -> points
         rep INTEGER,                         -- repetition index, 0-based
         seed INTEGER,                        -- < 2**63, from (experiment, config_key, rep)
         t_90 REAL,                           -- s; NULL when censored (or not a foraging run)
         t_end REAL,                          -- s; simulated time at the end of the run (the limit if censored)
         censored INTEGER,                    -- 1 when the run hit its time limit before t_90
         code_version TEXT,                   -- version that produced the result
         finished_at,                         -- INTEGER ms since 1970 UTC (TEXT if converted text does not fit)
         layout INTEGER,                      -- -> layouts; NULL: result is zlib-compressed JSON text
         result BLOB)                         -- packed result (see result_packing)
    meta(key TEXT PRIMARY KEY, value TEXT)    -- app, schema_version, created_at, created_by[, converted_from]
    collected(run_key TEXT PRIMARY KEY,       -- per-step data of a run (swarmforage.collect), when asked for
              data BLOB)                      --   zlib JSON of the long columns (collect.encode_collected)
    metrics(run_key TEXT, name TEXT,          -- end-of-run custom metrics (swarmforage.metrics)
            value REAL,                       --   NULL when the metric gave None or a non-finite number
            PRIMARY KEY (run_key, name))
    plugins(experiment TEXT, plugin TEXT,     -- the plug-ins (controller, noise form, detector) whose code
            identity TEXT,                    --   made an experiment's runs: "noise form laplace" and the
            PRIMARY KEY (experiment, plugin)) --   16-hex identity of its code's source (Plugins.identities)

``collected``, ``metrics`` and ``plugins`` were added to schema 2 later: they are optional tables
(:data:`EXTRA_TABLES`), created by a writable :func:`open_store` when missing, so older
version-2 ledgers gain them on their next write and read as having none before that (no
version bump: nothing of the existing tables changed, and every reader of version 2 works on
both).

:data:`RUN_COLUMNS` are the columns of a run as :meth:`Store.rows` and :func:`export_runs` give
them (version 1's table, rebuilt exactly). A version-1 ledger (swarmforage before schema 2)
opens read-only as it is, and :func:`convert_ledger` (``swarmforage ledger convert OLD NEW``)
copies it into version 2, checking every row comes back identical.

Every :func:`open_store`, for reading as for writing, checks the file's integrity first
(:func:`check_integrity`: SQLite's ``PRAGMA quick_check`` and the schema's invariants, once per
state of the file in a process) and refuses a damaged ledger with one line naming what is
wrong and how many runs still read; contents that do not decode while reading (a result blob,
labels or a configuration) raise a one-line :class:`~swarmforage.config.ConfigError` naming the
run. :func:`check_ledger` (``swarmforage ledger check``) also decodes every run, and
:func:`recover_ledger` (``swarmforage ledger recover OLD NEW``) copies every intact run of a
damaged ledger into a new one.

A file that is not such a store, or has another schema version, raises
:class:`~swarmforage.config.ConfigError` and is left untouched: it is inspected read-only
before anything is written. A ledger in a folder that cannot be written (so SQLite cannot
create its ``-wal``/``-shm`` files) is read as an immutable file; a ledger that cannot be
written is refused by a writable :func:`open_store` before anything else happens.
"""

from __future__ import annotations

import datetime as _dt
import fcntl
import hashlib
import json
import math
import os
import re
import sqlite3
import threading
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Iterator, Mapping

from .config import ConfigError
from .result import result_row
from .result_packing import compress_text, decompress_text, pack, unpack

__all__ = ["APPLICATION_ID", "SCHEMA_VERSION", "READABLE_VERSIONS", "RUN_COLUMNS", "EXPORT_FORMATS", "StoredRun",
           "NewRun", "Store", "open_store", "export_runs", "export_collected", "convert_ledger", "EXTRA_TABLES",
           "check_integrity", "check_ledger", "recover_ledger", "LedgerCheck", "runs_frame"]

#: ``PRAGMA application_id`` of a swarmforage store: the ASCII bytes "SWFR".
APPLICATION_ID = 0x53574652
#: ``PRAGMA user_version`` of the ledgers this version writes.
SCHEMA_VERSION = 2
#: Schema versions :func:`open_store` reads (1 read-only; convert it to write).
READABLE_VERSIONS = (1, 2)

#: Columns of a run as rows and exports give them.
RUN_COLUMNS = ("run_key", "experiment", "labels_json", "rep", "config_key", "config_json", "seed",
               "t_90", "t_end", "censored", "result_json", "code_version", "finished_at")

_SCHEMA = """
CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE configs (config_key TEXT PRIMARY KEY, config_json TEXT NOT NULL);
CREATE TABLE points (
    point INTEGER PRIMARY KEY,
    experiment TEXT NOT NULL,
    config_key TEXT NOT NULL REFERENCES configs (config_key),
    labels_json TEXT NOT NULL,
    UNIQUE (experiment, config_key, labels_json)
);
CREATE TABLE layouts (layout INTEGER PRIMARY KEY, layout_json TEXT NOT NULL UNIQUE);
CREATE TABLE runs (
    run_key BLOB,
    point INTEGER NOT NULL REFERENCES points (point),
    rep INTEGER NOT NULL,
    seed INTEGER NOT NULL,
    t_90 REAL,
    t_end REAL,
    censored INTEGER NOT NULL,
    code_version TEXT NOT NULL,
    finished_at NOT NULL,
    layout INTEGER REFERENCES layouts (layout),
    result BLOB NOT NULL,
    UNIQUE (point, rep, seed)
);
"""

#: Optional tables of schema 2, created when missing (see the module docstring).
EXTRA_TABLES = """
CREATE TABLE IF NOT EXISTS collected (run_key TEXT PRIMARY KEY, data BLOB NOT NULL);
CREATE TABLE IF NOT EXISTS metrics (run_key TEXT NOT NULL, name TEXT NOT NULL, value REAL,
                                    PRIMARY KEY (run_key, name));
CREATE TABLE IF NOT EXISTS plugins (experiment TEXT NOT NULL, plugin TEXT NOT NULL, identity TEXT NOT NULL,
                                    PRIMARY KEY (experiment, plugin));
"""

#: Values per ``IN (...)`` list of a query (below SQLite's oldest limit of 999 variables).
_IN_BATCH = 500
#: Page size (bytes) of new ledgers.
PAGE_SIZE = 32768
_SQLITE_MAGIC = b"SQLite format 3\x00"
#: File formats of :func:`export_runs`.
EXPORT_FORMATS = ("parquet", "csv")
_HEX_KEY = re.compile(r"^[0-9a-f]{64}$")
_EPOCH = _dt.datetime(1970, 1, 1, tzinfo=_dt.timezone.utc)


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
    collected: bytes | None = None  # per-step data (swarmforage.collect.encode_collected), if collected
    metrics: dict[str, float | None] | None = None  # custom metrics (swarmforage.metrics), if any


@dataclass(frozen=True)
class StoredRun:
    """One stored run as tables read it (``result`` only when asked for; ``labels`` is shared, do not change it)."""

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
    metrics: dict[str, float | None] | None = None  # stored custom metrics of the run (None: none stored)

    @property
    def time(self) -> float | None:
        """``t_90`` (s), or the time limit ``t_end`` for a censored run (a lower bound on its t_90)."""
        return self.t_end if self.censored else self.t_90


# --------------------------------------------------------------------------- column codecs
def _standard_key(config_json: str, seed: int) -> str:
    """The run key every experiment gives a run: sha256 of ``{"config":<config>,"seed":<seed>}`` (see experiments.base)."""
    return hashlib.sha256(('{"config":' + config_json + ',"seed":' + str(int(seed)) + "}").encode()).hexdigest()


def _key_in(key: str, config_json: str, seed: int) -> str | bytes | None:
    """``NULL`` for the standard key (it is recomputed on reading); else its 32 bytes if hex, else the text."""
    if key == _standard_key(config_json, seed):
        return None
    return bytes.fromhex(key) if _HEX_KEY.match(key) else key


class _Keys:
    """Rebuilds run keys of one configuration fast (the hash of the common prefix is computed once)."""

    def __init__(self, config_json: str):
        self._prefix = hashlib.sha256(('{"config":' + config_json + ',"seed":').encode())

    def __call__(self, stored: str | bytes | None, seed: int) -> str:
        if stored is None:
            h = self._prefix.copy()
            h.update((str(int(seed)) + "}").encode())
            return h.hexdigest()
        return stored.hex() if isinstance(stored, bytes) else stored


def _utc_now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="milliseconds")


def _time_in(text: str) -> int | str:
    """ISO-8601 UTC time with milliseconds as integer ms since 1970; other text kept as it is."""
    try:
        t = _dt.datetime.fromisoformat(text)
    except ValueError:
        return text
    if t.tzinfo is None:
        return text
    ms = round((t - _EPOCH).total_seconds() * 1000)
    return ms if _time_out(ms) == text else text


def _time_out(value: int | str) -> str:
    if isinstance(value, str):
        return value
    return (_EPOCH + _dt.timedelta(milliseconds=value)).isoformat(timespec="milliseconds")


def _step_of(config: Any) -> float | None:
    run = config.get("run") if isinstance(config, dict) else None
    dt = run.get("dt") if isinstance(run, dict) else None
    return float(dt) if isinstance(dt, float) and dt > 0 else None


#: What decoding a damaged or foreign value raises (zlib, JSON, result_packing's byte layout).
_DECODE_ERRORS = (ValueError, TypeError, KeyError, IndexError, zlib.error, UnicodeDecodeError, OverflowError,
                  AttributeError)


def _damaged(path: Path, what: str, exc: BaseException | str) -> ConfigError:
    why = exc if isinstance(exc, str) else f"{type(exc).__name__}: {exc}"
    return ConfigError("--store", str(path), f"is damaged: {what} ({why}); see swarmforage ledger check {path}")


def _json_object(path: Path, text: Any, what: str) -> dict[str, Any]:
    """``json.loads(text)``, which must be a JSON object (else a one-line :class:`ConfigError` naming ``what``)."""
    try:
        value = json.loads(text)
    except _DECODE_ERRORS as exc:
        raise _damaged(path, f"{what} is not JSON", exc) from None
    if not isinstance(value, dict):
        raise _damaged(path, f"{what} is not a JSON object", f"it is a {type(value).__name__}")
    return value


# --------------------------------------------------------------------------- integrity
#: Columns each table of schema 2 must have (the optional tables only when present).
_COLUMNS_V2 = {
    "meta": ("key", "value"), "configs": ("config_key", "config_json"),
    "points": ("point", "experiment", "config_key", "labels_json"), "layouts": ("layout", "layout_json"),
    "runs": ("run_key", "point", "rep", "seed", "t_90", "t_end", "censored", "code_version", "finished_at", "layout",
             "result"),
}
_OPTIONAL_COLUMNS = {"collected": ("run_key", "data"), "metrics": ("run_key", "name", "value"),
                     "plugins": ("experiment", "plugin", "identity")}
#: Invariants of the runs table: (what is wrong, SQL condition true for a bad row).
_RUN_RULES_V2 = (
    ("rep is not an integer", "typeof(rep) != 'integer'"),
    ("seed is not an integer", "typeof(seed) != 'integer'"),
    ("censored is not 0 or 1", "censored NOT IN (0, 1) OR typeof(censored) != 'integer'"),
    ("t_90 is not a number or NULL", "typeof(t_90) NOT IN ('real', 'integer', 'null')"),
    ("t_end is not a number or NULL", "typeof(t_end) NOT IN ('real', 'integer', 'null')"),
    ("run_key is not NULL, 32 bytes or text", "NOT (run_key IS NULL OR typeof(run_key) = 'text' "
                                               "OR (typeof(run_key) = 'blob' AND length(run_key) = 32))"),
    ("its grid point is not in the points table", "point NOT IN (SELECT point FROM points)"),
    ("its layout is not in the layouts table", "layout IS NOT NULL AND layout NOT IN (SELECT layout FROM layouts)"),
    ("result is not a blob", "typeof(result) != 'blob'"),
)
_RUN_RULES_V1 = (
    ("rep is not an integer", "typeof(rep) != 'integer'"),
    ("seed is not an integer", "typeof(seed) != 'integer'"),
    ("censored is not 0 or 1", "censored NOT IN (0, 1) OR typeof(censored) != 'integer'"),
    ("t_90 is not a number or NULL", "typeof(t_90) NOT IN ('real', 'integer', 'null')"),
    ("t_end is not a number or NULL", "typeof(t_end) NOT IN ('real', 'integer', 'null')"),
    ("run_key is not text", "typeof(run_key) != 'text'"),
    ("labels_json is not a JSON object", "NOT json_valid(labels_json) OR json_type(labels_json) != 'object'"),
    ("config_json is not a JSON object", "NOT json_valid(config_json) OR json_type(config_json) != 'object'"),
    ("result_json is not JSON", "NOT json_valid(result_json)"),
)
_checked: dict[tuple, None] = {}
_checked_guard = threading.Lock()


def _file_state(path: Path) -> tuple:
    """What identifies the ledger's current contents: the file's and its WAL's device, inode, size and mtime."""
    out: list = [str(path.resolve())]
    for p in (path, Path(f"{path}-wal")):
        try:
            st = p.stat()
            out.append((st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns))
        except OSError:
            out.append(None)
    return tuple(out)


def _problems(con: sqlite3.Connection, version: int, full: bool = False, limit: int = 5) -> list[str]:
    """What is wrong with an open ledger (empty: nothing found): SQLite's quick (or, ``full``, integrity)
    check, then the schema's invariants (tables and columns, the runs' column types and references,
    labels and configurations JSON objects)."""
    rows = [r[0] for r in con.execute(f"PRAGMA {'integrity_check' if full else 'quick_check'}({limit})")]
    if rows != ["ok"]:  # one problem a line (SQLite prefixes the first with "*** in database main ***")
        lines = [line.strip() for r in rows for line in str(r).splitlines()]
        return [f"SQLite's integrity check: {line}" for line in lines if line and not line.startswith("***")]
    out: list[str] = []
    tables = {name: [c[1] for c in con.execute(f"PRAGMA table_info({name})")] for (name,) in
              con.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
    wanted = {"runs": RUN_COLUMNS} if version == 1 else _COLUMNS_V2
    for name, cols in wanted.items():
        if name not in tables:
            out.append(f"table {name} is missing")
        elif missing := [c for c in cols if c not in tables[name]]:
            out.append(f"table {name} lacks column(s) {', '.join(missing)}")
    if version != 1:
        for name, cols in _OPTIONAL_COLUMNS.items():
            if name in tables and (missing := [c for c in cols if c not in tables[name]]):
                out.append(f"table {name} lacks column(s) {', '.join(missing)}")
    if out:
        return out
    rules = _RUN_RULES_V1 if version == 1 else _RUN_RULES_V2
    # one pass over the runs for every rule: per rule, how many rows break it and the first of them
    parts = ", ".join(f"SUM(CASE WHEN {bad} THEN 1 ELSE 0 END), MIN(CASE WHEN {bad} THEN rowid END)"
                      for _, bad in rules)
    counts = con.execute(f"SELECT {parts} FROM runs").fetchone()
    for k, (what, _) in enumerate(rules):
        n, first = counts[2 * k], counts[2 * k + 1]
        if n:
            out.append(f"{n} run(s) where {what} (first: runs row {first})")
    if version != 1:
        for point, labels in con.execute("SELECT point, labels_json FROM points"):
            if not _is_json_object(labels):
                out.append(f"labels_json of grid point {point} is not a JSON object: {str(labels)[:40]!r}")
                break
        for key, config in con.execute("SELECT config_key, config_json FROM configs"):
            if not _is_json_object(config):
                out.append(f"config_json of configuration {str(key)[:16]} is not a JSON object: {str(config)[:40]!r}")
                break
        for layout, text in con.execute("SELECT layout, layout_json FROM layouts"):
            if not _is_json_object(text):
                out.append(f"layout_json of result layout {layout} is not a JSON object")
                break
    return out


def _is_json_object(text: Any) -> bool:
    try:
        return isinstance(json.loads(text), dict)
    except _DECODE_ERRORS:
        return False


def _readable_runs(con: sqlite3.Connection) -> tuple[int, int | None]:
    """``(runs that still read, rows the table claims or None)``, one row at a time (a damaged page fails only its rows)."""
    try:
        total = con.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
    except sqlite3.DatabaseError:
        total = None
    return sum(1 for _ in _rows_one_by_one(con, "runs", "rowid")), total


#: Rows :func:`_rows_one_by_one` steps over, one by one, past a damaged page before it gives up on a table.
_SKIP_LIMIT = 100_000


def _rows_one_by_one(con: sqlite3.Connection, table: str, columns: str) -> Iterator[tuple]:
    """Rows of ``table`` in rowid order, stepping over those a damaged page makes unreadable.

    Reads in order until SQLite fails, then resumes after the next rowid, at most
    :data:`_SKIP_LIMIT` rowids past the last row read (or past ``max(rowid)`` when that reads).
    """
    last, skipped = 0, 0
    try:
        top = con.execute(f"SELECT max(rowid) FROM {table}").fetchone()[0] or 0
    except sqlite3.DatabaseError:
        top = None
    while True:
        try:
            for row in con.execute(f"SELECT rowid, {columns} FROM {table} WHERE rowid > ? ORDER BY rowid", (last,)):
                last, skipped = row[0], 0
                yield row[1:]
            return
        except sqlite3.DatabaseError:
            last += 1
            skipped += 1
            if skipped > _SKIP_LIMIT or (top is not None and last > top):
                return


def check_integrity(con: sqlite3.Connection, path: Path, version: int) -> None:
    """Refuse a damaged ledger: :class:`ConfigError` in one line naming the first problem
    (:func:`_problems`) and how many runs still read, or nothing. Checked once per state of the
    file (path, inode, size and mtime of the file and its WAL) in a process, so a server opening
    the ledger per request checks it again only after it changed."""
    state = _file_state(path)
    with _checked_guard:
        if state in _checked:
            return
    try:
        problems = _problems(con, version)
    except sqlite3.DatabaseError as exc:
        problems = [f"SQLite cannot read it ({exc})"]
    if problems:
        try:
            readable, total = _readable_runs(con)
            reads = (f"{readable} of {total if total is not None else 'an unknown number of'} rows of its runs "
                     "table still read")
        except sqlite3.DatabaseError:
            reads = "no run reads"
        more = f" (+{len(problems) - 1} more)" if len(problems) > 1 else ""
        raise ConfigError("--store", str(path), f"is damaged: {problems[0]}{more}; {reads} (copy them into a new "
                                                f"ledger with swarmforage ledger recover {path} NEW.sqlite)")
    with _checked_guard:
        if len(_checked) > 256:
            _checked.clear()
        _checked[state] = None


# --------------------------------------------------------------------------- opening
def _uri(path: Path, immutable: bool) -> str:
    return f"{path.resolve().as_uri()}?{'immutable=1' if immutable else 'mode=ro'}"


def _connect_readonly(path: Path) -> sqlite3.Connection:
    """A read-only connection; an immutable one when SQLite cannot create the WAL index (read-only folder)."""
    con = sqlite3.connect(_uri(path, False), uri=True)
    try:
        con.execute("SELECT COUNT(*) FROM sqlite_master").fetchone()
        return con
    except sqlite3.OperationalError as exc:
        con.close()
        wal = Path(f"{path}-wal")
        if wal.exists() and wal.stat().st_size > 0:
            raise ConfigError("--store", str(path),
                              f"cannot be read here ({exc}): it has unmerged writes in {wal.name} and its folder "
                              "is read-only; copy the ledger with its -wal file to a writable folder") from None
    # nothing is in a WAL file, so the database file alone is the whole ledger: read it as immutable
    return sqlite3.connect(_uri(path, True), uri=True)


def _inspect(path: Path) -> int | None:
    """The schema version of the store at ``path`` (``None`` if absent or empty); never writes.

    Raises :class:`ConfigError` unless it is absent, empty or a store this version reads.
    """
    if not path.exists() or path.stat().st_size == 0:
        return None
    if path.is_dir():
        raise ConfigError("--store", str(path), "is a directory; must be a swarmforage store file")
    try:
        with path.open("rb") as fh:
            head = fh.read(len(_SQLITE_MAGIC))
    except OSError as exc:
        raise ConfigError("--store", str(path), f"cannot be read ({exc.strerror})") from None
    if head != _SQLITE_MAGIC:
        raise ConfigError("--store", str(path), "is not a swarmforage store (not an SQLite file); refusing to touch it")
    try:
        con = _connect_readonly(path)
        try:
            app = con.execute("PRAGMA application_id").fetchone()[0]
            version = con.execute("PRAGMA user_version").fetchone()[0]
        finally:
            con.close()
    except sqlite3.DatabaseError as exc:
        raise ConfigError("--store", str(path), f"is not a readable swarmforage store, or is damaged: SQLite cannot "
                                                f"read it ({exc}){_cut_short(path)}; no run in it reads") from None
    if app != APPLICATION_ID:
        raise ConfigError("--store", str(path),
                          f"is an SQLite database but not a swarmforage store (application_id {app:#x}, "
                          f"expected {APPLICATION_ID:#x}); refusing to touch it")
    if version not in READABLE_VERSIONS:
        raise ConfigError("--store", str(path),
                          f"has store schema version {version}; this swarmforage reads versions "
                          f"{', '.join(map(str, READABLE_VERSIONS))}")
    return version


def _cut_short(path: Path) -> str:
    """", cut short: …" when the file's size is not a whole number of its pages (a truncated copy), else ""."""
    try:
        with path.open("rb") as fh:
            head = fh.read(100)
        page = int.from_bytes(head[16:18], "big")
        page = 65536 if page == 1 else page
        size = path.stat().st_size
    except OSError:
        return ""
    if page >= 512 and size % page:
        return f", and it is cut short ({size} bytes is not a whole number of its {page}-byte pages)"
    return ""


def _writer_lock(path: Path) -> int:
    """An exclusive ``flock`` on the ledger file, held while it is open for writing (released by the kernel on exit)."""
    fd = os.open(path, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        raise ConfigError("--store", str(path),
                          "is being written by another swarmforage process; wait for it to finish (its runs are "
                          "kept) and rerun, or use another --store") from None
    return fd


class Store:
    """An open ledger. Use :func:`open_store`; close with :meth:`close` or ``with``."""

    #: Schema version of the file (1: a version-1 ledger, read-only).
    version = SCHEMA_VERSION

    def __init__(self, con: sqlite3.Connection, path: Path, readonly: bool, lock_fd: int | None = None):
        self._con = con
        self.path = path
        self.readonly = readonly
        self._lock_fd = lock_fd
        self._points: dict[tuple[str, str, str], int] = {}
        self._configs: dict[str, Any] = {}
        self._layouts: dict[str, int] = {}

    # -- lifecycle ----------------------------------------------------------------
    def close(self) -> None:
        self._con.close()
        if self._lock_fd is not None:
            os.close(self._lock_fd)
            self._lock_fd = None

    def __enter__(self) -> "Store":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- writing ------------------------------------------------------------------
    def add(self, runs: Iterable[NewRun], plugins: Mapping[str, str] | None = None) -> int:
        """Insert a batch in one transaction; runs already present are ignored. Returns rows added.

        ``plugins``: ``{plug-in: identity}`` of the plug-ins whose code made the batch
        (:meth:`swarmforage.plugins.Plugins.identities`), recorded per experiment in the same
        transaction (see :meth:`check_plugins`).
        """
        now = _utc_now()
        return self._insert(((r, now) for r in runs), plugins)

    def add_finished(self, runs: Iterable[tuple[NewRun, str]]) -> int:
        """Insert ``(run, finished_at)`` pairs, each with the time (ISO-8601 UTC, ms) it first finished at.

        For runs carried from another ledger (:mod:`swarmforage.experiments.digests`), so that
        their finishing times, from which a study's duration is read back, stay theirs. One
        transaction, runs already present ignored; returns rows added.
        """
        return self._insert(runs)

    def _insert(self, runs: Iterable[tuple[NewRun, str]], plugins: Mapping[str, str] | None = None) -> int:
        if self.readonly:
            raise ConfigError("--store", str(self.path), "was opened read-only")
        runs = list(runs)
        if not runs:
            return 0
        self._con.execute("BEGIN IMMEDIATE")  # one transaction: all of the batch or none of it
        try:
            if plugins:
                self._con.executemany(
                    "INSERT OR REPLACE INTO plugins (experiment, plugin, identity) VALUES (?, ?, ?)",
                    [(e, name, identity) for e in sorted({r.experiment for r, _ in runs})
                     for name, identity in sorted(plugins.items())])
            rows = [self._row(r, finished_at) for r, finished_at in runs]
            inserted = self._con.total_changes
            self._con.executemany(
                "INSERT OR IGNORE INTO runs (run_key, point, rep, seed, t_90, t_end, censored, code_version, "
                "finished_at, layout, result) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)", rows)
            added = self._con.total_changes - inserted
            self._con.executemany("INSERT OR IGNORE INTO collected (run_key, data) VALUES (?, ?)",
                                  [(r.run_key, r.collected) for r, _ in runs if r.collected is not None])
            self._con.executemany("INSERT OR IGNORE INTO metrics (run_key, name, value) VALUES (?, ?, ?)",
                                  [(r.run_key, k, v) for r, _ in runs if r.metrics for k, v in r.metrics.items()])
        except BaseException:
            self._con.execute("ROLLBACK")
            self._points.clear()  # ids handed out inside the rolled-back transaction are gone
            self._layouts.clear()
            raise
        self._con.execute("COMMIT")
        return added

    def _row(self, r: NewRun, finished_at: str) -> tuple:
        config = self._config(r.config_key, r.config_json)
        point = self._point(r.experiment, r.config_key, r.labels_json)
        context = {"t_90": r.t_90, "t_end": r.t_end, "censored": bool(r.censored), "seed": int(r.seed),
                   "version": r.code_version, "config": config}
        packed = pack(r.result_json, context, _step_of(config))
        if packed is None:
            layout, blob = None, compress_text(r.result_json)
        else:
            layout, blob = self._layout(packed[0]), packed[1]
        return (_key_in(r.run_key, r.config_json, r.seed), point, int(r.rep), int(r.seed), r.t_90, r.t_end, int(bool(r.censored)),
                r.code_version, _time_in(finished_at), layout, blob)

    def _config(self, key: str, config_json: str) -> Any:
        if key not in self._configs:
            self._con.execute("INSERT OR IGNORE INTO configs (config_key, config_json) VALUES (?, ?)", (key, config_json))
            stored = self._con.execute("SELECT config_json FROM configs WHERE config_key = ?", (key,)).fetchone()[0]
            if stored != config_json:
                raise ConfigError("config_key", key, "is already stored with another configuration")
            self._configs[key] = json.loads(config_json)
        return self._configs[key]

    def _point(self, experiment: str, config_key: str, labels_json: str) -> int:
        k = (experiment, config_key, labels_json)
        if k not in self._points:
            self._con.execute("INSERT OR IGNORE INTO points (experiment, config_key, labels_json) VALUES (?, ?, ?)", k)
            self._points[k] = self._con.execute(
                "SELECT point FROM points WHERE experiment = ? AND config_key = ? AND labels_json = ?", k).fetchone()[0]
        return self._points[k]

    def _layout(self, layout_json: str) -> int:
        if layout_json not in self._layouts:
            self._con.execute("INSERT OR IGNORE INTO layouts (layout_json) VALUES (?)", (layout_json,))
            self._layouts[layout_json] = self._con.execute(
                "SELECT layout FROM layouts WHERE layout_json = ?", (layout_json,)).fetchone()[0]
        return self._layouts[layout_json]

    # -- reading ------------------------------------------------------------------
    def _point_rows(self, experiment: str | None, config_keys: Iterable[str] | None = None) -> dict[int, tuple]:
        """``{point: (experiment, labels_json, config_key, config_json, run-key builder)}`` (of the
        configurations ``config_keys`` only, when given)."""
        select = ("SELECT p.point, p.experiment, p.labels_json, p.config_key, c.config_json FROM points p "
                  "JOIN configs c USING (config_key)")
        if config_keys is None:
            where, args = ("WHERE p.experiment = ?", (experiment,)) if experiment is not None else ("", ())
            rows: Iterable[tuple] = self._con.execute(f"{select} {where}", args)
        else:
            rows = []
            wanted = sorted(set(config_keys))
            for i in range(0, len(wanted), _IN_BATCH):  # the (experiment, config_key, ...) index finds each
                part = wanted[i:i + _IN_BATCH]
                cond = f"p.config_key IN ({', '.join('?' * len(part))})"
                if experiment is not None:
                    rows.extend(self._con.execute(f"{select} WHERE p.experiment = ? AND {cond}", (experiment, *part)))
                else:
                    rows.extend(self._con.execute(f"{select} WHERE {cond}", part))
        return {pid: (exp, labels, key, config, _Keys(config)) for pid, exp, labels, key, config in rows}

    def _run_rows(self, points: dict[int, tuple], columns: str, experiment: str | None, only_points: bool = False):
        """Rows of ``columns`` of the runs of ``experiment`` (all when ``None``), or of the grid points
        ``points`` only when ``only_points``."""
        if only_points:
            ids = sorted(points)
            return [row for i in range(0, len(ids), _IN_BATCH) for row in self._con.execute(
                f"SELECT {columns} FROM runs WHERE point IN ({', '.join('?' * len(ids[i:i + _IN_BATCH]))})",
                ids[i:i + _IN_BATCH])]
        if experiment is None:
            return self._con.execute(f"SELECT {columns} FROM runs")
        return self._con.execute(f"SELECT {columns} FROM runs WHERE point IN "
                                 "(SELECT point FROM points WHERE experiment = ?)", (experiment,))

    def keys(self, experiment: str | None = None) -> set[str]:
        """``run_key`` of every stored run (of one experiment namespace when given)."""
        points = self._point_rows(experiment)
        return {points[p][4](k, seed) for k, p, seed in self._run_rows(points, "run_key, point, seed", experiment)}

    def count(self, experiment: str | None = None) -> int:
        if experiment is None:
            return self._con.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
        return self._con.execute("SELECT COUNT(*) FROM runs WHERE point IN (SELECT point FROM points WHERE "
                                 "experiment = ?)", (experiment,)).fetchone()[0]

    def experiments(self) -> list[str]:
        return [e for (e,) in self._con.execute(
            "SELECT DISTINCT experiment FROM points WHERE point IN (SELECT DISTINCT point FROM runs) ORDER BY experiment")]

    def _all_layouts(self) -> dict[int, str]:
        return dict(self._con.execute("SELECT layout, layout_json FROM layouts"))

    @staticmethod
    def _result_json(layouts: dict[int, str], config: dict[str, Any], t_90, t_end, censored, seed: int, version: str,
                     layout: int | None, blob: bytes) -> str:
        """A run's result JSON from its packed ``blob`` and the run's own columns (result_packing)."""
        if layout is None:
            return decompress_text(blob)
        context = {"t_90": t_90, "t_end": t_end, "censored": bool(censored), "seed": seed, "version": version,
                   "config": config}
        return unpack(layouts[layout], blob, context)

    def _decoded(self, run_key: str, *args) -> tuple[str, dict[str, Any]]:
        """``(result JSON, parsed result)`` of run ``run_key`` (:meth:`_result_json` arguments), or a one-line
        :class:`ConfigError` naming the run when its stored result does not decode."""
        try:
            text = self._result_json(*args)
            return text, json.loads(text)
        except _DECODE_ERRORS as exc:
            raise _damaged(self.path, f"the stored result of run {run_key} does not decode", exc) from None

    def _config_of(self, point: int, config_json: str) -> dict[str, Any]:
        return _json_object(self.path, config_json, f"the configuration of grid point {point}")

    def _labels_of(self, point: int, labels_json: str) -> dict[str, Any]:
        return _json_object(self.path, labels_json, f"labels_json of grid point {point}")

    def runs(self, experiment: str, with_results: bool = False,
             config_keys: Iterable[str] | None = None) -> list[StoredRun]:
        """Every stored run of ``experiment`` (of the configurations ``config_keys`` only, when given:
        then it costs what those runs cost, not the whole experiment), ordered by ``run_key``
        (independent of finishing order)."""
        points = self._point_rows(experiment, config_keys)
        labels = {pid: self._labels_of(pid, p[1]) for pid, p in points.items()}
        cols = "run_key, point, rep, seed, t_90, t_end, censored"
        if with_results:
            cols += ", code_version, layout, result"
        layouts = self._all_layouts() if with_results else {}
        metrics = self._metric_values()
        parsed: dict[int, Any] = {}
        out = []
        for row in self._run_rows(points, cols, experiment, config_keys is not None):
            _, _, config_key, config_json, key = points[row[1]]
            result = None
            run_key = key(row[0], row[3])
            if with_results:
                if row[1] not in parsed:
                    parsed[row[1]] = self._config_of(row[1], config_json)
                result = self._decoded(run_key, layouts, parsed[row[1]], row[4], row[5], row[6], row[3],
                                       row[7], row[8], row[9])[1]
            out.append(StoredRun(run_key, experiment, labels[row[1]], row[2], row[3], config_key, row[4],
                                 row[5], bool(row[6]), result, metrics.get(run_key)))
        out.sort(key=lambda r: r.run_key)
        return out

    def run(self, run_key: str) -> StoredRun | None:
        """The stored run ``run_key`` with its result, or ``None``: reads and unpacks that one result only
        (finding it hashes each run's key from its configuration and seed, as :meth:`keys` does)."""
        points = self._point_rows(None)
        for rowid, stored, point, seed in self._con.execute("SELECT rowid, run_key, point, seed FROM runs"):
            if points[point][4](stored, seed) == run_key:
                break
        else:
            return None
        point, rep, seed, t90, tend, cens, version, layout, blob = self._con.execute(
            "SELECT point, rep, seed, t_90, t_end, censored, code_version, layout, result FROM runs WHERE rowid = ?",
            (rowid,)).fetchone()
        experiment, labels, config_key, config_json, _ = points[point]
        result = self._decoded(run_key, self._all_layouts(), self._config_of(point, config_json), t90, tend, cens,
                               seed, version, layout, blob)[1]
        metrics = dict(self._con.execute("SELECT name, value FROM metrics WHERE run_key = ? ORDER BY name",
                                         (run_key,))) if self._has_table("metrics") else {}
        return StoredRun(run_key, experiment, self._labels_of(point, labels), rep, seed, config_key, t90, tend,
                         bool(cens), result,
                         metrics or None)

    def rows(self, experiment: str | None = None) -> Iterator[dict[str, Any]]:
        """Runs as dicts of :data:`RUN_COLUMNS` (for export; version 1's row exactly), ordered by ``run_key``."""
        points = self._point_rows(experiment)
        keyed = sorted((points[p][4](k, seed), rowid)
                       for rowid, k, p, seed in self._run_rows(points, "rowid, run_key, point, seed", experiment))
        layouts = self._all_layouts()
        parsed: dict[int, Any] = {}
        for i in range(0, len(keyed), 500):
            batch = keyed[i:i + 500]
            found = {row[0]: row for row in self._con.execute(
                "SELECT rowid, point, rep, seed, t_90, t_end, censored, code_version, finished_at, layout, result "
                f"FROM runs WHERE rowid IN ({', '.join('?' * len(batch))})", [rowid for _, rowid in batch])}
            for key, rowid in batch:
                _, point, rep, seed, t90, tend, cens, version, fin, layout, blob = found[rowid]
                exp, labels, ck, cj, _ = points[point]
                if point not in parsed:
                    parsed[point] = self._config_of(point, cj)
                result_json = self._decoded(key, layouts, parsed[point], t90, tend, cens, seed, version, layout,
                                            blob)[0]
                yield {"run_key": key, "experiment": exp, "labels_json": labels, "rep": rep, "config_key": ck,
                       "config_json": cj, "seed": seed, "t_90": t90, "t_end": tend, "censored": cens,
                       "result_json": result_json, "code_version": version, "finished_at": _time_out(fin)}

    def provenance(self, experiment: str) -> dict[str, tuple[str, str]]:
        """``{run_key: (code_version, finished_at)}`` of the runs of ``experiment`` (finished_at ISO-8601 UTC)."""
        points = self._point_rows(experiment)
        return {points[p][4](k, seed): (version, _time_out(fin)) for k, p, seed, version, fin in
                self._run_rows(points, "run_key, point, seed, code_version, finished_at", experiment)}

    def meta(self) -> dict[str, str]:
        return dict(self._con.execute("SELECT key, value FROM meta"))

    def plugin_identities(self, experiment: str) -> dict[str, str]:
        """``{plug-in: identity}`` of the plug-ins whose code made runs of ``experiment``
        (``{"noise form laplace": "3f0c…"}``; empty when its runs name none)."""
        if not self._has_table("plugins"):
            return {}
        return dict(self._con.execute("SELECT plugin, identity FROM plugins WHERE experiment = ? ORDER BY plugin",
                                      (experiment,)))

    def check_plugins(self, experiment: str, identities: Mapping[str, str]) -> None:
        """Refuse to add runs of ``experiment`` made by other code than its stored runs were.

        A run is keyed by its configuration and seed, which name a plug-in but do not hold its
        code, so after a plug-in is edited a resumed sweep would mix the runs of both versions
        under one grid point. Raises :class:`~swarmforage.config.ConfigError` (naming the
        plug-in, its identity now and the stored one) when ``experiment`` has stored runs and one
        of ``identities`` differs from the one recorded with them; nothing is changed.
        """
        stored = self.plugin_identities(experiment)
        changed = [name for name, identity in sorted(identities.items()) if stored.get(name, identity) != identity]
        if changed and (runs := self.count(experiment)):
            name = changed[0]
            raise ConfigError(name, f"code {identities[name]}",
                              f"{self.path} holds {runs} runs of experiment {experiment!r} made by another version "
                              f"of this plug-in (code {stored[name]}); to run the edited one, sweep into a new store "
                              "or under a new experiment name, or register it under a new name (the stored runs "
                              "are kept)")

    def _has_table(self, name: str) -> bool:
        return self._con.execute("SELECT 1 FROM sqlite_master WHERE type = 'table' AND name = ?", (name,)).fetchone() \
            is not None

    def _metric_values(self) -> dict[str, dict[str, float | None]]:
        out: dict[str, dict[str, float | None]] = {}
        if self._has_table("metrics"):
            for key, name, value in self._con.execute("SELECT run_key, name, value FROM metrics ORDER BY run_key, name"):
                out.setdefault(key, {})[name] = value
        return out

    def metrics(self, experiment: str | None = None) -> dict[str, dict[str, float | None]]:
        """``{run_key: {metric: value}}`` of the stored custom metrics (of one experiment's runs when given)."""
        out = self._metric_values()
        if experiment is None or not out:
            return out
        keys = self.keys(experiment)
        return {k: v for k, v in out.items() if k in keys}

    def has_collected(self, run_keys: Iterable[str] | None = None) -> bool:
        """Whether per-step data is stored (for one of ``run_keys`` when given)."""
        if not self._has_table("collected"):
            return False
        if run_keys is None:
            return self._con.execute("SELECT 1 FROM collected LIMIT 1").fetchone() is not None
        wanted = set(run_keys)
        return any(k in wanted for (k,) in self._con.execute("SELECT run_key FROM collected"))

    def collected(self, experiment: str | None = None, run_keys: Iterable[str] | None = None):
        """The stored per-step data as one long DataFrame: ``run_key``, ``experiment``, the label
        columns, ``rep``, ``seed``, then :data:`swarmforage.collect.COLUMNS`; ordered by run_key and step."""
        import pandas as pd

        from .collect import COLUMNS, decode_collected, frame_from_columns

        wanted = None if run_keys is None else set(run_keys)
        frames = []
        if self._has_table("collected"):
            blobs = dict(self._con.execute("SELECT run_key, data FROM collected"))
            names = [experiment] if experiment is not None else self.experiments()
            for name in names:
                for run in self.runs(name):
                    if run.run_key in blobs and (wanted is None or run.run_key in wanted):
                        f = frame_from_columns(decode_collected(blobs[run.run_key]))
                        head = {"run_key": run.run_key, "experiment": run.experiment, **run.labels,
                                "rep": run.rep, "seed": run.seed}
                        frames.append(f.assign(**head)[list(head) + list(COLUMNS)])
        if not frames:
            return pd.DataFrame(columns=["run_key", "experiment", "rep", "seed", *COLUMNS])
        out = pd.concat(frames, ignore_index=True)
        out["reporter"] = out["reporter"].astype("category")
        return out

    def to_pandas(self, experiment: str | None = None):
        """Every stored run (of ``experiment``, or all) as a pandas DataFrame, one row per run,
        flattened as :func:`swarmforage.sweep` does (:func:`runs_frame`)."""
        return runs_frame(self, experiment)


class _StoreV1(Store):
    """A version-1 ledger (one row per run, everything as JSON text), read-only: same reading API."""

    version = 1

    def _insert(self, runs):
        raise ConfigError("--store", str(self.path), "is a version-1 ledger (read-only here); convert it first: "
                                                     "swarmforage ledger convert OLD NEW")

    def keys(self, experiment: str | None = None) -> set[str]:
        where, args = ("WHERE experiment = ?", (experiment,)) if experiment is not None else ("", ())
        return {k for (k,) in self._con.execute(f"SELECT run_key FROM runs {where}", args)}

    def count(self, experiment: str | None = None) -> int:
        where, args = ("WHERE experiment = ?", (experiment,)) if experiment is not None else ("", ())
        return self._con.execute(f"SELECT COUNT(*) FROM runs {where}", args).fetchone()[0]

    def experiments(self) -> list[str]:
        return [e for (e,) in self._con.execute("SELECT DISTINCT experiment FROM runs ORDER BY experiment")]

    def runs(self, experiment: str, with_results: bool = False,
             config_keys: Iterable[str] | None = None) -> list[StoredRun]:
        found = self._runs_where("experiment = ?", (experiment,), with_results)
        wanted = None if config_keys is None else set(config_keys)
        return found if wanted is None else [r for r in found if r.config_key in wanted]

    def _runs_where(self, where: str, args: tuple, with_results: bool) -> list[StoredRun]:
        cols = "run_key, experiment, labels_json, rep, seed, config_key, t_90, t_end, censored"
        if with_results:
            cols += ", result_json"
        cur = self._con.execute(f"SELECT {cols} FROM runs WHERE {where} ORDER BY run_key", args)
        def result(row) -> Any:
            try:
                return json.loads(row[9])
            except _DECODE_ERRORS as exc:
                raise _damaged(self.path, f"the stored result of run {row[0]} is not JSON", exc) from None

        return [StoredRun(run_key=row[0], experiment=row[1],
                          labels=_json_object(self.path, row[2], f"labels_json of run {row[0]}"), rep=row[3],
                          seed=row[4], config_key=row[5], t_90=row[6], t_end=row[7], censored=bool(row[8]),
                          result=result(row) if with_results else None) for row in cur]

    def provenance(self, experiment: str) -> dict[str, tuple[str, str]]:
        return {k: (v, f) for k, v, f in self._con.execute(
            "SELECT run_key, code_version, finished_at FROM runs WHERE experiment = ?", (experiment,))}

    def run(self, run_key: str) -> StoredRun | None:
        found = self._runs_where("run_key = ?", (run_key,), True)
        return found[0] if found else None

    def _has_table(self, name: str) -> bool:
        return False  # version 1 has neither collected data nor metrics

    def rows(self, experiment: str | None = None) -> Iterator[dict[str, Any]]:
        where, args = ("WHERE experiment = ?", (experiment,)) if experiment else ("", ())
        for row in self._con.execute(f"SELECT {', '.join(RUN_COLUMNS)} FROM runs {where} ORDER BY run_key", args):
            yield dict(zip(RUN_COLUMNS, row))


def open_store(path: str | Path, readonly: bool = False) -> Store:
    """Open (or, unless ``readonly``, create) the ledger at ``path``.

    Read-only opening works in a read-only folder and on version-1 ledgers. Opening for
    writing checks first that the file and its folder can be written and that no other
    process is writing it.

    Raises
    ------
    ConfigError
        The file exists but is not a swarmforage store of a readable schema version (the file
        is not modified); ``readonly`` and the file does not exist; the ledger cannot be
        written (read-only file or folder, another writer, a version-1 ledger).
    """
    from .version import code_version

    p = Path(path)
    version = _inspect(p)
    if readonly:
        if version is None:
            raise ConfigError("--store", str(path), "does not exist (run an experiment with --store first)")
        con = _connect_readonly(p)
        try:
            check_integrity(con, p, version)
        except BaseException:
            con.close()
            raise
        return (_StoreV1 if version == 1 else Store)(con, p, readonly=True)
    if version == 1:
        raise ConfigError("--store", str(path), "is a version-1 ledger: it can be read (table, plot, export) but "
                                                "not extended; convert it first: swarmforage ledger convert "
                                                f"{path} NEW.sqlite")
    if not p.parent.exists():
        raise ConfigError("--store", str(path), f"folder {p.parent} does not exist")
    if not os.access(p.parent, os.W_OK | os.X_OK):
        raise ConfigError("--store", str(path), f"cannot be written: folder {p.parent} is read-only")
    if version is not None and not os.access(p, os.W_OK):
        raise ConfigError("--store", str(path), "cannot be written: the file is read-only")
    if version is not None:  # a damaged ledger is not extended: checked on a read-only connection, untouched
        checking = _connect_readonly(p)
        try:
            check_integrity(checking, p, version)
        finally:
            checking.close()
    try:
        # autocommit mode: every transaction below is explicit
        con = sqlite3.connect(str(p), timeout=30.0, isolation_level=None)
    except sqlite3.OperationalError as exc:
        raise ConfigError("--store", str(path), f"cannot be opened for writing ({exc})") from None
    lock = None
    try:
        lock = _writer_lock(p)
        if version is None:  # 32 KiB pages hold 23 runs of ~1.4 KB (4 KiB pages hold two and waste 30 %)
            con.execute(f"PRAGMA page_size = {PAGE_SIZE}")
        con.execute("PRAGMA journal_mode=WAL")
        con.execute("PRAGMA synchronous=NORMAL")
        con.execute("BEGIN IMMEDIATE")  # proves it can be written now, before any run is computed
        if version is None:
            for statement in filter(str.strip, _SCHEMA.split(";")):
                con.execute(statement)
            con.execute(f"PRAGMA application_id = {APPLICATION_ID}")
            con.execute(f"PRAGMA user_version = {SCHEMA_VERSION}")
            con.executemany("INSERT INTO meta (key, value) VALUES (?, ?)",
                            [("app", "swarmforage"), ("schema_version", str(SCHEMA_VERSION)),
                             ("created_at", _utc_now()), ("created_by", code_version())])
        for statement in filter(str.strip, EXTRA_TABLES.split(";")):
            con.execute(statement)
        con.execute("COMMIT")
    except sqlite3.OperationalError as exc:
        con.close()
        if lock is not None:
            os.close(lock)
        raise ConfigError("--store", str(path), f"cannot be written ({exc})") from None
    except BaseException:
        con.close()
        if lock is not None:
            os.close(lock)
        raise
    return Store(con, p, readonly=False, lock_fd=lock)


def convert_ledger(source: str | Path, target: str | Path, batch: int = 2000,
                   progress=None) -> int:
    """Copy every run of the ledger ``source`` (version 1 or 2) into a new version-2 ledger ``target``.

    Nothing is lost: afterwards every row of ``target`` (:meth:`Store.rows`, which rebuilds
    version 1's columns, result JSON included) is compared with ``source``'s, and a difference
    removes ``target`` and raises. ``meta`` keeps ``created_at`` / ``created_by`` and adds
    ``converted_from`` and ``converted_at``. Returns the number of runs. ``progress(done, total)``
    is called after each batch.
    """
    src_path, dst_path = Path(source), Path(target)
    if dst_path.exists():
        raise ConfigError("NEW", str(target), "already exists; convert into a new file")
    if src_path.resolve() == dst_path.resolve():
        raise ConfigError("NEW", str(target), "must differ from OLD")
    with open_store(src_path, readonly=True) as src:
        total = src.count()
        meta = src.meta()
        try:
            with open_store(dst_path) as dst:
                dst._con.executemany("INSERT OR REPLACE INTO meta (key, value) VALUES (?, ?)",
                                     [(k, meta[k]) for k in ("created_at", "created_by") if k in meta] +
                                     [("converted_from", f"{src_path.name} (schema {src.version})"),
                                      ("converted_at", _utc_now())])
                done = 0
                pending: list[tuple[NewRun, str]] = []
                for row in src.rows():
                    pending.append((NewRun(**{k: row[k] for k in NewRun.__dataclass_fields__ if k in row}),
                                    row["finished_at"]))
                    if len(pending) >= batch:
                        done += dst._insert(pending)
                        pending.clear()
                        if progress:
                            progress(done, total)
                done += dst._insert(pending)
                if progress:
                    progress(done, total)
                if src._has_table("collected"):  # per-step data and metrics travel as they are
                    dst._con.execute("BEGIN IMMEDIATE")
                    dst._con.executemany("INSERT OR IGNORE INTO collected (run_key, data) VALUES (?, ?)",
                                         src._con.execute("SELECT run_key, data FROM collected"))
                    dst._con.executemany("INSERT OR IGNORE INTO metrics (run_key, name, value) VALUES (?, ?, ?)",
                                         src._con.execute("SELECT run_key, name, value FROM metrics"))
                    dst._con.execute("COMMIT")
                if src._has_table("plugins"):
                    dst._con.execute("BEGIN IMMEDIATE")
                    dst._con.executemany("INSERT OR IGNORE INTO plugins (experiment, plugin, identity) VALUES (?, ?, ?)",
                                         src._con.execute("SELECT experiment, plugin, identity FROM plugins"))
                    dst._con.execute("COMMIT")
                mismatch = next((a["run_key"] for a, b in zip(src.rows(), dst.rows()) if a != b), None)
                if done != total or dst.count() != total or mismatch is not None:
                    raise ConfigError("OLD", str(source), f"did not convert identically (run {mismatch}, "
                                                          f"{done} of {total} runs); nothing was written")
        except BaseException:
            for suffix in ("", "-wal", "-shm"):
                Path(f"{dst_path}{suffix}").unlink(missing_ok=True)
            raise
    return total


def export_runs(store: Store, path: str | Path, fmt: str = "parquet", experiment: str | None = None) -> int:
    """Write the runs (all, or one experiment's) to Parquet or CSV; returns the row count.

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


def export_collected(store: Store, path: str | Path, fmt: str = "parquet", experiment: str | None = None) -> int:
    """Write the stored per-step data (:meth:`Store.collected`) to Parquet or CSV; returns the row count."""
    if fmt not in EXPORT_FORMATS:
        raise ConfigError("--format", fmt, "must be one of " + ", ".join(EXPORT_FORMATS))
    out = Path(path)
    if not out.parent.exists():
        raise ConfigError("--out", str(path), f"folder {out.parent} does not exist")
    frame = store.collected(experiment)
    frame["reporter"] = frame["reporter"].astype(str)
    if fmt == "parquet":
        frame.to_parquet(out, index=False)
    else:
        frame.to_csv(out, index=False)
    return len(frame)


# --------------------------------------------------------------------------- checking and recovering
@dataclass
class LedgerCheck:
    """What :func:`check_ledger` found: ``problems`` empty means the ledger is intact."""

    path: Path
    version: int | None
    runs: int | None  # rows the runs table claims (None: it cannot be counted)
    readable: int  # runs whose row and result read and decode
    experiments: list[str] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.problems


def _raw_readonly(path: Path) -> tuple[sqlite3.Connection, int]:
    """A read-only connection to a (possibly damaged) ledger and its schema version, without the integrity check."""
    version = _inspect(path)
    if version is None:
        raise ConfigError("LEDGER", str(path), "does not exist or is empty")
    return _connect_readonly(path), version


def _intact_runs(con: sqlite3.Connection, path: Path, version: int, problems: list[str]) -> Iterator[tuple[NewRun, str]]:
    """Every run of a (possibly damaged) ledger whose row reads and whose result decodes, as ``(NewRun, finished_at)``;
    each run that does not is one line in ``problems``."""
    if version == 1:
        for row in _rows_one_by_one(con, "runs", ", ".join(RUN_COLUMNS)):
            r = dict(zip(RUN_COLUMNS, row))
            try:
                for name in ("labels_json", "config_json"):
                    if not isinstance(json.loads(r[name]), dict):
                        raise ValueError(f"{name} is not a JSON object")
                json.loads(r["result_json"])
                run = NewRun(**{k: r[k] for k in NewRun.__dataclass_fields__ if k in r})
                int(run.rep), int(run.seed)
            except _DECODE_ERRORS as exc:
                problems.append(f"run {r['run_key']}: {type(exc).__name__}: {exc}")
                continue
            yield run, str(r["finished_at"])
        return
    points: dict[int, tuple] = {}
    for pid, exp, labels, key in _rows_one_by_one(con, "points", "point, experiment, labels_json, config_key"):
        points[pid] = (exp, labels, key)
    configs = {k: c for k, c in _rows_one_by_one(con, "configs", "config_key, config_json")}
    layouts = {k: t for k, t in _rows_one_by_one(con, "layouts", "layout, layout_json")}
    keys: dict[str, _Keys] = {}
    parsed: dict[int, tuple[dict, dict]] = {}  # per grid point: its labels and configuration, parsed once
    for row in _rows_one_by_one(con, "runs", "rowid, run_key, point, rep, seed, t_90, t_end, censored, code_version, "
                                             "finished_at, layout, result"):
        rowid, stored, point, rep, seed, t90, tend, cens, version_text, fin, layout, blob = row
        try:
            if point not in points:
                raise KeyError(f"grid point {point} does not read")
            exp, labels, ck = points[point]
            if ck not in configs:
                raise KeyError(f"configuration {ck} does not read")
            cj = configs[ck]
            if point not in parsed:
                labels_obj, config_obj = json.loads(labels), json.loads(cj)
                if not isinstance(labels_obj, dict) or not isinstance(config_obj, dict):
                    raise ValueError("labels or configuration not a JSON object")
                parsed[point] = (labels_obj, config_obj)
            labels_obj, config_obj = parsed[point]
            if isinstance(rep, bool) or not isinstance(rep, int) or not isinstance(seed, int):
                raise TypeError(f"rep {rep!r} or seed {seed!r} is not an integer")
            if cj not in keys:
                keys[cj] = _Keys(cj)
            run_key = keys[cj](stored, seed)
            result_json = Store._result_json(layouts, config_obj, t90, tend, cens, seed, version_text, layout, blob)
            json.loads(result_json)
        except _DECODE_ERRORS as exc:
            problems.append(f"runs row {rowid}: {type(exc).__name__}: {exc}")
            continue
        yield (NewRun(run_key, exp, labels, rep, ck, cj, seed, t90, tend, bool(cens), result_json, version_text),
               _time_out(fin))


def check_ledger(path: str | Path) -> LedgerCheck:
    """Check a ledger fully: SQLite's ``PRAGMA integrity_check``, the schema's invariants, and that every
    run's row reads and its result decodes. Never writes; works on a damaged ledger (that is its use)."""
    p = Path(path)
    con, version = _raw_readonly(p)
    report = LedgerCheck(p, version, None, 0)
    try:
        try:
            report.problems.extend(_problems(con, version, full=True, limit=20))
        except sqlite3.DatabaseError as exc:
            report.problems.append(f"SQLite cannot read it ({exc})")
        try:
            report.runs = con.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
        except sqlite3.DatabaseError as exc:
            report.problems.append(f"the runs table cannot be counted ({exc})")
        experiments: set[str] = set()
        bad_runs: list[str] = []
        for run, _ in _intact_runs(con, p, version, bad_runs):
            report.readable += 1
            experiments.add(run.experiment)
        report.problems.extend(bad_runs)
        if report.runs is not None and report.readable < report.runs and not bad_runs:
            report.problems.append(f"{report.runs - report.readable} run(s) cannot be read")
        report.experiments = sorted(experiments)
    finally:
        con.close()
    return report


def recover_ledger(source: str | Path, target: str | Path, batch: int = 2000, progress=None) -> tuple[int, LedgerCheck]:
    """Copy every intact run of a (possibly damaged) ledger ``source`` into a new ledger ``target``.

    A run is copied when its row reads and its result decodes (:func:`check_ledger` counts the
    same); its per-step data, metrics and the experiments' plug-in identities are copied when they
    read. Returns ``(runs copied, the check of source)``; ``target`` passes :func:`check_ledger`.
    ``target`` must not exist; on any failure it is removed.
    """
    src_path, dst_path = Path(source), Path(target)
    if dst_path.exists():
        raise ConfigError("NEW", str(target), "already exists; recover into a new file")
    if src_path.resolve() == dst_path.resolve():
        raise ConfigError("NEW", str(target), "must differ from OLD")
    report = check_ledger(src_path)
    con, version = _raw_readonly(src_path)
    copied = 0
    try:
        with open_store(dst_path) as dst:
            pending: list[tuple[NewRun, str]] = []
            keys: set[str] = set()
            for item in _intact_runs(con, src_path, version, []):
                pending.append(item)
                keys.add(item[0].run_key)
                if len(pending) >= batch:
                    copied += dst._insert(pending)
                    pending.clear()
                    if progress:
                        progress(copied, report.readable)
            copied += dst._insert(pending)
            if progress:
                progress(copied, report.readable)
            tables = {name for (name,) in con.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
            extra = [("collected", "run_key, data", "INSERT OR IGNORE INTO collected (run_key, data) VALUES (?, ?)"),
                     ("metrics", "run_key, name, value",
                      "INSERT OR IGNORE INTO metrics (run_key, name, value) VALUES (?, ?, ?)"),
                     ("plugins", "experiment, plugin, identity",
                      "INSERT OR IGNORE INTO plugins (experiment, plugin, identity) VALUES (?, ?, ?)")]
            dst._con.execute("BEGIN IMMEDIATE")
            for name, cols, insert in extra:
                if name in tables:
                    rows = [r for r in _rows_one_by_one(con, name, cols) if name == "plugins" or r[0] in keys]
                    dst._con.executemany(insert, rows)
            dst._con.execute("COMMIT")
    except BaseException:
        for suffix in ("", "-wal", "-shm"):
            Path(f"{dst_path}{suffix}").unlink(missing_ok=True)
        raise
    finally:
        con.close()
    return copied, report


def runs_frame(store, experiment: str | None = None):
    """Every stored run (of ``experiment``, or all) as a DataFrame: labels, rep, keys, :func:`result_row`,
    then one column per stored custom metric (:mod:`swarmforage.metrics`; NaN where a run lacks it)."""
    import pandas as pd

    names = [experiment] if experiment is not None else store.experiments()
    metrics = store.metrics(experiment)
    metric_names = sorted({m for values in metrics.values() for m in values})
    rows = []
    for name in names:
        for run in store.runs(name, with_results=True):
            row: dict[str, Any] = {"experiment": run.experiment, **run.labels, "rep": run.rep, "run_key": run.run_key}
            row.update(result_row(run.result or {}))
            values = metrics.get(run.run_key, {})
            for m in metric_names:
                v = values.get(m)
                row[m] = math.nan if v is None else v
            rows.append(row)
    return pd.DataFrame(rows)
