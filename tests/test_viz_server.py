"""The ledger browser over a real small ledger, on a free local port: listing, filtering, sorting,
replay (its t_90 equals the stored one), the replay cache, and refusal of anything not in the ledger."""

from __future__ import annotations

import re
import sys
import threading
from pathlib import Path

import httpx
import pytest

from swarmforage.config import ConfigError
from swarmforage.store import open_store
from swarmforage.viz.server import create_app

from .viz_fixtures import SWEEP_RUNS, ledger, served  # noqa: F401  (fixtures)

# --------------------------------------------------------------------------- what the server opens
_opened: list[tuple[str, str]] = []
_watching = threading.Event()


def _audit(event, args):
    # process-wide and permanent once added: it records only while asked, and only the server's threads
    # (the test's HTTP client runs in the main thread)
    if (_watching.is_set() and event in ("open", "sqlite3.connect", "os.listdir", "os.scandir")
            and threading.current_thread() is not threading.main_thread()):
        _opened.append((event, str(args[0]) if args else ""))


sys.addaudithook(_audit)


def _foreign(ledger_path: Path) -> list[tuple[str, str]]:
    """Opened paths other than the ledger (and its WAL/SHM files) and the installed Python code (lazy imports)."""
    own = str(ledger_path.resolve())
    libs = tuple({sys.prefix, sys.base_prefix, sys.exec_prefix})
    out = []
    for event, path in _opened:
        p = str(Path(path).resolve()) if path and not path.startswith("file:") else path
        if p.startswith(own) or path.startswith(f"file:{own}") or path.startswith(Path(own).as_uri()):
            continue
        if p.startswith(libs):
            continue  # a lazy import
        out.append((event, path))
    return out


@pytest.fixture()
def http(served):
    with httpx.Client(base_url=served.url, timeout=60.0) as client:
        yield client


def _rows(ledger_path):
    with open_store(ledger_path, readonly=True) as st:
        return {r.run_key: r for e in st.experiments() for r in st.runs(e)}


# --------------------------------------------------------------------------- listing
def test_index_lists_the_experiments_with_their_run_counts(http):
    page = http.get("/")
    assert page.status_code == 200
    assert re.search(r'experiment=viewer-check">viewer-check</a></td><td class="num">8<', page.text)


def test_runs_page_lists_grid_points_and_every_run(http, ledger):
    page = http.get("/runs", params={"experiment": "viewer-check"})
    assert page.status_code == 200
    keys = set(re.findall(r'<tr class="run" data-key="([0-9a-f]{64})"', page.text))
    assert keys == set(_rows(ledger))
    assert len(keys) == SWEEP_RUNS
    points = re.findall(r"<tr><td><a [^>]*>(algorithm=[^<]*)</a></td><td class=\"num\">(\d+)</td>", page.text)
    assert sorted(points) == sorted((f"algorithm={a}, world={w}", "2") for a in ("n100q40", "rw")
                                    for w in ("One50m", "Uniform50m"))


def test_filter_by_labels_keeps_exactly_the_matching_runs(http, ledger):
    rows = _rows(ledger)
    got = http.get("/api/runs", params={"experiment": "viewer-check", "world": "One50m", "algorithm": "rw"}).json()
    expected = {k for k, r in rows.items() if r.labels == {"world": "One50m", "algorithm": "rw"}}
    assert {r["run_key"] for r in got["runs"]} == expected and len(expected) == 2
    page = http.get("/runs", params={"experiment": "viewer-check", "world": "Uniform50m"})
    keys = set(re.findall(r'<tr class="run" data-key="([0-9a-f]{64})"', page.text))
    assert keys == {k for k, r in rows.items() if r.labels["world"] == "Uniform50m"}


def test_sort_by_t90_both_ways_with_censored_runs_at_their_limit(http, ledger):
    asc = http.get("/api/runs", params={"experiment": "viewer-check", "sort": "t_90"}).json()["runs"]
    times = [r["t_end"] if r["censored"] else r["t_90"] for r in asc]
    assert times == sorted(times)
    assert any(r["censored"] for r in asc) and any(not r["censored"] for r in asc)  # the sweep has both kinds
    desc = http.get("/api/runs", params={"experiment": "viewer-check", "sort": "-t_90"}).json()["runs"]
    assert [r["t_end"] if r["censored"] else r["t_90"] for r in desc] == sorted(times, reverse=True)


# --------------------------------------------------------------------------- replay
def test_replay_reproduces_the_stored_t90_and_says_so(http, ledger, served):
    rows = _rows(ledger)
    finished = sorted(k for k, r in rows.items() if not r.censored)
    key = finished[0]
    page = http.get(f"/run/{key}")
    assert page.status_code == 200
    stored = rows[key].t_90
    assert f"equals the stored t_90 = {stored:.3f} s" in page.text
    assert 'id="replay-check" class="ok" data-match="1"' in page.text
    assert "SwarmforagePlayer(" in page.text and 'class="sfp swarmforage-player"' in page.text
    api = http.get(f"/api/run/{key}").json()
    assert api["replay_t_90"] == stored and api["matches"] is True  # exact float equality, not a tolerance
    assert abs(api["recorded_until"] - rows[key].t_end) <= 0.5  # the recording covers the whole run, every 0.5 s


def test_replay_of_a_censored_run_matches_too(http, ledger):
    rows = _rows(ledger)
    key = sorted(k for k, r in rows.items() if r.censored)[0]
    api = http.get(f"/api/run/{key}").json()
    assert api["t_90"] is None and api["replay_t_90"] is None and api["matches"] is True


def test_replays_are_cached_per_run_key(http, ledger, served):
    key = sorted(_rows(ledger))[-1]
    cache = served.app.state.replays
    http.get(f"/api/run/{key}")
    before = cache.computed
    for _ in range(3):
        assert http.get(f"/run/{key}").status_code == 200
    assert cache.computed == before


# --------------------------------------------------------------------------- refusals
@pytest.mark.parametrize("url, status", [
    ("/run/..%2F..%2F..%2F..%2Fetc%2Fpasswd", 404),  # decodes to a path with slashes: no such page
    ("/run/%2Fetc%2Fpasswd", 404),
    ("/static/../../../etc/passwd", 404),
    ("/etc/passwd", 404),
    ("/run/passwd", 400),  # not a run key
    ("/run/" + "0" * 64, 404),  # a well-formed key that is not in the ledger
    ("/api/run/" + "f" * 64, 404),
    ("/runs?experiment=/etc/passwd", 404),  # not an experiment of the ledger
    ("/runs?experiment=viewer-check&store=/etc/passwd", 400),  # not a label: no file parameters
    ("/runs?experiment=viewer-check&world=/etc/passwd", 400),  # a label value the ledger lacks
    ("/runs?experiment=viewer-check&config=%7B%7D", 400),  # no configuration from the page
    ("/runs?experiment=viewer-check&sort=rowid", 400),
    ("/?path=/etc/passwd", 400),
    ("/run/" + "0" * 64 + "?config=%7B%7D", 400),
])
def test_requests_outside_the_ledger_are_refused_and_read_nothing_else(http, ledger, url, status):
    _opened.clear()
    _watching.set()
    try:
        reply = http.get(url)
    finally:
        _watching.clear()
    assert reply.status_code == status, reply.text
    assert "root:" not in reply.text
    assert _foreign(ledger) == []
    if url.startswith(("/run/..", "/run/%2F", "/static", "/etc")):
        assert _opened == []  # refused before the ledger is even opened


def test_requests_for_another_host_name_are_refused(http):
    assert http.get("/", headers={"host": "attacker.example"}).status_code == 400


def test_a_foreign_file_is_refused_at_start(tmp_path):
    notes = tmp_path / "notes.txt"
    notes.write_text("not a ledger")
    with pytest.raises(ConfigError, match="not a swarmforage store"):
        create_app(notes)
    with pytest.raises(ConfigError, match="does not exist"):
        create_app(tmp_path / "missing.sqlite")


def test_serve_refuses_a_non_local_host(ledger, capsys):
    from swarmforage.cli import main

    assert main(["serve", "--store", str(ledger), "--host", "0.0.0.0", "--port", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--host" in err[0]


def test_serve_command_serves_until_interrupted(ledger):
    import os
    import signal
    import subprocess

    proc = subprocess.Popen([sys.executable, "-m", "swarmforage.cli", "serve", "--store", str(ledger), "--port", "0"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"})
    try:
        line = proc.stdout.readline()
        url = re.search(r"at (http://127\.0\.0\.1:\d+)/", line).group(1)
        assert "(read-only)" in line
        assert httpx.get(url + "/", timeout=30).status_code == 200
    finally:
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=30)
    assert proc.returncode in (0, 130)


def test_the_run_page_says_when_the_loaded_plugin_is_not_the_code_that_made_the_run():
    from swarmforage.viz.server import _plugin_html

    assert _plugin_html({}) == ""  # a run of built-in models names no plug-in
    same = _plugin_html({"noise form laplace": {"stored": "aaaa", "loaded": "aaaa"}})
    assert 'class="ok"' in same and "code aaaa loaded now, code aaaa made the run" in same
    edited = _plugin_html({"noise form laplace": {"stored": "aaaa", "loaded": "bbbb"}})
    assert 'class="bad"' in edited and "code bbbb loaded now, code aaaa made the run" in edited
    assert "not the code that made the run" in edited
    unknown = _plugin_html({"noise form laplace": {"stored": None, "loaded": "bbbb"}})  # a ledger from before
    assert 'class="ok"' in unknown and "made the run" not in unknown
