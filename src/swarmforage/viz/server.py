"""The ledger browser: a local web page over a results ledger that replays any stored run.

::

    swarmforage serve --store results.sqlite [--port 8000]     # then open http://127.0.0.1:8000/

Pages (all read the ledger read-only, through :func:`swarmforage.store.open_store`):

``/``
    the experiments with their run counts.
``/runs?experiment=E[&LABEL=VALUE ...][&sort=t_90|-t_90]``
    the grid points of ``E`` (runs grouped by their labels, with the median time) and its
    runs, filtered by any label (world, algorithm, ...) and sortable by t_90 (a censored
    run sorts by its time limit, a lower bound on its t_90).
``/run/KEY``
    one run's stored metrics; the run is re-simulated from its stored configuration and
    seed with recording on (``simulate(config, seed, record_every=...)``), the page says
    whether the replay's t_90 equals the stored one, and shows the player
    (:func:`swarmforage.viz.player.recording_html`). Replays are cached per run key. When
    the run names plug-ins, the page lists the identity of each one's code loaded now beside
    the one recorded with the run's experiment, and says so when they differ.
``/api/runs?experiment=E...`` and ``/api/run/KEY``
    the same as JSON.

What the page may ask is closed: an experiment must be one of the ledger's, a label name
and value must occur in it, a run key must be one of its keys (64 hex digits), and any
other query parameter, path or value is refused with HTTP 400 or 404 before anything is
read; no configuration comes from the page and no file other than the ledger is opened.
The server binds 127.0.0.1 by default, answers only ``GET`` and ``HEAD`` (any other method:
405) and only requests addressed to a local host name (a guard against DNS rebinding).

Every string read from the ledger is data, never markup: it is HTML-escaped in text and
attributes (run keys, labels, rep/seed cells, experiment names, reasons), and JSON inside a
``<script>`` has ``<``, ``>``, ``&`` and U+2028/U+2029 written as ``\\uXXXX``; a run key
that is not 64 hex digits gets no link.

Work is bounded (docs/reliability.md): at most :data:`MAX_REPLAYS` replays run at once and
:data:`MAX_WAITING` more wait (beyond that: 503 with ``Retry-After``); a replay that would
record more than :data:`MAX_REPLAY_CELLS` frame-robots or simulate more than
:data:`MAX_REPLAY_ROBOT_SECONDS` robot-seconds is refused with 422 before it starts; a replay
that runs past the stored run's end is stopped there (it does not reproduce the run); a
replay of an ALNS run plans in memory only (no plan-cache file). SIGTERM/SIGINT stop the
server within seconds, also mid-replay (the replay is abandoned at its next snapshot).
A built run page is cached with its replay, so a cached hit is not rebuilt. A ledger that
cannot be read (damaged, or with contents that do not decode) gives a one-line 4xx page,
never a traceback.
"""

from __future__ import annotations

import html
import json
import math
import re
import socket
import sqlite3
import statistics
import sys
import threading
import time
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from urllib.parse import urlencode

from starlette.applications import Starlette
from starlette.middleware import Middleware
from starlette.middleware.trustedhost import TrustedHostMiddleware
from starlette.requests import Request
from starlette.responses import HTMLResponse, JSONResponse
from starlette.routing import Route

from ..config import ConfigError, SimConfig
from ..store import StoredRun, open_store

__all__ = ["create_app", "ReplayCache", "Replay", "serve", "serve_in_thread", "RunningServer", "bind_socket",
           "LOCAL_HOSTS", "ROW_LIMIT", "MAX_REPLAYS", "MAX_WAITING", "MAX_REPLAY_CELLS", "MAX_REPLAY_ROBOT_SECONDS",
           "check_record_every", "COMPARED_FIELDS"]

#: Host names the server answers to.
LOCAL_HOSTS = ("127.0.0.1", "localhost")
#: Most runs one listing shows (narrow the filter for the rest).
ROW_LIMIT = 500
_KEY = re.compile(r"[0-9a-f]{64}")
_SORTS = ("t_90", "-t_90")
#: Replays simulated at the same time (each holds a CPU core).
MAX_REPLAYS = 2
#: Replay requests that may wait for a turn; more are refused with 503.
MAX_WAITING = 8
#: Most snapshot cells (frames × robots) one replay may record: about 28 bytes each in memory and
#: 9 bytes in the page, so at most ~84 MB and a ~28 MB page (the study's 36-robot run censored at
#: 36,000 s, recorded every 0.5 s, is 2.6 million).
MAX_REPLAY_CELLS = 3_000_000
#: Most robot-seconds (robots × stored end time, simulated s) one replay may simulate: the
#: 36-robot run censored at 36,000 s is 1.3 million (tens of seconds of one core).
MAX_REPLAY_ROBOT_SECONDS = 5_000_000
#: Seconds ``Retry-After`` suggests when every replay slot and queue place is taken.
RETRY_AFTER_S = 10


class Refused(Exception):
    """A request the ledger does not back: HTTP ``status`` with a one-line reason."""

    def __init__(self, status: int, reason: str):
        super().__init__(reason)
        self.status, self.reason = status, reason


#: Result fields a replay is compared on (every field of ``RunResult.to_dict`` but the code version and
#: the configuration, which the replay takes from the stored run).
COMPARED_FIELDS = ("t_90", "t_end", "censored", "picked", "delivered", "pick_times", "picked_by", "robot_distance",
                   "robot_picks", "time_in_state", "broadcast_time", "steps", "seed")


@dataclass(frozen=True)
class Replay:
    """A stored run re-simulated with recording on.

    ``differences`` names the result fields (:data:`COMPARED_FIELDS` the stored result holds)
    whose replayed value is not exactly the stored one; ``stopped`` says why the replay was cut
    short (it ran past the stored end time), ``None`` when it ran to its own end.
    """

    run_key: str
    stored_t_90: float | None  # s
    replay_t_90: float | None  # s
    recording: Any  # swarmforage.recording.Recording (None when the replay was stopped)
    seconds: float  # wall-clock time of the replay
    differences: tuple[str, ...] = ()
    stopped: str | None = None

    @property
    def matches(self) -> bool:
        """The replay reproduced the whole stored result: every compared field exactly equal (not t_90 alone:
        two censored runs both have ``t_90 = None``), and it ran to the stored end."""
        return self.stopped is None and not self.differences and self.stored_t_90 == self.replay_t_90


def _differences(stored: Any, replayed: dict[str, Any]) -> tuple[str, ...]:
    """The :data:`COMPARED_FIELDS` of the stored result (a dict) whose value differs from the replay's."""
    if not isinstance(stored, dict):
        return ("result",)
    fields = [f for f in COMPARED_FIELDS if f in stored]
    if not fields:
        return ("result",)
    return tuple(f for f in fields if _canonical(stored[f]) != _canonical(replayed.get(f)))


def _canonical(v: Any) -> str:
    return json.dumps(v, sort_keys=True, allow_nan=True)


class _Stopped(Exception):
    """Raised from a replay's progress callback to stop it (the server is stopping, or it ran too long)."""


def _stored_config(run: StoredRun) -> SimConfig | None:
    """The run's configuration from the ledger, ``None`` when it is not a simulation run."""
    cfg = getattr(run, "config", None)
    if cfg is None and isinstance(run.result, dict):
        cfg = run.result.get("config")
    if isinstance(cfg, SimConfig):
        return cfg
    if isinstance(cfg, dict):
        try:
            return SimConfig.from_dict(cfg)
        except ConfigError as exc:
            raise Refused(422, f"run {run.run_key}: its stored configuration cannot be read here ({exc}); if it names a "
                               "plug-in, start swarmforage serve with --plugin FILE.py") from None
    return None


class ReplayCache:
    """Replays by run key, the ``size`` most recent kept with their built pages; bounded work.

    At most ``max_running`` replays simulate at once and ``max_waiting`` more wait for a turn
    (beyond that :class:`Refused` 503); one run key is replayed at most once at a time.
    :meth:`stop` makes waiting and running replays give up (the server is stopping).
    """

    def __init__(self, record_every: float = 0.5, size: int = 8, max_running: int = MAX_REPLAYS,
                 max_waiting: int = MAX_WAITING, max_cells: int = MAX_REPLAY_CELLS,
                 max_robot_seconds: float = MAX_REPLAY_ROBOT_SECONDS):
        self.record_every, self.size = check_record_every(record_every), int(size)
        self.max_running, self.max_waiting = int(max_running), int(max_waiting)
        self.max_cells, self.max_robot_seconds = int(max_cells), float(max_robot_seconds)
        self._done: OrderedDict[str, Replay] = OrderedDict()
        self._pages: dict[str, str] = {}
        self._locks: dict[str, threading.Lock] = {}
        self._guard = threading.Lock()
        self._slots = threading.BoundedSemaphore(self.max_running)
        self._stopping = threading.Event()
        self._admitted = 0  # replays running or waiting
        self.computed = 0  # replays simulated so far (cache misses)
        self.running = 0  # replays simulating now
        self.peak_running = 0  # most replays that simulated at once
        self.peak_admitted = 0  # most replays running or waiting at once

    def stop(self) -> None:
        """Make every waiting and running replay give up (503); later ones are refused."""
        self._stopping.set()

    def page(self, run_key: str, build) -> str:
        """The built page of a cached replay (``build()`` once per cached replay)."""
        with self._guard:
            if run_key in self._pages:
                return self._pages[run_key]
        text = build()
        with self._guard:
            if run_key in self._done:
                self._pages[run_key] = text
        return text

    def get(self, run: StoredRun) -> Replay:
        """The replay of ``run`` (from the cache when there)."""
        with self._guard:
            if run.run_key in self._done:
                self._done.move_to_end(run.run_key)
                return self._done[run.run_key]
        config = _stored_config(run)
        if config is None:
            raise Refused(404, f"run {run.run_key} is not a simulation run (its result holds no configuration)")
        end = self._check_size(run, config)
        with self._guard:
            if self._stopping.is_set():
                raise Refused(503, "the server is stopping")
            if self._admitted >= self.max_running + self.max_waiting:
                raise Refused(503, f"{self._admitted} replays are running or waiting (at most {self.max_running} "
                                   f"run at once, {self.max_waiting} wait); try again in a few seconds")
            self._admitted += 1
            self.peak_admitted = max(self.peak_admitted, self._admitted)
            lock = self._locks.setdefault(run.run_key, threading.Lock())
        try:
            self._wait(lock)
            try:
                with self._guard:
                    if run.run_key in self._done:
                        return self._done[run.run_key]
                self._wait(self._slots)
                try:
                    replay = self._simulate(run, config, end)
                finally:
                    self._slots.release()
                with self._guard:
                    self.computed += 1
                    self._done[run.run_key] = replay
                    while len(self._done) > self.size:
                        old, _ = self._done.popitem(last=False)
                        self._pages.pop(old, None)
            finally:
                lock.release()
        finally:
            with self._guard:
                self._admitted -= 1
                if self._admitted == 0:
                    self._locks.clear()
        return replay

    def _wait(self, lock) -> None:
        """Acquire ``lock``, giving up with 503 when the server stops meanwhile."""
        while not lock.acquire(timeout=0.2):
            if self._stopping.is_set():
                raise Refused(503, "the server is stopping")
        if self._stopping.is_set():
            lock.release()
            raise Refused(503, "the server is stopping")

    def _check_size(self, run: StoredRun, config: SimConfig) -> float:
        """The stored end time (s) after checking the replay fits the limits (422 naming the limit)."""
        end = run.t_end
        if isinstance(end, bool) or not isinstance(end, (int, float)) or not math.isfinite(end) or end < 0:
            raise Refused(422, f"run {run.run_key}: its stored end time t_end = {end!r} is not a finite number "
                               "of seconds, so its replay cannot be bounded; it is not replayed")
        n = config.swarm.n_robots
        cells = (math.floor(end / self.record_every) + 2) * n
        if cells > self.max_cells:
            every = end * n / self.max_cells
            raise Refused(422, f"run {run.run_key}: replaying it would record {cells:,} snapshot cells ({n} robots "
                               f"over {end:g} s every {self.record_every:g} s), over this server's limit of "
                               f"{self.max_cells:,}; start swarmforage serve with --record-every {every:.2g} or more")
        if end * n > self.max_robot_seconds:
            raise Refused(422, f"run {run.run_key}: replaying it would simulate {end * n:,.0f} robot-seconds ({n} "
                               f"robots for {end:g} s), over this server's limit of {self.max_robot_seconds:,.0f}; "
                               "replay it with swarmforage run --seed SEED --record (no limit there)")
        return float(end)

    def _simulate(self, run: StoredRun, config: SimConfig, end: float) -> Replay:
        from ..simulation import simulate

        limit = end + self.record_every  # the stored run ended at `end`: a replay past it does not reproduce it

        def watch(p) -> None:
            if self._stopping.is_set():
                raise _Stopped("the server is stopping")
            if p.sim_time > limit:
                raise _Stopped(f"the replay was still running at t = {p.sim_time:g} s, past the stored end "
                               f"t_end = {end:g} s, and was stopped there")

        t0 = time.perf_counter()
        with self._guard:
            self.running += 1
            self.peak_running = max(self.peak_running, self.running)
        try:
            routes = _plan_in_memory(config)
            result = simulate(config, int(run.seed), record_every=self.record_every, routes=routes,
                              progress=watch, progress_every=self.record_every)
        except _Stopped as exc:
            if self._stopping.is_set():
                raise Refused(503, "the server is stopping") from None
            return Replay(run.run_key, run.t_90, None, None, time.perf_counter() - t0, ("t_end",), str(exc))
        finally:
            with self._guard:
                self.running -= 1
        return Replay(run.run_key, run.t_90, result.t_90, result.recording, time.perf_counter() - t0,
                      _differences(run.result, result.to_dict()))


_PLANS: Any = None


def _plan_in_memory(config: SimConfig):
    """Routes of an ALNS configuration from a memory-only plan cache (the server opens no file but the
    ledger: no plan-cache file is read or written); ``None`` for other controllers."""
    global _PLANS
    if getattr(config.controller, "kind", None) != "alns":
        return None
    from ..planning import PlanCache, routes_for

    if _PLANS is None:
        _PLANS = PlanCache(folder=False)
    return routes_for(config, cache=_PLANS)


def check_record_every(value: Any) -> float:
    """``--record-every`` as a float: a finite number of simulated seconds > 0 (else :class:`ConfigError`)."""
    try:
        every = float(value)
    except (TypeError, ValueError):
        raise ConfigError("--record-every", value, "must be a number of simulated seconds > 0") from None
    if isinstance(value, bool) or not math.isfinite(every) or every <= 0:
        raise ConfigError("--record-every", value, "must be a finite number of simulated seconds > 0")
    return every


# --------------------------------------------------------------------------- reading the ledger
class _Ledger:
    """Read-only access for one request: a fresh connection per call (SQLite connections are per thread).

    A ledger that cannot be read now (damaged, truncated while served, contents that do not
    decode) is :class:`Refused` 422 with one line naming what is wrong, never a traceback.
    """

    def __init__(self, path: Path):
        self.path = path

    def _read(self, read):
        try:
            with open_store(self.path, readonly=True) as st:
                return read(st)
        except Refused:
            raise
        except ConfigError as exc:
            raise Refused(422, str(exc)) from None
        except sqlite3.DatabaseError as exc:
            raise Refused(422, f"the ledger {self.path} cannot be read now: it is damaged ({exc}); "
                               f"see swarmforage ledger check {self.path}") from None
        except (ValueError, TypeError, KeyError, IndexError, AttributeError, OverflowError) as exc:
            raise Refused(422, f"the ledger {self.path} holds contents this swarmforage cannot decode "
                               f"({type(exc).__name__}: {exc}); see swarmforage ledger check {self.path}") from None

    def experiments(self) -> list[tuple[str, int]]:
        return self._read(lambda st: [(e, st.count(e)) for e in st.experiments()])

    def runs(self, experiment: str, with_results: bool = False) -> list[StoredRun]:
        def read(st):
            if experiment not in st.experiments():
                raise Refused(404, f"experiment {experiment!r} is not in this ledger")
            return st.runs(experiment, with_results=with_results)
        return self._read(read)

    def plugins(self, experiment: str) -> dict[str, str]:
        return self._read(lambda st: st.plugin_identities(experiment))

    def run(self, key: str) -> StoredRun:
        if not _KEY.fullmatch(key):
            raise Refused(400, "a run key is 64 lowercase hex digits")
        run = self._read(lambda st: st.run(key))  # that run's result only, not its experiment's
        if run is None:
            raise Refused(404, f"run {key} is not in this ledger")
        return run


def _esc(v: Any, quote: bool = True) -> str:  # noqa: ARG001 - always quotes (same call as html.escape)
    """Any stored value as HTML text or a quoted attribute value (``&<>"'`` always escaped)."""
    return html.escape(v if isinstance(v, str) else str(v), quote=True)


def _seconds(x: Any) -> float | None:
    """A stored time as a float, ``None`` unless it is a finite number (a text in a REAL column is not)."""
    if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
        return None
    return float(x)


def _label_text(v: Any) -> str:
    return v if isinstance(v, str) else json.dumps(v)


def _select(request: Request, ledger: _Ledger) -> tuple[str, list[StoredRun], dict[str, str], str | None,
                                                         dict[str, list[str]]]:
    """Validate a listing's query (experiment, label filters, sort) against the ledger; filter and sort."""
    params = list(request.query_params.multi_items())
    names = [k for k, _ in params]
    if len(set(names)) != len(names):
        raise Refused(400, "each query parameter may be given once")
    query = dict(params)
    experiment = query.pop("experiment", None)
    if experiment is None:
        raise Refused(400, "choose an experiment: ?experiment=NAME")
    sort = query.pop("sort", None)
    if sort not in (None, "", *_SORTS):
        raise Refused(400, f"sort must be one of {', '.join(_SORTS)}")
    runs = ledger.runs(experiment)
    values: dict[str, set[str]] = {}
    for r in runs:
        for k, v in r.labels.items():
            values.setdefault(k, set()).add(_label_text(v))
    choices = {k: sorted(v) for k, v in sorted(values.items())}
    filters = {k: v for k, v in query.items() if v != ""}
    for k, v in filters.items():
        if k not in choices:
            raise Refused(400, f"{k!r} is not a label of experiment {experiment!r} "
                               f"(labels: {', '.join(choices) or 'none'})")
        if v not in choices[k]:
            raise Refused(400, f"{k}={v!r} does not occur in experiment {experiment!r}")
    chosen = [r for r in runs if all(_label_text(r.labels.get(k)) == v for k, v in filters.items())]
    if sort:
        nan_last = math.inf if sort == "t_90" else -math.inf
        chosen.sort(key=lambda r: (t if (t := _seconds(r.time)) is not None else nan_last),
                    reverse=sort.startswith("-"))
    return experiment, chosen, filters, sort or None, choices


def _run_json(r: StoredRun) -> dict[str, Any]:
    return {"run_key": r.run_key, "experiment": r.experiment, "labels": r.labels, "rep": r.rep, "seed": r.seed,
            "config_key": r.config_key, "t_90": r.t_90, "t_end": r.t_end, "censored": r.censored}


def _grid_points(runs: list[StoredRun]) -> list[dict[str, Any]]:
    """Runs grouped by their labels and configuration: count, censored count, median time (s; censored
    runs at their limit). Runs of different configurations under the same labels are separate points
    (``config_key`` tells them apart; ``same_labels`` counts the configurations sharing the labels)."""
    groups: dict[tuple[str, str], list[StoredRun]] = {}
    for r in runs:
        groups.setdefault((json.dumps(r.labels, sort_keys=True), str(r.config_key)), []).append(r)
    per_labels: dict[str, int] = {}
    for labels, _ in groups:
        per_labels[labels] = per_labels.get(labels, 0) + 1
    out = []
    for (labels, config_key), rs in sorted(groups.items()):
        times = [t for r in rs if (t := _seconds(r.time)) is not None]
        out.append({"labels": json.loads(labels), "config_key": config_key, "same_labels": per_labels[labels],
                    "runs": len(rs), "censored": sum(bool(r.censored) for r in rs),
                    "median_time": statistics.median(times) if times else None})
    return out


# --------------------------------------------------------------------------- pages
_CSS = """
body { font: 14px/1.4 system-ui, sans-serif; margin: 16px; color: #222; }
table { border-collapse: collapse; margin: 8px 0 16px 0; }
th, td { padding: 3px 9px; border-bottom: 1px solid #e4e4e4; text-align: left; }
th { background: #f4f4f4; }
td.num { text-align: right; font-family: monospace; }
.ok { color: #1a7f37; font-weight: 600; } .bad { color: #c62828; font-weight: 600; }
form.filter label { margin-right: 12px; }
"""


def _page(title: str, body: str) -> str:
    return (f"<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><link rel=\"icon\" href=\"data:,\">"
            f"<title>{html.escape(title)}</title>"
            f"<style>{_CSS}</style></head><body>\n<p><a href=\"/\">swarmforage ledger</a></p>\n"
            f"<h1>{html.escape(title)}</h1>\n{body}\n</body></html>\n")


def _fmt_s(x: Any) -> str:
    """A time (s) with 3 decimals; "–" for ``None``; anything else (a stored text) escaped as it is."""
    if x is None:
        return "–"
    t = _seconds(x)
    return f"{t:.3f}" if t is not None else _esc(x)


def _labels_text(labels: dict[str, Any]) -> str:
    return ", ".join(f"{k}={_label_text(v)}" for k, v in sorted(labels.items()))


def _index_page(ledger: _Ledger) -> str:
    rows = "".join(f'<tr><td><a href="{_esc("/runs?" + urlencode({"experiment": e}))}">{_esc(e)}</a></td>'
                   f'<td class="num">{_esc(n)}</td></tr>' for e, n in ledger.experiments())
    body = (f"<p>ledger <code>{html.escape(str(ledger.path))}</code> (read-only)</p>\n"
            f"<table id=\"experiments\"><tr><th>experiment</th><th>runs</th></tr>{rows}</table>")
    return _page("experiments", body)


def _runs_page(experiment: str, runs: list[StoredRun], filters: dict[str, str], sort: str | None,
               choices: dict[str, list[str]]) -> str:
    esc = _esc
    form = [f'<form class="filter" method="get" action="/runs"><input type="hidden" name="experiment" '
            f'value="{esc(experiment, quote=True)}">']
    for name, vals in choices.items():
        opts = "".join(f'<option value="{esc(v, quote=True)}"{" selected" if filters.get(name) == v else ""}>'
                       f"{esc(v)}</option>" for v in vals)
        form.append(f'<label>{esc(name)} <select name="{esc(name, quote=True)}"><option value="">all</option>'
                    f"{opts}</select></label>")
    sorts = "".join(f'<option value="{s}"{" selected" if sort == s else ""}>{d}</option>'
                    for s, d in (("", "run key"), ("t_90", "t_90 ascending"), ("-t_90", "t_90 descending")))
    form.append(f'<label>sort <select name="sort">{sorts}</select></label><button type="submit">show</button></form>')

    def link(**extra) -> str:
        q = {"experiment": experiment, **filters, **extra}
        return "/runs?" + urlencode({k: v for k, v in q.items() if v})

    grid = _grid_points(runs)

    def point_label(p) -> str:
        text = esc(_labels_text(p["labels"]))
        if p["same_labels"] > 1:  # several configurations share these labels: never merged, told apart
            text += f' <span class="bad">(configuration {esc(p["config_key"][:12])})</span>'
        return text

    points = "".join(
        f'<tr><td><a href="{esc(link(**{k: _label_text(v) for k, v in p["labels"].items()}), quote=True)}">'
        f'{point_label(p)}</a></td><td class="num">{p["runs"]}</td>'
        f'<td class="num">{p["censored"]}</td><td class="num">{_fmt_s(p["median_time"])}</td></tr>'
        for p in grid)
    mixed = sorted({_labels_text(p["labels"]) for p in grid if p["same_labels"] > 1})
    warning = (f'<p id="mixed-configurations" class="bad">{len(mixed)} label set(s) hold runs of more than one '
               f'configuration (listed separately, by configuration key): {esc("; ".join(mixed))}</p>\n'
               if mixed else "")

    def replay_cell(key: str) -> str:
        return f'<a href="/run/{key}">replay</a>' if _KEY.fullmatch(key) else "–"  # only a real key is a link

    shown = runs[:ROW_LIMIT]
    rows = "".join(
        f'<tr class="run" data-key="{esc(r.run_key)}"><td>{esc(_labels_text(r.labels))}</td>'
        f'<td class="num">{esc(r.rep)}</td><td class="num">{esc(r.seed)}</td><td class="num t90">{_fmt_s(r.t_90)}</td>'
        f'<td class="num">{_fmt_s(r.t_end)}</td><td>{"yes" if r.censored else "no"}</td>'
        f'<td>{replay_cell(str(r.run_key))}</td></tr>'
        for r in shown)
    more = (f"<p>showing the first {ROW_LIMIT} of {len(runs)} runs: narrow the filter for the rest</p>"
            if len(runs) > ROW_LIMIT else "")
    flip = "-t_90" if sort == "t_90" else "t_90"
    body = ("".join(form) + f"\n<h2>grid points</h2>\n{warning}<table id=\"points\"><tr><th>labels</th><th>runs</th>"
            "<th>censored</th><th>median time (s)</th></tr>" + points + "</table>\n"
            f"<h2>runs ({len(runs)})</h2>{more}\n<table id=\"runs\"><tr><th>labels</th><th>rep</th><th>seed</th>"
            f'<th><a href="{esc(link(sort=flip), quote=True)}">t_90 (s)</a></th><th>t_end (s)</th><th>censored</th>'
            f"<th></th></tr>{rows}</table>")
    return _page(f"experiment {experiment}", body)


def _metrics(run: StoredRun) -> dict[str, Any]:
    res = run.result if isinstance(run.result, dict) else {}
    m = {"experiment": run.experiment, "labels": _labels_text(run.labels), "rep": run.rep, "seed": run.seed,
         "t_90 (s)": _fmt_s(run.t_90), "t_end (s)": _fmt_s(run.t_end), "censored": run.censored}
    for k in ("picked", "delivered", "steps", "version"):
        if k in res:
            m[k] = res[k]
    cfg = _stored_config(run)
    if cfg is not None:
        m["configuration"] = cfg.label
    return m


def _plugin_codes(run: StoredRun, stored: dict[str, str]) -> dict[str, dict[str, str | None]]:
    """``{plug-in: {"stored": identity | None, "loaded": identity}}`` for each plug-in the run's
    configuration names: the code recorded with its experiment's runs and the code registered now."""
    from ..plugins import in_use

    cfg = _stored_config(run)
    loaded = in_use([cfg.to_dict()]).identities() if cfg is not None else {}
    return {name: {"stored": stored.get(name), "loaded": identity} for name, identity in loaded.items()}


def _plugin_html(codes: dict[str, dict[str, str | None]]) -> str:
    if not codes:
        return ""
    esc = _esc
    changed = [n for n, c in codes.items() if c["stored"] not in (None, c["loaded"])]
    listed = "; ".join(f"{esc(n)}: code {esc(str(c['loaded']))} loaded now"
                       + ("" if c["stored"] is None else f", code {esc(c['stored'])} made the run") for n, c in codes.items())
    if changed:
        return (f'<p id="plugin-check" class="bad" data-match="0">plug-ins: {listed}. The replay runs the loaded code, '
                "which is not the code that made the run: the plug-in was edited since</p>")
    return f'<p id="plugin-check" class="ok" data-match="1">plug-ins: {listed}</p>'


def _run_page(run: StoredRun, replay: Replay, plugins: dict[str, dict[str, str | None]]) -> str:
    from .player import recording_html

    esc = _esc
    rows = "".join(f"<tr><th>{esc(k)}</th><td>{esc(str(v))}</td></tr>" for k, v in _metrics(run).items())
    how = (f"re-simulated from the stored configuration and seed in {replay.seconds:.2f} s, compared on "
           f"{', '.join(COMPARED_FIELDS)}")
    if replay.matches:
        verdict = (f'<p id="replay-check" class="ok" data-match="1">replay t_90 = {_fmt_s(replay.replay_t_90)} s '
                   f"equals the stored t_90 = {_fmt_s(replay.stored_t_90)} s, and so does every other field of "
                   f"the result ({how})</p>")
    elif replay.stopped is not None:
        verdict = (f'<p id="replay-check" class="bad" data-match="0">{esc(replay.stopped)}: this code does not '
                   "reproduce the run (another code version, or an edited plug-in?)</p>")
    else:
        verdict = (f'<p id="replay-check" class="bad" data-match="0">replay t_90 = {_fmt_s(replay.replay_t_90)} s, '
                   f"stored t_90 = {_fmt_s(replay.stored_t_90)} s; the replay differs in "
                   f"{esc(', '.join(replay.differences) or 't_90')} ({how}): this code does not reproduce the run "
                   "(another code version, or an edited plug-in?)</p>")
    player = recording_html(replay.recording) if replay.recording is not None else ""
    body = (f'<p>run key <code>{esc(run.run_key)}</code></p>\n<table id="metrics">{rows}</table>\n{verdict}\n'
            f"{_plugin_html(plugins)}\n{player}")
    return _page(f"run of {run.experiment}", body)


# --------------------------------------------------------------------------- the application
def create_app(store: str | Path, record_every: float = 0.5, cache_size: int = 8, *, max_replays: int = MAX_REPLAYS,
               max_waiting: int = MAX_WAITING, max_replay_cells: int = MAX_REPLAY_CELLS,
               max_replay_robot_seconds: float = MAX_REPLAY_ROBOT_SECONDS) -> Starlette:
    """The Starlette application serving ledger ``store`` (checked to be a readable ledger now).

    ``record_every`` (simulated s, finite, > 0) is the replays' recording interval; the
    ``max_*`` limits bound the replays (module docstring). Attributes set on ``app.state``:
    ``ledger_path`` and ``replays`` (the :class:`ReplayCache`).
    """
    path = Path(store)
    replays = ReplayCache(record_every, cache_size, max_replays, max_waiting, max_replay_cells,
                          max_replay_robot_seconds)  # a bad --record-every is refused before the ledger is read
    open_store(path, readonly=True).close()  # a missing, foreign or damaged file fails here, with its one-line error
    ledger = _Ledger(path)

    def refusal(request: Request, status: int, reason: str):
        headers = {"Retry-After": str(RETRY_AFTER_S)} if status == 503 else None
        if request.url.path.startswith("/api/"):
            return JSONResponse({"error": reason}, status_code=status, headers=headers)
        return HTMLResponse(_page(f"refused ({status})", f"<p>{_esc(reason)}</p>"), status_code=status,
                            headers=headers)

    def guarded(handler):
        def endpoint(request: Request):
            try:
                return handler(request)
            except Refused as exc:
                return refusal(request, exc.status, exc.reason)
            except Exception as exc:  # noqa: BLE001 - a page never shows a traceback; one line on stderr
                line = f"{type(exc).__name__}: {exc}".splitlines()[0][:300]
                print(f"swarmforage serve: error: {request.url.path}: {line}", file=sys.stderr, flush=True)
                return refusal(request, 500, f"this request failed ({line})")
        return endpoint

    def no_query(request: Request) -> None:
        if request.query_params:
            raise Refused(400, "this page takes no query parameters")

    def index(request: Request):
        no_query(request)
        return HTMLResponse(_index_page(ledger))

    def runs_page(request: Request):
        return HTMLResponse(_runs_page(*_select(request, ledger)))

    def runs_api(request: Request):
        experiment, runs, filters, sort, _ = _select(request, ledger)
        return JSONResponse({"experiment": experiment, "filters": filters, "sort": sort,
                             "runs": [_run_json(r) for r in runs]})

    def run_page(request: Request):
        no_query(request)
        run = ledger.run(request.path_params["key"])
        replay = replays.get(run)
        return HTMLResponse(replays.page(run.run_key, lambda: _run_page(
            run, replay, _plugin_codes(run, ledger.plugins(run.experiment)))))

    def run_api(request: Request):
        no_query(request)
        run = ledger.run(request.path_params["key"])
        rep = replays.get(run)
        plugins = _plugin_codes(run, ledger.plugins(run.experiment))
        rec = rep.recording
        return JSONResponse({**_run_json(run), "replay_t_90": rep.replay_t_90, "matches": rep.matches,
                             "differences": list(rep.differences), "stopped": rep.stopped, "plugins": plugins,
                             "replay_seconds": rep.seconds, "frames": rec.n_frames if rec is not None else 0,
                             "recorded_until": float(rec.times[-1]) if rec is not None else None})

    routes = [Route("/", guarded(index), methods=["GET", "HEAD"]),
              Route("/runs", guarded(runs_page), methods=["GET", "HEAD"]),
              Route("/api/runs", guarded(runs_api), methods=["GET", "HEAD"]),
              Route("/run/{key}", guarded(run_page), methods=["GET", "HEAD"]),
              Route("/api/run/{key}", guarded(run_api), methods=["GET", "HEAD"])]
    app = Starlette(routes=routes, middleware=[Middleware(TrustedHostMiddleware, allowed_hosts=list(LOCAL_HOSTS))])
    app.state.ledger_path = path
    app.state.replays = replays
    return app


def bind_socket(host: str = "127.0.0.1", port: int = 8000) -> socket.socket:
    """A listening TCP socket on ``host:port`` (port 0: a free one; read it from ``getsockname()``)."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host, port))
    except OSError as exc:
        sock.close()
        raise ConfigError("--port", port, f"must be a free port on {host} ({exc.strerror or exc})") from None
    sock.listen(64)
    return sock


#: Seconds the server waits, once told to stop, for requests still being answered.
SHUTDOWN_GRACE_S = 3


def _uvicorn_server(app: Starlette):
    """A uvicorn server for ``app`` whose stop (a signal, or ``should_exit``) also stops the replays."""
    import uvicorn

    replays: ReplayCache = app.state.replays

    class _Server(uvicorn.Server):
        def handle_exit(self, sig, frame) -> None:
            replays.stop()  # waiting and running replays give up at their next snapshot
            super().handle_exit(sig, frame)

    # h11 bounds a request's header block (64 KiB) and uvicorn the open connections; no body is ever read
    config = uvicorn.Config(app, log_level="warning", lifespan="off", timeout_graceful_shutdown=SHUTDOWN_GRACE_S,
                            limit_concurrency=256, h11_max_incomplete_event_size=64 * 1024)
    return _Server(config)


class RunningServer:
    """A ledger browser serving from a background thread (:func:`serve_in_thread`); :meth:`stop` ends it."""

    def __init__(self, app: Starlette, sock: socket.socket):
        self.app, self._sock = app, sock
        host, port = sock.getsockname()[:2]
        self.url = f"http://{host}:{port}"
        self._server = _uvicorn_server(app)
        self._thread = threading.Thread(target=self._server.run, kwargs={"sockets": [sock]}, daemon=True,
                                        name="swarmforage-serve")
        self._thread.start()
        while not self._server.started and self._thread.is_alive():
            self._thread.join(0.01)
        if not self._server.started:
            raise RuntimeError("the ledger browser did not start")

    def stop(self) -> None:
        self.app.state.replays.stop()
        self._server.should_exit = True
        self._thread.join(10.0)
        self._sock.close()

    def __enter__(self) -> "RunningServer":
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


def serve_in_thread(store: str | Path, port: int = 0, record_every: float = 0.5, **limits: Any) -> RunningServer:
    """Serve ledger ``store`` on 127.0.0.1:``port`` (0: a free port) from a background thread.

    For notebooks and tests: ``with serve_in_thread("results.sqlite") as s: print(s.url)``.
    ``limits``: the ``max_*`` keywords of :func:`create_app`.
    """
    app = create_app(store, record_every, **limits)
    return RunningServer(app, bind_socket("127.0.0.1", port))


def serve(store: str | Path, host: str = "127.0.0.1", port: int = 8000, record_every: float = 0.5,
          announce=print) -> None:
    """Serve ledger ``store`` on ``host:port`` until interrupted (Ctrl-C or SIGTERM, also mid-replay)."""
    if host not in LOCAL_HOSTS:
        raise ConfigError("--host", host, "must be " + " or ".join(LOCAL_HOSTS) + " (the browser is local only)")
    app = create_app(store, record_every)
    sock = bind_socket(host, port)
    actual = sock.getsockname()[1]
    announce(f"serving ledger {store} (read-only) at http://{host}:{actual}/  (Ctrl-C to stop)")
    server = _uvicorn_server(app)
    try:
        server.run(sockets=[sock])
    finally:
        app.state.replays.stop()
        sock.close()
