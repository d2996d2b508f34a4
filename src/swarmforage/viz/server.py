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
The server binds 127.0.0.1 by default and answers only requests addressed to a local host
name (a guard against DNS rebinding).
"""

from __future__ import annotations

import html
import json
import math
import re
import socket
import statistics
import threading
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
           "LOCAL_HOSTS", "ROW_LIMIT"]

#: Host names the server answers to.
LOCAL_HOSTS = ("127.0.0.1", "localhost")
#: Most runs one listing shows (narrow the filter for the rest).
ROW_LIMIT = 500
_KEY = re.compile(r"[0-9a-f]{64}")
_SORTS = ("t_90", "-t_90")


class Refused(Exception):
    """A request the ledger does not back: HTTP ``status`` with a one-line reason."""

    def __init__(self, status: int, reason: str):
        super().__init__(reason)
        self.status, self.reason = status, reason


@dataclass(frozen=True)
class Replay:
    """A stored run re-simulated with recording on."""

    run_key: str
    stored_t_90: float | None  # s
    replay_t_90: float | None  # s
    recording: Any  # swarmforage.recording.Recording
    seconds: float  # wall-clock time of the replay

    @property
    def matches(self) -> bool:
        """The replay's t_90 is exactly the stored one (both ``None`` for a censored run)."""
        return self.stored_t_90 == self.replay_t_90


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
    """Replays by run key, the ``size`` most recent kept (a replay is recomputed at most once at a time)."""

    def __init__(self, record_every: float = 0.5, size: int = 8):
        self.record_every, self.size = float(record_every), int(size)
        self._done: OrderedDict[str, Replay] = OrderedDict()
        self._locks: dict[str, threading.Lock] = {}
        self._guard = threading.Lock()
        self.computed = 0  # replays simulated so far (cache misses)

    def get(self, run: StoredRun) -> Replay:
        """The replay of ``run`` (from the cache when there)."""
        import time

        from ..simulation import simulate

        with self._guard:
            if run.run_key in self._done:
                self._done.move_to_end(run.run_key)
                return self._done[run.run_key]
            lock = self._locks.setdefault(run.run_key, threading.Lock())
        with lock:
            with self._guard:
                if run.run_key in self._done:
                    return self._done[run.run_key]
            config = _stored_config(run)
            if config is None:
                raise Refused(404, f"run {run.run_key} is not a simulation run (its result holds no configuration)")
            t0 = time.perf_counter()
            result = simulate(config, int(run.seed), record_every=self.record_every)
            replay = Replay(run.run_key, run.t_90, result.t_90, result.recording, time.perf_counter() - t0)
            with self._guard:
                self.computed += 1
                self._done[run.run_key] = replay
                while len(self._done) > self.size:
                    self._done.popitem(last=False)
                self._locks.pop(run.run_key, None)
        return replay


# --------------------------------------------------------------------------- reading the ledger
class _Ledger:
    """Read-only access for one request: a fresh connection per call (SQLite connections are per thread)."""

    def __init__(self, path: Path):
        self.path = path

    def experiments(self) -> list[tuple[str, int]]:
        with open_store(self.path, readonly=True) as st:
            return [(e, st.count(e)) for e in st.experiments()]

    def runs(self, experiment: str, with_results: bool = False) -> list[StoredRun]:
        with open_store(self.path, readonly=True) as st:
            if experiment not in st.experiments():
                raise Refused(404, f"experiment {experiment!r} is not in this ledger")
            return st.runs(experiment, with_results=with_results)

    def plugins(self, experiment: str) -> dict[str, str]:
        with open_store(self.path, readonly=True) as st:
            return st.plugin_identities(experiment)

    def run(self, key: str) -> StoredRun:
        if not _KEY.fullmatch(key):
            raise Refused(400, "a run key is 64 lowercase hex digits")
        with open_store(self.path, readonly=True) as st:
            run = st.run(key)  # that run's result only, not its experiment's
        if run is None:
            raise Refused(404, f"run {key} is not in this ledger")
        return run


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
        chosen.sort(key=lambda r: (r.time if r.time is not None else nan_last), reverse=sort.startswith("-"))
    return experiment, chosen, filters, sort or None, choices


def _run_json(r: StoredRun) -> dict[str, Any]:
    return {"run_key": r.run_key, "experiment": r.experiment, "labels": r.labels, "rep": r.rep, "seed": r.seed,
            "t_90": r.t_90, "t_end": r.t_end, "censored": r.censored}


def _grid_points(runs: list[StoredRun]) -> list[dict[str, Any]]:
    """Runs grouped by their labels: count, censored count, median time (s; censored runs at their limit)."""
    groups: dict[str, list[StoredRun]] = {}
    for r in runs:
        groups.setdefault(json.dumps(r.labels, sort_keys=True), []).append(r)
    out = []
    for key, rs in sorted(groups.items()):
        times = [r.time for r in rs if r.time is not None]
        out.append({"labels": json.loads(key), "runs": len(rs), "censored": sum(r.censored for r in rs),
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


def _fmt_s(x: float | None) -> str:
    return "–" if x is None else f"{x:.3f}"


def _labels_text(labels: dict[str, Any]) -> str:
    return ", ".join(f"{k}={_label_text(v)}" for k, v in sorted(labels.items()))


def _index_page(ledger: _Ledger) -> str:
    rows = "".join(f'<tr><td><a href="/runs?{urlencode({"experiment": e})}">{html.escape(e)}</a></td>'
                   f'<td class="num">{n}</td></tr>' for e, n in ledger.experiments())
    body = (f"<p>ledger <code>{html.escape(str(ledger.path))}</code> (read-only)</p>\n"
            f"<table id=\"experiments\"><tr><th>experiment</th><th>runs</th></tr>{rows}</table>")
    return _page("experiments", body)


def _runs_page(experiment: str, runs: list[StoredRun], filters: dict[str, str], sort: str | None,
               choices: dict[str, list[str]]) -> str:
    esc = html.escape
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

    points = "".join(
        f'<tr><td><a href="{esc(link(**{k: _label_text(v) for k, v in p["labels"].items()}), quote=True)}">'
        f'{esc(_labels_text(p["labels"]))}</a></td><td class="num">{p["runs"]}</td>'
        f'<td class="num">{p["censored"]}</td><td class="num">{_fmt_s(p["median_time"])}</td></tr>'
        for p in _grid_points(runs))
    shown = runs[:ROW_LIMIT]
    rows = "".join(
        f'<tr class="run" data-key="{r.run_key}"><td>{esc(_labels_text(r.labels))}</td><td class="num">{r.rep}</td>'
        f'<td class="num">{r.seed}</td><td class="num t90">{_fmt_s(r.t_90)}</td><td class="num">{_fmt_s(r.t_end)}</td>'
        f'<td>{"yes" if r.censored else "no"}</td><td><a href="/run/{r.run_key}">replay</a></td></tr>'
        for r in shown)
    more = (f"<p>showing the first {ROW_LIMIT} of {len(runs)} runs: narrow the filter for the rest</p>"
            if len(runs) > ROW_LIMIT else "")
    flip = "-t_90" if sort == "t_90" else "t_90"
    body = ("".join(form) + f"\n<h2>grid points</h2>\n<table id=\"points\"><tr><th>labels</th><th>runs</th>"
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
    esc = html.escape
    changed = [n for n, c in codes.items() if c["stored"] not in (None, c["loaded"])]
    listed = "; ".join(f"{esc(n)}: code {esc(str(c['loaded']))} loaded now"
                       + ("" if c["stored"] is None else f", code {esc(c['stored'])} made the run") for n, c in codes.items())
    if changed:
        return (f'<p id="plugin-check" class="bad" data-match="0">plug-ins: {listed}. The replay runs the loaded code, '
                "which is not the code that made the run: the plug-in was edited since</p>")
    return f'<p id="plugin-check" class="ok" data-match="1">plug-ins: {listed}</p>'


def _run_page(run: StoredRun, replay: Replay, plugins: dict[str, dict[str, str | None]]) -> str:
    from .player import recording_html

    esc = html.escape
    rows = "".join(f"<tr><th>{esc(k)}</th><td>{esc(str(v))}</td></tr>" for k, v in _metrics(run).items())
    if replay.matches:
        verdict = (f'<p id="replay-check" class="ok" data-match="1">replay t_90 = {_fmt_s(replay.replay_t_90)} s '
                   f"equals the stored t_90 = {_fmt_s(replay.stored_t_90)} s (re-simulated from the stored "
                   f"configuration and seed in {replay.seconds:.2f} s)</p>")
    else:
        verdict = (f'<p id="replay-check" class="bad" data-match="0">replay t_90 = {_fmt_s(replay.replay_t_90)} s '
                   f"differs from the stored t_90 = {_fmt_s(replay.stored_t_90)} s: this code does not reproduce "
                   "the run (another code version, or an edited plug-in?)</p>")
    body = (f'<p>run key <code>{run.run_key}</code></p>\n<table id="metrics">{rows}</table>\n{verdict}\n'
            f"{_plugin_html(plugins)}\n{recording_html(replay.recording)}")
    return _page(f"run of {run.experiment}", body)


# --------------------------------------------------------------------------- the application
def create_app(store: str | Path, record_every: float = 0.5, cache_size: int = 8) -> Starlette:
    """The Starlette application serving ledger ``store`` (checked to be a readable ledger now).

    Attributes set on ``app.state``: ``ledger_path`` and ``replays`` (the :class:`ReplayCache`).
    """
    path = Path(store)
    open_store(path, readonly=True).close()  # a missing or foreign file fails here, with its one-line error
    ledger = _Ledger(path)
    replays = ReplayCache(record_every, cache_size)

    def guarded(handler):
        def endpoint(request: Request):
            try:
                return handler(request)
            except Refused as exc:
                if request.url.path.startswith("/api/"):
                    return JSONResponse({"error": exc.reason}, status_code=exc.status)
                return HTMLResponse(_page(f"refused ({exc.status})", f"<p>{html.escape(exc.reason)}</p>"),
                                    status_code=exc.status)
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
        return HTMLResponse(_run_page(run, replays.get(run), _plugin_codes(run, ledger.plugins(run.experiment))))

    def run_api(request: Request):
        no_query(request)
        run = ledger.run(request.path_params["key"])
        rep = replays.get(run)
        plugins = _plugin_codes(run, ledger.plugins(run.experiment))
        return JSONResponse({**_run_json(run), "replay_t_90": rep.replay_t_90, "matches": rep.matches, "plugins": plugins,
                             "replay_seconds": rep.seconds, "frames": rep.recording.n_frames,
                             "recorded_until": float(rep.recording.times[-1])})

    routes = [Route("/", guarded(index)), Route("/runs", guarded(runs_page)), Route("/api/runs", guarded(runs_api)),
              Route("/run/{key}", guarded(run_page)), Route("/api/run/{key}", guarded(run_api))]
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


class RunningServer:
    """A ledger browser serving from a background thread (:func:`serve_in_thread`); :meth:`stop` ends it."""

    def __init__(self, app: Starlette, sock: socket.socket):
        import uvicorn

        self.app, self._sock = app, sock
        host, port = sock.getsockname()[:2]
        self.url = f"http://{host}:{port}"
        self._server = uvicorn.Server(uvicorn.Config(app, log_level="warning", lifespan="off"))
        self._thread = threading.Thread(target=self._server.run, kwargs={"sockets": [sock]}, daemon=True,
                                        name="swarmforage-serve")
        self._thread.start()
        while not self._server.started and self._thread.is_alive():
            self._thread.join(0.01)
        if not self._server.started:
            raise RuntimeError("the ledger browser did not start")

    def stop(self) -> None:
        self._server.should_exit = True
        self._thread.join(10.0)
        self._sock.close()

    def __enter__(self) -> "RunningServer":
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


def serve_in_thread(store: str | Path, port: int = 0, record_every: float = 0.5) -> RunningServer:
    """Serve ledger ``store`` on 127.0.0.1:``port`` (0: a free port) from a background thread.

    For notebooks and tests: ``with serve_in_thread("results.sqlite") as s: print(s.url)``.
    """
    app = create_app(store, record_every)
    return RunningServer(app, bind_socket("127.0.0.1", port))


def serve(store: str | Path, host: str = "127.0.0.1", port: int = 8000, record_every: float = 0.5,
          announce=print) -> None:
    """Serve ledger ``store`` on ``host:port`` until interrupted (Ctrl-C)."""
    import uvicorn

    if host not in LOCAL_HOSTS:
        raise ConfigError("--host", host, "must be " + " or ".join(LOCAL_HOSTS) + " (the browser is local only)")
    app = create_app(store, record_every)
    sock = bind_socket(host, port)
    actual = sock.getsockname()[1]
    announce(f"serving ledger {store} (read-only) at http://{host}:{actual}/  (Ctrl-C to stop)")
    server = uvicorn.Server(uvicorn.Config(app, log_level="warning", lifespan="off"))
    try:
        server.run(sockets=[sock])
    finally:
        sock.close()
