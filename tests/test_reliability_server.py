"""The ledger browser under attack and under load (docs/reliability.md §9): stored strings are data,
only GET/HEAD, replays queued and bounded, replays compared on the whole result, a stop mid-replay,
damaged ledgers as one-line 4xx pages, and a bounded fuzz of the URL space."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import httpx
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from swarmforage.config import ConfigError
from swarmforage.viz import server as server_module
from swarmforage.viz.server import create_app, serve_in_thread

from .reliability_cli import (COMMAND, PAYLOADS, alter_ledger, assert_failed_cleanly, copy_ledger_rows, crafted_run,
                              run_cli, snapshot, assert_unchanged, write_ledger)
from .viz_fixtures import ledger  # noqa: F401  (fixture: a real 8-run sweep)

_HEX = re.compile(r"[0-9a-f]{64}")


def _assert_no_raw_payload(text: str) -> None:
    for p in PAYLOADS:
        assert p not in text, f"unescaped stored string {p!r} in the page"
    assert "onerror=\"document" not in text and "onload=\"document" not in text


@pytest.fixture(scope="module")
def hostile(ledger, tmp_path_factory):  # noqa: F811
    """The real sweep's runs under hostile names: experiment, labels and one text run key hold PAYLOADS."""
    path = tmp_path_factory.mktemp("hostile") / "hostile.sqlite"
    state = {"i": 0}

    def change(row):
        i = state["i"] = state["i"] + 1
        row["experiment"] = PAYLOADS[0]
        labels = json.loads(row["labels_json"])
        labels["world"] = PAYLOADS[i % len(PAYLOADS)]
        labels[PAYLOADS[1]] = PAYLOADS[2]
        row["labels_json"] = json.dumps(labels, sort_keys=True)
        if i == 1:
            row["run_key"] = PAYLOADS[3]  # a text key (schema 2 keeps a key that is not 64 hex digits as text)
        return row

    return copy_ledger_rows(ledger, path, change)


@pytest.fixture(scope="module")
def hostile_served(hostile):
    with serve_in_thread(hostile, port=0) as running:
        yield running


def _keys(url: str, experiment: str) -> list[str]:
    runs = httpx.get(url + "/api/runs", params={"experiment": experiment}, timeout=60).json()["runs"]
    return [r["run_key"] for r in runs]


# --------------------------------------------------------------------------- stored script injection
def test_every_stored_string_is_escaped_in_every_page(hostile_served):
    url = hostile_served.url
    pages = [httpx.get(url + "/", timeout=60), httpx.get(url + "/runs", params={"experiment": PAYLOADS[0]}, timeout=60),
             httpx.get(url + "/runs", params={"experiment": PAYLOADS[0], "sort": "-t_90"}, timeout=60)]
    keys = _keys(url, PAYLOADS[0])
    assert PAYLOADS[3] in keys  # the text key is listed ...
    hexkeys = [k for k in keys if _HEX.fullmatch(k)]
    pages.append(httpx.get(url + f"/run/{hexkeys[0]}", timeout=120))
    for page in pages:
        assert page.status_code == 200, page.text[:300]
        assert page.headers["content-type"].startswith("text/html")
        _assert_no_raw_payload(page.text)
    runs_page = pages[1].text
    assert "&lt;/script&gt;&lt;script&gt;" in runs_page and "&quot;&gt;&lt;img" in runs_page  # shown, as text
    assert "<script" not in runs_page  # the listing has no script at all
    assert f'<a href="/run/{PAYLOADS[3]}' not in runs_page and runs_page.count('>replay</a>') == len(hexkeys)
    run_page = pages[-1].text
    assert run_page.count("<script") == 1  # the player's own, nothing stored


def test_the_player_json_escapes_script_breaking_characters():
    from swarmforage.viz.player import _script_json

    text = _script_json({"caption": "</script><!-- & \u2028", "id": "a>b"})
    assert "<" not in text and ">" not in text and "&" not in text and "\u2028" not in text
    assert json.loads(text) == {"caption": "</script><!-- & \u2028", "id": "a>b"}  # the same value


def test_no_stored_string_runs_as_script_in_chromium(hostile_served):
    from .browser import require_browser

    require_browser()
    from .browser import CHROMEDRIVER, CHROMIUM, FLAGS, _first  # noqa: F401
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = _first(CHROMIUM)
    for flag in FLAGS:
        options.add_argument(flag)
    driver = webdriver.Chrome(service=Service(_first(CHROMEDRIVER)), options=options)
    try:
        url = hostile_served.url
        key = next(k for k in _keys(url, PAYLOADS[0]) if _HEX.fullmatch(k))
        for page in ("/", "/runs?" + httpx.QueryParams({"experiment": PAYLOADS[0]}).__str__(), f"/run/{key}"):
            driver.get(url + page)
            time.sleep(0.5)
            assert driver.title != "pwned", page
            assert driver.execute_script("return document.querySelectorAll('img, svg[onload]').length") == 0
    finally:
        driver.quit()


def test_a_ledger_with_text_in_an_integer_column_is_refused_at_start_and_while_served(ledger, tmp_path, capfd):  # noqa: F811
    path = copy_ledger_rows(ledger, tmp_path / "l.sqlite")
    with serve_in_thread(path, port=0) as running:
        assert httpx.get(running.url + "/", timeout=30).status_code == 200
        alter_ledger(path, "UPDATE runs SET rep = '" + PAYLOADS[1].replace("'", "''") + "' WHERE rowid = 1;")
        for route in ("/", "/runs?experiment=viewer-check", "/api/runs?experiment=viewer-check"):
            reply = httpx.get(running.url + route, timeout=30)
            assert reply.status_code == 422, reply.text
            _assert_no_raw_payload(reply.text)
            assert "rep is not an integer" in reply.text and "Traceback" not in reply.text
    with pytest.raises(ConfigError, match="rep is not an integer"):
        create_app(path)
    assert "Traceback" not in capfd.readouterr().err


# --------------------------------------------------------------------------- what the server answers
def test_only_get_and_head_are_answered(hostile_served):
    url = hostile_served.url
    assert httpx.head(url + "/", timeout=30).status_code == 200
    for method in ("POST", "PUT", "DELETE", "PATCH", "OPTIONS", "TRACE"):
        for route in ("/", "/runs", "/api/runs", "/run/" + "0" * 64):
            assert httpx.request(method, url + route, timeout=30).status_code == 405, (method, route)


@pytest.mark.parametrize("every", ["inf", "nan", "0", "-1", "1e400"])
def test_serve_refuses_a_record_interval_that_cannot_replay(ledger, tmp_path, every):  # noqa: F811
    before = snapshot(ledger.parent)
    proc = run_cli(["serve", "--store", ledger, "--port", "0", "--record-every", every], tmp_path, timeout=60)
    assert_failed_cleanly(proc, 2, must_say="--record-every", max_lines=1)
    assert_unchanged(before, ledger.parent)


# --------------------------------------------------------------------------- bounded work
def test_replays_are_queued_and_limited(ledger):  # noqa: F811
    with serve_in_thread(ledger, port=0, max_replays=1, max_waiting=1) as running:
        keys = _keys(running.url, "viewer-check")
        barrier = threading.Barrier(len(keys))
        replies: dict[str, httpx.Response] = {}

        def ask(key):
            barrier.wait()
            replies[key] = httpx.get(f"{running.url}/api/run/{key}", timeout=120)

        threads = [threading.Thread(target=ask, args=(k,)) for k in keys]
        for t in threads:
            t.start()
        for t in threads:
            t.join(180)
        codes = sorted(r.status_code for r in replies.values())
        assert set(codes) <= {200, 503} and 200 in codes and 503 in codes, codes
        replays = running.app.state.replays
        assert replays.peak_admitted == 2 and replays.peak_running == 1  # one running + one waiting, never more
        busy = next(r for r in replies.values() if r.status_code == 503)
        assert busy.headers["retry-after"] == str(server_module.RETRY_AFTER_S)
        assert "at most 1 run at once" in busy.json()["error"]
        assert httpx.get(running.url + "/", timeout=30).status_code == 200  # the index is not held up


@pytest.mark.parametrize("limit, says", [({"max_replay_cells": 100}, "--record-every"),
                                         ({"max_replay_robot_seconds": 10}, "robot-seconds")])
def test_a_replay_over_the_limits_is_refused_before_it_starts(ledger, limit, says):  # noqa: F811
    with serve_in_thread(ledger, port=0, **limit) as running:
        key = _keys(running.url, "viewer-check")[0]
        for route in (f"/run/{key}", f"/api/run/{key}"):
            reply = httpx.get(running.url + route, timeout=60)
            assert reply.status_code == 422 and says in reply.text and "over this server" in reply.text
        assert running.app.state.replays.computed == 0


def test_a_cached_run_page_is_not_rebuilt(ledger, monkeypatch):  # noqa: F811
    built = []
    original = server_module._run_page
    monkeypatch.setattr(server_module, "_run_page", lambda *a: built.append(1) or original(*a))
    with serve_in_thread(ledger, port=0) as running:
        key = _keys(running.url, "viewer-check")[0]
        pages = [httpx.get(f"{running.url}/run/{key}", timeout=120).text for _ in range(3)]
    assert len(built) == 1 and pages[0] == pages[1] == pages[2]


# --------------------------------------------------------------------------- replays that are believed
def _censored_key(path: Path) -> str:
    from swarmforage.store import open_store

    with open_store(path, readonly=True) as st:
        return next(r.run_key for r in st.runs("viewer-check") if r.censored)


def test_a_censored_replay_is_compared_on_the_whole_result(ledger, tmp_path):  # noqa: F811
    key = _censored_key(ledger)

    def change(row):
        if row["run_key"] == key:  # the stored run claims 43 picks at other times; t_90 stays None
            result = json.loads(row["result_json"])
            result["picked"] = 43
            result["pick_times"] = [1.0] * len(result["pick_times"])
            row["result_json"] = json.dumps(result, sort_keys=True, separators=(",", ":"))
        return row

    path = copy_ledger_rows(ledger, tmp_path / "edited.sqlite", change)
    with serve_in_thread(path, port=0) as running:
        api = httpx.get(f"{running.url}/api/run/{key}", timeout=120).json()
        page = httpx.get(f"{running.url}/run/{key}", timeout=120).text
        other = next(k for k in _keys(running.url, "viewer-check") if k != key)
        untouched = httpx.get(f"{running.url}/api/run/{other}", timeout=120).json()
    assert api["t_90"] is None and api["replay_t_90"] is None  # equal t_90s ...
    assert api["matches"] is False and {"picked", "pick_times"} <= set(api["differences"])  # ... yet not reproduced
    assert 'data-match="0"' in page and "differs in picked, pick_times" in page
    assert untouched["matches"] is True and untouched["differences"] == []


def test_a_replay_past_the_stored_end_is_stopped_there(ledger, tmp_path):  # noqa: F811
    key = _censored_key(ledger)

    def change(row):
        if row["run_key"] == key:
            row["t_end"] = 20.0  # the stored run claims to have ended at 20 s (it ran to its 400 s limit)
        return row

    path = copy_ledger_rows(ledger, tmp_path / "short.sqlite", change)
    with serve_in_thread(path, port=0) as running:
        api = httpx.get(f"{running.url}/api/run/{key}", timeout=120).json()
        page = httpx.get(f"{running.url}/run/{key}", timeout=120).text
    assert api["matches"] is False and "past the stored end t_end = 20 s" in api["stopped"]
    assert api["frames"] == 0 and "does not reproduce the run" in page


def test_the_runs_page_keeps_different_configurations_apart(tmp_path):
    path = write_ledger(tmp_path / "two.sqlite", [
        crafted_run({"run": {"max_time": 100.0}}, seed=1, t_end=100.0),
        crafted_run({"run": {"max_time": 200.0}}, seed=2, t_end=200.0),  # same labels, another configuration
    ])
    with serve_in_thread(path, port=0) as running:
        page = httpx.get(running.url + "/runs", params={"experiment": "crafted"}, timeout=30).text
    points = re.findall(r'<table id="points">(.*?)</table>', page, re.S)[0]
    assert points.count("<tr><td>") == 2 and points.count("(configuration ") == 2
    assert 'id="mixed-configurations"' in page


def test_replaying_an_alns_run_writes_no_plan_cache_file(tmp_path, monkeypatch):
    cache = tmp_path / "plan-cache"
    monkeypatch.setenv("SWARMFORAGE_CACHE", str(cache))
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    config = {"controller": {"kind": "alns", "plan_iterations": 20}, "swarm": {"n_robots": 4},
              "run": {"max_time": 20.0}}
    path = write_ledger(tmp_path / "alns.sqlite", [crafted_run(config, t_end=20.0)])
    before = snapshot(tmp_path)
    with serve_in_thread(path, port=0) as running:
        key = _keys(running.url, "crafted")[0]
        assert httpx.get(f"{running.url}/api/run/{key}", timeout=300).status_code == 200
    assert not cache.exists() and not (tmp_path / "home").exists()
    assert_unchanged(before, tmp_path)


@pytest.mark.parametrize("sig, code", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_a_signal_stops_the_server_mid_replay(tmp_path, sig, code):
    # 36 robots for up to 100,000 simulated s: a replay of a minute or more, recorded every 5 s
    path = write_ledger(tmp_path / "long.sqlite", [crafted_run({"run": {"max_time": 1e5}}, t_end=1e5)])
    proc = subprocess.Popen([*COMMAND, "serve", "--store", str(path), "--port", "0", "--record-every", "5"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"})
    try:
        url = re.search(r"at (http://127\.0\.0\.1:\d+)/", proc.stdout.readline()).group(1)
        key = _keys(url, "crafted")[0]
        threading.Thread(target=lambda: httpx.get(f"{url}/run/{key}", timeout=300), daemon=True).start()
        time.sleep(4.0)  # the replay is under way
        assert proc.poll() is None
        t0 = time.monotonic()
        proc.send_signal(sig)
        proc.wait(timeout=30)
        stopped_in = time.monotonic() - t0
    finally:
        if proc.poll() is None:
            proc.kill()
    err = proc.stderr.read()
    assert proc.returncode == code, err
    assert "Traceback" not in err and stopped_in < 15.0, (stopped_in, err)


# --------------------------------------------------------------------------- damaged ledgers while served
def test_a_ledger_damaged_while_served_gives_one_line_pages(ledger, tmp_path, capfd):  # noqa: F811
    path = copy_ledger_rows(ledger, tmp_path / "cut.sqlite")
    with serve_in_thread(path, port=0) as running:
        key = _keys(running.url, "viewer-check")[0]
        os.truncate(path, path.stat().st_size // 2 + 100)
        for route in ("/", "/runs?experiment=viewer-check", "/api/runs?experiment=viewer-check", f"/run/{key}"):
            reply = httpx.get(running.url + route, timeout=60)
            assert reply.status_code == 422, (route, reply.status_code, reply.text[:300])
            assert "damaged" in reply.text and "Traceback" not in reply.text
    assert "Traceback" not in capfd.readouterr().err


@pytest.mark.parametrize("sql, says", [
    ("UPDATE points SET labels_json = '[1, 2]';", "labels_json of grid point"),
    ("UPDATE configs SET config_json = 'not json';", "config_json of configuration"),
])
def test_bad_contents_are_refused_in_one_line_at_start(ledger, tmp_path, sql, says):  # noqa: F811
    path = alter_ledger(copy_ledger_rows(ledger, tmp_path / "bad.sqlite"), sql)
    with pytest.raises(ConfigError, match=says) as info:
        create_app(path)
    assert "\n" not in str(info.value)


def test_a_random_result_blob_is_a_4xx_page(ledger, tmp_path):  # noqa: F811
    path = alter_ledger(copy_ledger_rows(ledger, tmp_path / "blob.sqlite"),
                        "UPDATE runs SET result = randomblob(300), layout = NULL WHERE rowid = 1;")
    with serve_in_thread(path, port=0) as running:
        keys = _keys(running.url, "viewer-check")  # the listing reads no result: it still works
        replies = [httpx.get(f"{running.url}/run/{k}", timeout=120) for k in keys]
    bad = [r for r in replies if r.status_code != 200]
    assert len(bad) == 1 and bad[0].status_code == 422 and "does not decode" in bad[0].text


# --------------------------------------------------------------------------- fuzz of the URL space
_PREFIXES = ["/", "/runs", "/api/runs", "/run/", "/api/run/", "/static/", "/run/../", "/%2e%2e/", "/api/"]


@st.composite
def _urls(draw, keys: list[str], labels: list[str]):
    path = draw(st.sampled_from(_PREFIXES))
    if path.endswith("run/"):
        path += draw(st.one_of(st.sampled_from(keys), st.text(max_size=80),
                               st.text(alphabet="0123456789abcdef", min_size=60, max_size=70)))
    elif draw(st.booleans()):
        path += draw(st.text(max_size=40))
    names = st.one_of(st.sampled_from(["experiment", "sort", *labels]), st.text(max_size=20))
    values = st.one_of(st.sampled_from([PAYLOADS[0], "t_90", "-t_90", "", "viewer-check", *PAYLOADS]),
                       st.text(max_size=40))
    query = draw(st.lists(st.tuples(names, values), max_size=4))
    return path, query


def test_fuzz_the_url_space(hostile_served):
    """200 drawn URLs (hypothesis ``max_examples=200``, no shrinking budget beyond that): every answer is
    200/400/404/405/422, never 500, names no traceback, and shows no stored string unescaped."""
    url = hostile_served.url
    keys = _keys(url, PAYLOADS[0])
    labels = sorted({k for r in httpx.get(url + "/api/runs", params={"experiment": PAYLOADS[0]}, timeout=60)
                    .json()["runs"] for k in r["labels"]})
    client = httpx.Client(base_url=url, timeout=120)

    @settings(max_examples=200, deadline=None, derandomize=True, suppress_health_check=list(HealthCheck))
    @given(_urls(keys, labels))
    def check(drawn):
        path, query = drawn
        try:
            reply = client.get(httpx.URL(path, params=query) if query else path)
        except (httpx.InvalidURL, httpx.UnsupportedProtocol):
            return  # the client refuses to send it (not a URL): nothing reaches the server
        assert reply.status_code in (200, 400, 404, 405, 422), (path, query, reply.status_code, reply.text[:300])
        assert "Traceback" not in reply.text
        if reply.headers.get("content-type", "").startswith("text/html"):
            _assert_no_raw_payload(reply.text)

    try:
        check()
    finally:
        client.close()


def test_an_oversized_request_is_refused_not_served(hostile_served):
    """A 200 KB request line or header block (sent raw: httpx will not) is refused by the server's HTTP
    parser (h11: 64 KiB), never read into memory whole, and the server goes on."""
    import socket

    host, port = hostile_served.url.removeprefix("http://").split(":")
    for request in (b"GET /runs?experiment=" + b"x" * 200_000 + b" HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n",
                    b"GET / HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Big: " + b"y" * 200_000 + b"\r\n\r\n"):
        with socket.create_connection((host, int(port)), timeout=30) as sock:
            try:
                sock.sendall(request)
            except (BrokenPipeError, ConnectionResetError):
                pass  # the server may close the connection before it has read it all
            try:
                status = sock.recv(64).split(b" ")[1]
            except (ConnectionResetError, IndexError):
                status = b"closed"
        assert status in (b"400", b"413", b"414", b"431", b"closed"), status
    assert httpx.get(hostile_served.url + "/", timeout=30).status_code == 200


def test_a_schema_1_ledger_is_escaped_too_and_refused_with_text_in_rep(ledger, tmp_path):  # noqa: F811
    """Schema 1 keeps every run key as text: a stored key or label with markup is shown as text; text in
    its INTEGER ``rep`` column is refused by the integrity check (one line, at start)."""
    from swarmforage.store import open_store

    from . import ledger_v1

    with open_store(ledger, readonly=True) as src:
        rows = list(src.rows())
    path = tmp_path / "v1.sqlite"
    with ledger_v1.open_store(path) as v1:
        runs = []
        for i, row in enumerate(rows):
            row = dict(row)
            if i == 0:
                row["run_key"] = PAYLOADS[1]
            row["labels_json"] = json.dumps({**json.loads(row["labels_json"]), "world": PAYLOADS[0]})
            runs.append(ledger_v1.NewRun(**{k: row[k] for k in ledger_v1.NewRun.__dataclass_fields__}))
        v1.add(runs)
    with serve_in_thread(path, port=0) as running:
        page = httpx.get(running.url + "/runs", params={"experiment": "viewer-check"}, timeout=60)
        assert page.status_code == 200
        _assert_no_raw_payload(page.text)
        assert "<script" not in page.text
    alter_ledger(path, "UPDATE runs SET rep = 'one' WHERE rowid = 2;")
    with pytest.raises(ConfigError, match="rep is not an integer") as info:
        create_app(path)
    assert "\n" not in str(info.value)
