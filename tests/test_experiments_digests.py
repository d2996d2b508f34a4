"""Run digests (swarmforage.experiments.digests): a study's progress carried to a fresh machine.

Real runs of a real sweep are digested and restored into an empty ledger; the restored
ledger must give the same stored runs (labels, rep, seed, key, times), the same table
text, the same finishing times and versions, and a resumed sweep must find nothing left
to run. Each check a restore makes (another configuration, a disagreeing time, a repeated
row, a damaged file) is fed a digest that should trip it, and must stop before writing.
"""

from __future__ import annotations

import gzip
import subprocess
import sys
from pathlib import Path

import pytest

from swarmforage.config import ConfigError
from swarmforage.executors import make_executor
from swarmforage.experiments.base import GridOptions
from swarmforage.experiments.digests import COLUMNS, read_digest, restore_digests, write_digest
from swarmforage.experiments.registry import get
from swarmforage.experiments.sweep import run_sweep
from swarmforage.experiments.tables import select_runs
from swarmforage.store import check_ledger, open_store

#: 4 grid points x 2 repetitions of real foraging runs, short enough that some are censored.
OPTIONS = GridOptions(reps=2, worlds=("One50m", "Uniform50m"), algorithms=("rw", "n0q1"), max_time=300.0)
SCALABILITY = GridOptions(reps=1, worlds=("One50m",), algorithms=("n0q1",), quick=True, max_time=100.0)


@pytest.fixture(scope="module")
def ledger(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("digest") / "study.sqlite"
    with open_store(path) as store:
        for name, options in (("foraging", OPTIONS), ("scalability", SCALABILITY)):
            report = run_sweep(get(name), store, make_executor("local", 1), options)
            assert not report.errors
    return path


def _facts(path: Path, options: GridOptions = OPTIONS) -> dict:
    with open_store(path, readonly=True) as store:
        return {r.run_key: (r.labels, r.rep, r.seed, r.config_key, r.t_90, r.t_end, r.censored)
                for r in select_runs(get("foraging"), store, options)}


def _table(path: Path) -> str:
    with open_store(path, readonly=True) as store:
        return get("foraging").table(select_runs(get("foraging"), store, OPTIONS)).to_text()


def _rewrite(src: Path, dst: Path, edit) -> Path:
    """A copy of digest ``src`` with its lines passed through ``edit(lines) -> lines``."""
    lines = gzip.open(src, "rt", encoding="utf-8", newline="").read().splitlines(keepends=True)
    with gzip.open(dst, "wt", encoding="utf-8", newline="") as f:
        f.write("".join(edit(lines)))
    return dst


@pytest.fixture(scope="module")
def digest(ledger, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("digests") / "foraging-1.csv.gz"
    with open_store(ledger, readonly=True) as store:
        assert write_digest(store, "foraging", out, OPTIONS) == 8
    return out


def test_a_restored_ledger_reads_as_the_original(ledger, digest, tmp_path):
    original = _facts(ledger)
    assert len(original) == 8 and any(f[6] for f in original.values()) and not all(f[6] for f in original.values())
    fresh = tmp_path / "fresh.sqlite"
    with open_store(fresh) as store:
        report = restore_digests([digest], store)
    assert (report.added, report.present) == (8, 0)
    assert _facts(fresh) == original
    assert _table(fresh) == _table(ledger)
    with open_store(fresh, readonly=True) as a, open_store(ledger, readonly=True) as b:
        assert a.provenance("foraging") == {k: v for k, v in b.provenance("foraging").items() if k in original}
        lean = a.run(next(iter(original))).result
    assert lean["digest"] == digest.name and set(lean) == {"censored", "config", "digest", "seed", "t_90", "t_end",
                                                           "version"}
    assert check_ledger(fresh).ok
    with open_store(fresh) as store:  # again: nothing new, every run agrees
        assert restore_digests([digest], store) == type(report)(0, 8)
        resumed = run_sweep(get("foraging"), store, make_executor("local", 1), OPTIONS)
    assert (resumed.added, resumed.reused) == (0, 8)  # a resumed study runs none of the restored runs


def test_the_file_is_what_the_docstring_says(digest):
    text = gzip.open(digest, "rt", encoding="utf-8").read().splitlines()
    assert text[0] == "# swarmforage run digest 1" and text[1] == "# experiment: foraging"
    assert text[4] == ",".join(COLUMNS) and len(text) == 5 + 8
    d = read_digest(digest)
    assert d.options == OPTIONS and [r.rep for r in d.rows] == [0, 1] * 4
    censored = [r for r in d.rows if r.censored]
    assert censored and all(r.t_90 is None and r.t_end == 300.0 for r in censored)


def test_after_leaves_out_the_runs_of_earlier_digests(ledger, digest, tmp_path):
    first = _rewrite(digest, tmp_path / "first.csv.gz", lambda lines: lines[:5 + 3])  # a sitting that made 3 runs
    second = tmp_path / "second.csv.gz"
    with open_store(ledger, readonly=True) as store:
        assert write_digest(store, "foraging", second, OPTIONS, after=[first]) == 5
        with pytest.raises(ConfigError, match="holds no runs .* that the --after digests lack"):
            write_digest(store, "foraging", tmp_path / "none.csv.gz", OPTIONS, after=[digest])
        with pytest.raises(ConfigError, match="--after = .*: is a digest of foraging .* not of foraging"):
            write_digest(store, "foraging", tmp_path / "x.csv.gz", GridOptions(reps=1), after=[first])
    assert not (tmp_path / "none.csv.gz").exists() and not (tmp_path / "x.csv.gz").exists()
    fresh = tmp_path / "fresh.sqlite"
    with open_store(fresh) as store:
        assert restore_digests([first, second], store).added == 8
    assert _facts(fresh) == _facts(ledger)


def test_experiments_whose_tables_read_whole_results_are_refused(ledger, tmp_path):
    with open_store(ledger, readonly=True) as store, pytest.raises(ConfigError, match="scalability.*whole results"):
        write_digest(store, "scalability", tmp_path / "s.csv.gz", SCALABILITY)


def _one_field(lines: list[str], line: int, column: str, value: str) -> list[str]:
    import csv
    import io

    cells = next(csv.reader([lines[line]]))
    cells[COLUMNS.index(column)] = value
    out = io.StringIO()
    csv.writer(out, lineterminator="\n").writerow(cells)
    return lines[:line] + [out.getvalue()] + lines[line + 1:]


@pytest.mark.parametrize("column, value, message", [
    ("config", "0123456789abcdef", "line 8 = .*: was run with configuration 0123456789abcdef.*must be made again"),
    ("labels", '{"algorithm":"rw","world":"Nowhere"}', "line 8 = .*: is not a run of the current foraging grid"),
    ("rep", "7", "line 8 = .* rep 7.*: is not a run of the current foraging grid"),
    ("rep", "x", "line 8 = .*: rep must be an integer"),
    ("t_90", "soon", r"line 8 \(t_90\) = .?soon.?: must be a number"),
])
def test_a_row_the_current_grid_would_not_make_stops_the_restore(digest, tmp_path, column, value, message):
    bad = _rewrite(digest, tmp_path / "bad.csv.gz", lambda lines: _one_field(lines, 7, column, value))
    fresh = tmp_path / "fresh.sqlite"
    with open_store(fresh) as store:
        with pytest.raises(ConfigError, match=message):
            restore_digests([bad], store)
        assert store.count() == 0  # checked whole before anything of it is written


def test_a_time_that_disagrees_with_the_ledger_stops_the_restore(ledger, digest, tmp_path):
    line = next(i for i, text in enumerate(gzip.open(digest, "rt").read().splitlines()) if i >= 5 and ",0," in text
                and text.split(",")[-3] == "0")  # a finished run
    bad = _rewrite(digest, tmp_path / "bad.csv.gz", lambda lines: _one_field(lines, line, "t_90", "1.0"))
    with open_store(ledger) as store:
        before = store.count()
        with pytest.raises(ConfigError, match="disagrees with the ledger's run"):
            restore_digests([bad], store)
        assert store.count() == before
    repeated = _rewrite(digest, tmp_path / "rep.csv.gz", lambda lines: lines + [lines[5]])
    with open_store(tmp_path / "fresh.sqlite") as store, pytest.raises(ConfigError, match="repeats line 6"):
        restore_digests([repeated], store)


@pytest.mark.parametrize("content, message", [
    (b"not gzip at all", "is not a readable gzip'd run digest"),
    (gzip.compress(b"labels,config\n"), "does not start with '# swarmforage run digest 1'"),
    (gzip.compress(b"# swarmforage run digest 1\n# experiment: vision-1d\n# options: {}\n# written: x\n"),
     "'vision-1d': reads whole results"),
    (gzip.compress(b"# swarmforage run digest 1\n# experiment: gains\n# options: {\"reps\":1}\n# written: x\n"),
     "is not a digest's grid options"),
], ids=["not-gzip", "no-header", "whole-results", "bad-options"])
def test_a_damaged_file_is_named(tmp_path, content, message):
    path = tmp_path / "d.csv.gz"
    path.write_bytes(content)
    with pytest.raises(ConfigError, match=message):
        read_digest(path)


def test_the_commands_digest_and_restore(ledger, tmp_path):
    cli = [sys.executable, "-m", "swarmforage", "ledger"]
    out = tmp_path / "cli.csv.gz"
    grid = ["--reps", "2", "--worlds", "One50m,Uniform50m", "--algorithms", "rw,n0q1", "--max-time", "300"]
    done = subprocess.run(cli + ["digest", str(ledger), "--experiment", "foraging", "--out", str(out)] + grid,
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert "wrote the digest of 8 runs of foraging" in done.stderr and "bytes a run" in done.stderr
    done = subprocess.run(cli + ["restore", str(out), "--into", str(tmp_path / "r.sqlite")], capture_output=True,
                          text=True)
    assert done.returncode == 0 and "restored 8 runs" in done.stderr, done.stderr
    assert _facts(tmp_path / "r.sqlite") == _facts(ledger)
    bad = subprocess.run(cli + ["digest", str(ledger), "--experiment", "vision-1d", "--out", str(tmp_path / "v.gz")],
                         capture_output=True, text=True)
    assert bad.returncode == 2 and "vision-1d" in bad.stderr and "gains" in bad.stderr
    assert len(bad.stderr.strip().splitlines()) == 1 and not (tmp_path / "v.gz").exists()
