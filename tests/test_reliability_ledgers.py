"""Damaged and crafted ledgers (docs/reliability.md §10): integrity is checked when a ledger is opened
for reading as for writing, damage is one line naming what is wrong and what still reads, and
`ledger check` / `ledger recover` find and save every intact run."""

from __future__ import annotations

import os
import random
import shutil
import sqlite3
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from swarmforage.config import ConfigError
from swarmforage.store import check_ledger, open_store, recover_ledger

from .reliability_cli import alter_ledger, assert_failed_cleanly, assert_unchanged, run_cli, snapshot

SWEEP = """
[experiment]
name = "small"
reps = 12
[base]
run = { max_time = 30.0 }
swarm = { n_robots = 4 }
[axes]
algorithm = ["rw", "n0q1"]
"""


@pytest.fixture(scope="module")
def intact(tmp_path_factory) -> Path:
    """A real 24-run ledger written by `swarmforage experiment` (checkpointed: one file)."""
    from swarmforage.cli import main

    d = tmp_path_factory.mktemp("intact")
    (d / "small.toml").write_text(SWEEP)
    path = d / "runs.sqlite"
    assert main(["experiment", str(d / "small.toml"), "--store", str(path), "--workers", "1"]) == 0
    alter_ledger(path, "")
    return path


def _copy(intact: Path, folder: Path, name: str = "runs.sqlite") -> Path:
    (folder / "small.toml").write_text(SWEEP)
    shutil.copy(intact, folder / name)
    return folder / name


def _damage_runs_page(path: Path) -> None:
    """Overwrite the last 3,000 bytes of the runs table's root page (where SQLite keeps its cells) with noise
    (fixed: ``random.Random(3)``, so every run of the test damages the same bytes the same way)."""
    con = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    page_size = con.execute("PRAGMA page_size").fetchone()[0]
    root = con.execute("SELECT rootpage FROM sqlite_master WHERE name = 'runs'").fetchone()[0]
    con.close()
    with path.open("r+b") as fh:
        fh.seek(root * page_size - 3000)
        fh.write(random.Random(3).randbytes(3000))


# --------------------------------------------------------------------------- damage is refused in one line
@pytest.mark.parametrize("damage, says", [
    ("pages", "is damaged: SQLite's integrity check"),
    ("cut", "it is cut short"),
    ("UPDATE points SET labels_json = '[1, 2]';", "labels_json of grid point 1 is not a JSON object"),
    ("UPDATE configs SET config_json = 'not json';", "is not a JSON object"),
    ("UPDATE runs SET rep = 'x' WHERE rowid = 3;", "1 run(s) where rep is not an integer (first: runs row 3)"),
    ("UPDATE runs SET point = 99 WHERE rowid = 2;", "its grid point is not in the points table"),
    ("DROP TABLE layouts;", "table layouts is missing"),
])
@pytest.mark.parametrize("command", ["table", "export", "experiment"])
def test_a_damaged_ledger_is_refused_in_one_line(intact, tmp_path, damage, says, command):
    path = _copy(intact, tmp_path)
    if damage == "pages":
        _damage_runs_page(path)
    elif damage == "cut":
        os.truncate(path, path.stat().st_size // 2 + 100)
    else:
        alter_ledger(path, damage)
    before = snapshot(tmp_path)
    args = {"table": ["table", "small.toml", "--store", "runs.sqlite"],
            "export": ["export", "--store", "runs.sqlite", "--format", "csv", "--out", "out.csv"],
            "experiment": ["experiment", "small.toml", "--store", "runs.sqlite", "--workers", "1"]}[command]
    err = assert_failed_cleanly(run_cli(args, tmp_path), 2, must_say=says, max_lines=1)
    assert "runs.sqlite" in err and ("still read" in err or "no run in it reads" in err)  # what is left
    assert_unchanged(before, tmp_path)  # read or write, a damaged ledger is not touched
    assert not (tmp_path / "out.csv").exists()


def test_a_result_that_does_not_decode_is_one_line_naming_the_run(intact, tmp_path):
    path = alter_ledger(_copy(intact, tmp_path), "UPDATE runs SET result = randomblob(300), layout = NULL "
                                                 "WHERE rowid = 5;")
    before = snapshot(tmp_path)
    proc = run_cli(["export", "--store", "runs.sqlite", "--format", "csv", "--out", "out.csv"], tmp_path)
    err = assert_failed_cleanly(proc, 2, must_say="does not decode", max_lines=1)
    assert "the stored result of run " in err and "ledger check" in err
    assert_unchanged(before, tmp_path)
    with open_store(path, readonly=True) as st:  # what does not need the result still reads
        assert st.count() == 24 and len(st.runs("small")) == 24


def test_the_check_on_opening_runs_once_per_state_of_the_file(intact, tmp_path, monkeypatch):
    from swarmforage import store

    path = _copy(intact, tmp_path)
    calls = []
    original = store._problems
    monkeypatch.setattr(store, "_problems", lambda *a, **k: calls.append(1) or original(*a, **k))
    for _ in range(3):
        open_store(path, readonly=True).close()
    assert len(calls) == 1
    alter_ledger(path, "UPDATE meta SET value = value WHERE key = 'app';")  # a write: the file changed
    open_store(path, readonly=True).close()
    assert len(calls) == 2


# --------------------------------------------------------------------------- ledger check / recover
def test_ledger_check_says_intact(intact, tmp_path):
    path = _copy(intact, tmp_path)
    before = snapshot(tmp_path)
    proc = run_cli(["ledger", "check", "runs.sqlite"], tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "intact (schema 2): 24 runs of 1 experiment(s)" in proc.stdout
    assert_unchanged(before, tmp_path)
    assert check_ledger(path).ok


def test_ledger_check_lists_the_problems_and_recover_copies_every_intact_run(intact, tmp_path):
    path = alter_ledger(_copy(intact, tmp_path), "UPDATE runs SET result = randomblob(300), layout = NULL "
                                                 "WHERE rowid IN (2, 7);")
    before = snapshot(tmp_path)
    proc = run_cli(["ledger", "check", "runs.sqlite"], tmp_path)
    err = assert_failed_cleanly(proc, 2, must_say="22 of 24 runs read intact", max_lines=1)
    assert "ledger recover" in err
    assert proc.stdout.count("runs.sqlite: runs row") == 2  # one line per damaged run
    proc = run_cli(["ledger", "recover", "runs.sqlite", "saved.sqlite"], tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "recovered 22 of 24 runs" in proc.stderr and "Traceback" not in proc.stderr
    assert_unchanged(before, tmp_path)
    with open_store(intact, readonly=True) as good, open_store(tmp_path / "saved.sqlite", readonly=True) as saved:
        original = {r["run_key"]: r for r in good.rows()}
        copied = list(saved.rows())
    assert len(copied) == 22
    for row in copied:  # every recovered run is the original, byte for byte in every column
        assert row == original[row["run_key"]]
    assert check_ledger(tmp_path / "saved.sqlite").ok


def test_recover_steps_over_a_damaged_page(intact, tmp_path):
    path = _copy(intact, tmp_path)
    _damage_runs_page(path)
    report = check_ledger(path)
    assert not report.ok and report.problems[0].startswith("SQLite's integrity check")
    copied, _ = recover_ledger(path, tmp_path / "saved.sqlite")
    assert copied == report.readable < 24
    assert check_ledger(tmp_path / "saved.sqlite").ok


@pytest.mark.parametrize("args, says", [
    (["ledger", "recover", "runs.sqlite", "runs.sqlite"], "already exists"),
    (["ledger", "check", "missing.sqlite"], "does not exist"),
    (["ledger", "check", "small.toml"], "not a swarmforage store"),
])
def test_ledger_commands_refuse_bad_arguments_in_one_line(intact, tmp_path, args, says):
    _copy(intact, tmp_path)
    before = snapshot(tmp_path)
    assert_failed_cleanly(run_cli(args, tmp_path), 2, must_say=says, max_lines=1)
    assert_unchanged(before, tmp_path)


# --------------------------------------------------------------------------- exit codes of export
def test_export_of_an_experiment_not_in_the_ledger_is_one_line_and_writes_nothing(intact, tmp_path):
    _copy(intact, tmp_path)
    before = snapshot(tmp_path)
    proc = run_cli(["export", "--store", "runs.sqlite", "--experiment", "nope", "--format", "csv", "--out", "o.csv"],
                   tmp_path)
    assert_failed_cleanly(proc, 2, must_say="--experiment = 'nope': is not in runs.sqlite (its experiments: small)",
                          max_lines=1)
    proc = run_cli(["export", "--store", "runs.sqlite", "--what", "collected", "--format", "csv", "--out", "o.csv"],
                   tmp_path)
    assert_failed_cleanly(proc, 2, must_say="holds no per-step data", max_lines=1)
    assert_unchanged(before, tmp_path)
    assert not (tmp_path / "o.csv").exists()


# --------------------------------------------------------------------------- fuzz
def test_fuzz_damaged_ledgers(intact, tmp_path_factory):
    """60 drawn damages (hypothesis ``max_examples=60``): bytes overwritten anywhere in the file, or the
    file cut short. Opening and reading either works or raises one-line ``ConfigError``; never another
    exception, never a hang; `check_ledger` never raises on a file that is still SQLite."""
    size = intact.stat().st_size
    folder = tmp_path_factory.mktemp("fuzz")

    @settings(max_examples=60, deadline=None, derandomize=True, suppress_health_check=list(HealthCheck))
    @given(st.lists(st.tuples(st.integers(0, size - 1), st.binary(min_size=1, max_size=600)), min_size=1, max_size=4),
           st.one_of(st.none(), st.integers(0, size)))
    def check(writes, cut):
        path = folder / "f.sqlite"
        shutil.copy(intact, path)
        with path.open("r+b") as fh:
            for offset, data in writes:
                fh.seek(offset)
                fh.write(data)
        if cut is not None:
            os.truncate(path, cut)
        try:
            with open_store(path, readonly=True) as st_:
                for e in st_.experiments():
                    st_.runs(e)
                list(st_.rows())
        except ConfigError as exc:
            assert "\n" not in str(exc), str(exc)
        try:
            check_ledger(path)
        except ConfigError as exc:
            assert "\n" not in str(exc)

    check()
