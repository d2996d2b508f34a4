"""The results ledger: schema, no duplicates, crash safety, refusal of foreign files, export."""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from .experiments_fakes import new_run
from swarmforage.config import ConfigError
from swarmforage.store import APPLICATION_ID, RUN_COLUMNS, SCHEMA_VERSION, export_runs, open_store


def test_new_store_has_schema_ids_and_wal(tmp_path):
    path = tmp_path / "s.sqlite"
    with open_store(path) as st:
        assert st.meta()["app"] == "swarmforage"
        assert st.meta()["schema_version"] == str(SCHEMA_VERSION)
    con = sqlite3.connect(path)
    assert con.execute("PRAGMA application_id").fetchone()[0] == APPLICATION_ID
    assert con.execute("PRAGMA user_version").fetchone()[0] == SCHEMA_VERSION
    assert con.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    tables = {name for (name,) in con.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
    assert tables == {"meta", "configs", "points", "layouts", "runs", "collected", "metrics", "plugins"}
    pk = [r[1] for r in con.execute("PRAGMA table_info(configs)") if r[5]]
    assert pk == ["config_key"]
    con.close()
    with open_store(path) as st:  # rows come back with version 1's columns
        st.add([new_run(1)])
        assert tuple(next(st.rows())) == RUN_COLUMNS


def test_insert_or_ignore_never_duplicates(tmp_path):
    with open_store(tmp_path / "s.sqlite") as st:
        assert st.add([new_run(1), new_run(2)]) == 2
        assert st.add([new_run(2), new_run(3)]) == 1  # run 2 is already there
        assert st.count() == 3
        assert st.keys("e") == {"key000001", "key000002", "key000003"}
        runs = st.runs("e")
        assert [r.t_90 for r in runs] == [1.0, 2.0, 3.0]


def test_reopen_keeps_rows(tmp_path):
    path = tmp_path / "s.sqlite"
    with open_store(path) as st:
        st.add([new_run(i) for i in range(5)])
    with open_store(path) as st:
        assert st.count("e") == 5
    with open_store(path, readonly=True) as st:
        assert st.count() == 5
        with pytest.raises(ConfigError):
            st.add([new_run(9)])


def _untouched(path: Path):
    before = (path.read_bytes(), path.stat().st_mtime_ns)
    return lambda: (path.read_bytes(), path.stat().st_mtime_ns) == before


@pytest.mark.parametrize("readonly", [False, True])
def test_text_file_rejected_untouched(tmp_path, readonly):
    path = tmp_path / "notes.sqlite"
    path.write_text("these are my notes, not a ledger\n")
    same = _untouched(path)
    with pytest.raises(ConfigError, match="not a swarmforage store"):
        open_store(path, readonly=readonly)
    assert same()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.sqlite"]


def test_other_sqlite_database_rejected_untouched(tmp_path):
    path = tmp_path / "other.db"
    con = sqlite3.connect(path)
    con.execute("CREATE TABLE runs (run_key TEXT)")  # even a table of the same name
    con.commit()
    con.close()
    same = _untouched(path)
    with pytest.raises(ConfigError, match="application_id"):
        open_store(path)
    assert same()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["other.db"]


def test_incompatible_schema_version_rejected_untouched(tmp_path):
    path = tmp_path / "s.sqlite"
    open_store(path).close()
    con = sqlite3.connect(path)
    con.execute(f"PRAGMA user_version = {SCHEMA_VERSION + 1}")
    con.commit()
    con.close()
    same = _untouched(path)
    with pytest.raises(ConfigError, match="schema version"):
        open_store(path)
    assert same()


def test_missing_store_for_reading_is_an_error(tmp_path):
    with pytest.raises(ConfigError, match="does not exist"):
        open_store(tmp_path / "nope.sqlite", readonly=True)
    assert not (tmp_path / "nope.sqlite").exists()
    with pytest.raises(ConfigError, match="folder"):
        open_store(tmp_path / "no" / "dir.sqlite")


_WRITER = textwrap.dedent("""
    import sys
    sys.path.insert(0, sys.argv[2])
    from experiments_fakes import new_run
    from swarmforage.store import open_store
    st = open_store(sys.argv[1])
    i = 0
    while True:  # batches of 50, some overlapping earlier ones, until killed
        st.add([new_run(k) for k in range(i, i + 50)])
        st.add([new_run(k) for k in range(max(0, i - 25), i + 25)])
        i += 50
""")


def test_kill_9_mid_write_leaves_a_valid_store_without_duplicates(tmp_path):
    path = tmp_path / "s.sqlite"
    open_store(path).close()
    proc = subprocess.Popen([sys.executable, "-c", _WRITER, str(path), str(Path(__file__).parent)])
    try:
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            time.sleep(0.2)
            with open_store(path, readonly=True) as st:
                if st.count() >= 500:
                    break
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait()
    con = sqlite3.connect(path)
    assert con.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    n, distinct = con.execute("SELECT COUNT(*), COUNT(DISTINCT run_key) FROM runs").fetchone()
    con.close()
    assert n == distinct >= 500
    assert n % 50 == 0  # whole batches only: a batch in progress is rolled back
    with open_store(path) as st:  # and it reopens for writing
        assert st.add([new_run(10**5)]) == 1


@pytest.mark.parametrize("fmt", ["parquet", "csv"])
def test_export_round_trip(tmp_path, fmt):
    import pyarrow.csv as pcsv
    import pyarrow.parquet as pq

    with open_store(tmp_path / "s.sqlite") as st:
        st.add([new_run(i) for i in range(4)] + [new_run(7, experiment="other")])
        out = tmp_path / f"runs.{fmt}"
        assert export_runs(st, out, fmt, experiment="e") == 4
    table = pq.read_table(out) if fmt == "parquet" else pcsv.read_csv(out)
    assert table.num_rows == 4
    assert set(RUN_COLUMNS) <= set(table.column_names)
    assert table.column("label_i").to_pylist() == [0, 1, 2, 3]
    assert table.column("t_90").to_pylist() == [0.0, 1.0, 2.0, 3.0]


def test_plugin_identities_are_recorded_with_the_runs_and_an_edited_one_is_refused(tmp_path):
    """The ledger keeps, per experiment, the code identity of each plug-in its runs were made
    with; adding runs made by other code is refused (naming both identities) while any run of
    that experiment is stored, and nothing is written by the refusal."""
    from swarmforage.store import convert_ledger

    path = tmp_path / "s.sqlite"
    made_by = {"noise form laplace": "1111111111111111"}
    with open_store(path) as st:
        st.check_plugins("e", made_by)  # an empty experiment takes any code
        assert st.add([new_run(0)], made_by) == 1
        assert st.plugin_identities("e") == made_by and st.plugin_identities("other") == {}
        st.check_plugins("e", made_by)  # the same code resumes
        st.check_plugins("e", {"detector memoryless": "2222222222222222"})  # a plug-in the runs did not use
        st.check_plugins("other", {"noise form laplace": "3333333333333333"})  # another experiment
        with pytest.raises(ConfigError) as err:
            st.check_plugins("e", {"noise form laplace": "3333333333333333"})
        message = str(err.value)
        assert "noise form laplace" in message and "3333333333333333" in message and "1111111111111111" in message
        assert "1 runs of experiment 'e'" in message and "new store" in message
        assert st.count("e") == 1 and st.plugin_identities("e") == made_by
        assert st.add([new_run(1, "other")], {"noise form laplace": "3333333333333333"}) == 1
    with open_store(path, readonly=True) as st:
        assert st.plugin_identities("other") == {"noise form laplace": "3333333333333333"}
    converted = tmp_path / "c.sqlite"
    assert convert_ledger(path, converted) == 2
    with open_store(converted, readonly=True) as st:  # conversion keeps them
        assert st.plugin_identities("e") == made_by


def test_a_ledger_from_before_plugin_identities_reads_as_having_none(tmp_path):
    path = tmp_path / "old.sqlite"
    with open_store(path) as st:
        st.add([new_run(0)])
    con = sqlite3.connect(path)
    con.execute("DROP TABLE plugins")  # as a version-2 ledger written before the table existed
    con.commit()
    con.close()
    with open_store(path, readonly=True) as st:
        assert st.plugin_identities("e") == {}
    with open_store(path) as st:  # a writable open adds the table; the old runs record nothing
        st.check_plugins("e", {"noise form laplace": "1111111111111111"})
        assert st.add([new_run(1)], {"noise form laplace": "1111111111111111"}) == 1
        assert st.plugin_identities("e") == {"noise form laplace": "1111111111111111"}
