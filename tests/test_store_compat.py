"""The version-2 ledger against version 1, read-only folders, unwritable ledgers and two writers.

A version-1 ledger is written by ``ledger_v1.py`` (main's store module frozen before schema 2)
from a real sweep, then read as it is and converted; tables must agree row for row.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from . import ledger_v1
from swarmforage.config import ConfigError
from swarmforage.executors import make_executor
from swarmforage.experiments.base import GridOptions
from swarmforage.experiments.registry import get
from swarmforage.experiments.sweep import run_sweep
from swarmforage.experiments.tables import select_runs
from swarmforage.store import SCHEMA_VERSION, convert_ledger, open_store

ROOT = Path(__file__).resolve().parents[1]
FORAGING = GridOptions(reps=2, worlds=("One50m", "Uniform50m"), algorithms=("rw", "n0q1"), max_time=300.0)
SCALABILITY = GridOptions(reps=2, worlds=("One50m",), algorithms=("n0q1",), quick=True, max_time=150.0)


@pytest.fixture(scope="module")
def v1_ledger(tmp_path_factory):
    """A version-1 ledger of real runs: foraging (4 points x 2) and scalability (5 sizes x 2, full results used)."""
    path = tmp_path_factory.mktemp("v1") / "v1.sqlite"
    st = ledger_v1.open_store(path)
    try:
        for name, options in (("foraging", FORAGING), ("scalability", SCALABILITY)):
            report = run_sweep(get(name), st, make_executor("local", 1), options)
            assert report.complete
    finally:
        st.close()
    return path


def _tables(path):
    with open_store(path, readonly=True) as st:
        return {name: get(name).table(select_runs(get(name), st, options)).to_dict()
                for name, options in (("foraging", FORAGING), ("scalability", SCALABILITY))}


def test_a_v1_ledger_opens_read_only_and_converts_losing_nothing(v1_ledger, tmp_path):
    with open_store(v1_ledger, readonly=True) as st:
        assert st.version == 1
        rows = list(st.rows())
        assert st.experiments() == ["foraging", "scalability"] and len(rows) == 8 + 10
    with pytest.raises(ConfigError, match="ledger convert"):
        open_store(v1_ledger)
    new = tmp_path / "v2.sqlite"
    assert convert_ledger(v1_ledger, new) == 18
    with open_store(new, readonly=True) as st:
        assert st.version == SCHEMA_VERSION
        assert list(st.rows()) == rows  # every column, result JSON and finished_at included
        assert st.meta()["converted_from"] == "v1.sqlite (schema 1)"
    assert _tables(new) == _tables(v1_ledger)


def test_convert_refuses_an_existing_target(v1_ledger, tmp_path):
    target = tmp_path / "there.sqlite"
    target.write_bytes(b"keep me")
    with pytest.raises(ConfigError, match="already exists"):
        convert_ledger(v1_ledger, target)
    assert target.read_bytes() == b"keep me"


def test_cli_ledger_convert(v1_ledger, tmp_path):
    new = tmp_path / "cli.sqlite"
    proc = subprocess.run([sys.executable, "-m", "swarmforage.cli", "ledger", "convert", str(v1_ledger), str(new)],
                          capture_output=True, text=True, env={**os.environ, "PYTHONPATH": str(ROOT / "src")})
    assert proc.returncode == 0, proc.stderr
    assert "18 runs" in proc.stderr
    with open_store(new, readonly=True) as a, open_store(v1_ledger, readonly=True) as b:
        assert list(a.rows()) == list(b.rows())


# --------------------------------------------------------------------------- read-only files and folders
def _unprivileged() -> list[str]:
    """A command prefix under which permission bits hold: root keeps its uid but loses every capability."""
    if os.geteuid() != 0:
        return []
    if shutil.which("setpriv") is None:
        pytest.skip("running as root without setpriv: read-only permissions cannot be tested")
    return ["setpriv", "--bounding-set=-all", "--inh-caps=-all"]


def _cli(args, cwd):
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src"), "MPLCONFIGDIR": str(cwd)}
    return subprocess.run([*_unprivileged(), sys.executable, "-m", "swarmforage.cli", *args], capture_output=True,
                          text=True, cwd=cwd, env=env, timeout=120)


def _ledger_in(folder: Path, v1_ledger: Path) -> Path:
    """A version-2 ledger of real foraging runs in ``folder``, closed (no -wal file left)."""
    folder.mkdir()
    path = folder / "runs.sqlite"
    convert_ledger(v1_ledger, path)
    return path


@pytest.fixture
def shared_dir(tmp_path):
    yield tmp_path
    for p in tmp_path.rglob("*"):  # let pytest clean up
        p.chmod(0o777 if p.is_dir() else 0o666)


def test_a_ledger_in_a_read_only_folder_is_still_read(shared_dir, v1_ledger):
    path = _ledger_in(shared_dir / "ro", v1_ledger)
    (shared_dir / "ro").chmod(0o555)
    path.chmod(0o444)
    out = shared_dir / "out"
    out.mkdir()
    proc = _cli(["export", "--store", str(path), "--format", "csv", "--out", str(out / "runs.csv")], shared_dir)
    assert proc.returncode == 0, proc.stderr
    assert len((out / "runs.csv").read_text().splitlines()) == 1 + 18
    proc = _cli(["table", "foraging", "--store", str(path)], shared_dir)
    assert proc.returncode == 0 and "Uniform50m" in proc.stdout, proc.stderr
    proc = _cli(["plot", "foraging", "--store", str(path), "--out", str(out / "fig6.png")], shared_dir)
    assert proc.returncode == 0 and (out / "fig6.png").stat().st_size > 0, proc.stderr

    script = textwrap.dedent(f"""
        from swarmforage.store import open_store
        with open_store({str(path)!r}, readonly=True) as st:
            print(st.count(), st.experiments()[0])
    """)
    proc = subprocess.run([*_unprivileged(), sys.executable, "-c", script], capture_output=True, text=True,
                          env={**os.environ, "PYTHONPATH": str(ROOT / "src")}, cwd=shared_dir)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["18", "foraging"]
    assert sorted(p.name for p in (shared_dir / "ro").iterdir()) == ["runs.sqlite"]  # no -wal/-shm left behind


@pytest.mark.parametrize("what", ["folder", "file"])
def test_an_unwritable_ledger_is_refused_before_any_run(shared_dir, v1_ledger, what):
    path = _ledger_in(shared_dir / "ro", v1_ledger)
    before = path.read_bytes()
    if what == "folder":
        (shared_dir / "ro").chmod(0o555)
    else:
        path.chmod(0o444)
    proc = _cli(["experiment", "foraging", "--worlds", "One50m", "--algorithms", "rw", "--reps", "1",
                 "--max-time", "50", "--store", str(path)], shared_dir)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "cannot be written" in lines[0] and "read-only" in lines[0], proc.stderr
    assert "runs" not in proc.stderr.split("error:")[0]  # no progress line: nothing was computed
    assert path.read_bytes() == before


# --------------------------------------------------------------------------- two writers
_HOLDER = textwrap.dedent("""
    import sys, time
    from swarmforage.store import open_store
    st = open_store(sys.argv[1])
    print("open", flush=True)
    time.sleep(float(sys.argv[2]))
    st.close()
""")


def test_a_second_writer_is_refused_while_the_first_writes(tmp_path):
    path = tmp_path / "s.sqlite"
    holder = subprocess.Popen([sys.executable, "-c", _HOLDER, str(path), "60"], stdout=subprocess.PIPE, text=True,
                              env={**os.environ, "PYTHONPATH": str(ROOT / "src")})
    try:
        assert holder.stdout.readline().strip() == "open"
        args = [sys.executable, "-m", "swarmforage.cli", "experiment", "vision-1d", "--quick", "--reps", "1",
                "--max-time", "1", "--store", str(path)]
        env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
        t0 = time.monotonic()
        proc = subprocess.run(args, capture_output=True, text=True, env=env, timeout=60)
        assert time.monotonic() - t0 < 30  # refused at once, not after computing
        assert proc.returncode == 2
        assert proc.stderr.count("\n") == 1 and "another swarmforage process" in proc.stderr
        assert "/" not in proc.stderr.split("error:")[0]  # no "done/total" progress line
        with open_store(path, readonly=True) as st:  # reading while it is held is fine
            assert st.count() == 0
    finally:
        holder.kill()
        holder.wait()
    proc = subprocess.run(args, capture_output=True, text=True, env=env, timeout=300)  # the lock died with it
    assert proc.returncode == 0, proc.stderr
    with open_store(path, readonly=True) as st:
        assert st.count("vision-1d") == 14 * 14 * 3


def test_one_process_cannot_open_two_writers(tmp_path):
    path = tmp_path / "s.sqlite"
    with open_store(path):
        with pytest.raises(ConfigError, match="another swarmforage process"):
            open_store(path)
    open_store(path).close()  # released on close


def test_one_run_by_key_equals_its_row_of_the_experiment_in_both_schemas(v1_ledger, tmp_path):
    """``Store.run(key)`` (what the ledger browser replays) reads one run: the same record as
    ``runs(experiment, with_results=True)`` gives for it, in a v1 ledger and its v2 conversion;
    ``None`` for a key not stored."""
    new = tmp_path / "v2.sqlite"
    convert_ledger(v1_ledger, new)
    for path in (v1_ledger, new):
        with open_store(path, readonly=True) as st:
            for experiment in st.experiments():
                for whole in st.runs(experiment, with_results=True):
                    assert st.run(whole.run_key) == whole
            assert st.run("0" * 64) is None
