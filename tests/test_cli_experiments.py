"""The experiment commands end to end: interrupted sweeps resume to the uninterrupted ledger; table,
plot, export, reproduce; one-line errors with exit code 2."""

from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

from swarmforage.cli import build_parser, main
from swarmforage.store import open_store

SWEEP = """
[experiment]
name = "resume-check"
reps = 24
normalise = { algorithm = "rw" }

[base]
run = { max_time = 300.0 }

[axes]
world = ["One50m", "Uniform50m"]
algorithm = ["rw", "n100q40"]
"""
TOTAL = 2 * 2 * 24  # enough runs (~2 s of sweep on 2 cores) that Ctrl-C and kill -9 land mid-way
ROOT = Path(__file__).resolve().parents[1]


def _ledger(path):
    """All runs (version-1 columns, rebuilt by the store) but ``finished_at``; the code version belongs to the checkout."""
    con = sqlite3.connect(path)
    assert con.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    con.close()
    columns = ("run_key", "experiment", "labels_json", "rep", "config_key", "config_json", "seed", "t_90", "t_end",
               "censored")
    out = []
    with open_store(path, readonly=True) as st:
        for row in st.rows():
            result = json.loads(row["result_json"])
            result.pop("version")
            out.append(tuple(row[c] for c in columns) + (result,))
    assert len({row[0] for row in out}) == len(out)  # no run twice
    return out


def _count(path):
    if not path.exists():
        return 0
    try:
        with open_store(path, readonly=True) as st:
            return st.count()
    except Exception:  # the coordinator may be creating it right now
        return 0


def _start(args, cwd):
    return subprocess.Popen([sys.executable, "-m", "swarmforage.cli", *args], cwd=cwd, stderr=subprocess.PIPE,
                            text=True, start_new_session=True, env={**os.environ, "PYTHONPATH": str(ROOT / "src")})


def _wait_rows(proc, path, at_least, timeout=120.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and proc.poll() is None:
        if _count(path) >= at_least:
            return
        time.sleep(0.05)
    raise AssertionError(f"sweep ended or stalled before {at_least} rows: rc={proc.poll()}")


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    """An uninterrupted sweep (in-process) and one interrupted by Ctrl-C and by kill -9, then rerun."""
    d = tmp_path_factory.mktemp("cli")
    (d / "sweep.toml").write_text(SWEEP)
    args = ["experiment", "sweep.toml", "--workers", "2"]
    cwd = os.getcwd()
    os.chdir(d)
    try:
        assert main(args + ["--store", "ref.sqlite"]) == 0
    finally:
        os.chdir(cwd)
    store = d / "s.sqlite"

    first = _start(args + ["--store", "s.sqlite"], d)  # Ctrl-C: SIGINT to the whole process group
    _wait_rows(first, store, 1)
    os.killpg(first.pid, signal.SIGINT)
    _, err_int = first.communicate(timeout=300)  # a hang guard: cold workers under load take long to stop
    after_int = _count(store)

    second = _start(args + ["--store", "s.sqlite"], d)  # kill -9 mid-way
    _wait_rows(second, store, after_int + 1)  # its first batch is written
    os.killpg(second.pid, signal.SIGKILL)
    second.wait(timeout=300)
    after_kill = _count(store)

    third = _start(args + ["--store", "s.sqlite"], d)
    _, err_done = third.communicate(timeout=300)
    return {"dir": d, "ref": d / "ref.sqlite", "store": store, "int_rc": first.returncode, "int_err": err_int,
            "after_int": after_int, "after_kill": after_kill, "done_rc": third.returncode, "done_err": err_done}


def test_interrupted_and_killed_sweep_resumes_to_the_same_ledger(swept):
    assert swept["int_rc"] == 130 and "rerun the same command" in swept["int_err"]
    assert 0 < swept["after_int"] < swept["after_kill"] < TOTAL  # really stopped mid-way, twice
    assert swept["done_rc"] == 0
    final = [line for line in swept["done_err"].splitlines() if f"{TOTAL}/{TOTAL} runs" in line][-1]
    assert f"{swept['after_kill']} already stored" in final
    assert "runs/s" in swept["done_err"] and "ETA" in swept["done_err"]
    ref, resumed = _ledger(swept["ref"]), _ledger(swept["store"])
    assert len(ref) == TOTAL
    assert resumed == ref


def test_rerunning_a_finished_sweep_runs_nothing(swept, capsys):
    d = swept["dir"]
    before = _ledger(d / "ref.sqlite")
    assert main(["experiment", str(d / "sweep.toml"), "--store", str(d / "ref.sqlite")]) == 0
    err = capsys.readouterr().err
    assert f"{TOTAL}/{TOTAL} runs" in err and f"{TOTAL} already stored" in err
    assert _ledger(d / "ref.sqlite") == before


def test_table_text_and_json(swept, capsys):
    d = swept["dir"]
    assert main(["table", str(d / "sweep.toml"), "--store", str(d / "ref.sqlite")]) == 0
    text = capsys.readouterr().out
    assert "Uniform50m" in text and "N100-Q40" in text and "normalised" in text
    assert main(["table", str(d / "sweep.toml"), "--store", str(d / "ref.sqlite"), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    rows = data["parts"]["per_point"]["rows"]
    assert len(rows) == 4 and sum(r["runs"] for r in rows) == TOTAL
    assert {r["normalised"] for r in rows if r["algorithm"] == "rw"} == {1.0}
    # selecting a grid the store does not hold is a clear error
    assert main(["table", str(d / "sweep.toml"), "--store", str(d / "ref.sqlite"), "--max-time", "5"]) == 2
    assert "holds no runs" in capsys.readouterr().err


def test_plot_and_export(swept, tmp_path, capsys):
    import pyarrow.parquet as pq
    from PIL import Image

    d = swept["dir"]
    out = tmp_path / "fig.png"
    assert main(["plot", str(d / "sweep.toml"), "--store", str(d / "ref.sqlite"), "--out", str(out)]) == 0
    with Image.open(out) as im:
        assert im.format == "PNG"
    pq_path = tmp_path / "runs.parquet"
    assert main(["export", "--store", str(d / "ref.sqlite"), "--format", "parquet", "--out", str(pq_path)]) == 0
    table = pq.read_table(pq_path)
    assert table.num_rows == TOTAL and "label_world" in table.column_names
    csv_path = tmp_path / "runs.csv"
    assert main(["export", "--store", str(d / "ref.sqlite"), "--format", "csv", "--out", str(csv_path)]) == 0
    assert csv_path.read_text().count("resume-check") >= TOTAL


@pytest.mark.parametrize("argv, match", [
    (["experiment", "nope"], "experiment = 'nope'"),
    (["experiment", "foraging", "--worlds", "Mars50m", "--store", "{tmp}/x.sqlite"], "--worlds"),
    (["experiment", "foraging", "--executor", "local", "--scheduler", "tcp://h:1", "--store", "{tmp}/x.sqlite"], "--scheduler"),
    (["table", "foraging", "--store", "{tmp}/notes.txt"], "not a swarmforage store"),
    (["table", "foraging", "--store", "{tmp}/missing.sqlite"], "does not exist"),
    (["plot", "foraging", "--store", "{tmp}/x.sqlite", "--out", "{tmp}/fig.gif"], "--out"),
    (["export", "--store", "{tmp}/notes.txt", "--out", "{tmp}/o.csv", "--format", "csv"], "not a swarmforage store"),
    (["reproduce", "--stored-only", "--out", "{tmp}/r", "--store", "{tmp}/missing.sqlite"], "--stored-only"),
])
def test_errors_are_one_line_with_exit_code_2(tmp_path, capsys, argv, match):
    (tmp_path / "notes.txt").write_text("not a ledger")
    code = main([a.replace("{tmp}", str(tmp_path)) for a in argv])
    err = capsys.readouterr().err
    assert code == 2
    assert match in err and len(err.strip().splitlines()) == 1
    assert (tmp_path / "notes.txt").read_text() == "not a ledger"
    assert not (tmp_path / "x.sqlite").exists()


def test_reproduce_writes_figures_tables_and_a_report(tmp_path):
    out = tmp_path / "repro"
    assert main(["reproduce", "--quick", "--experiments", "vision-1d", "--reps", "1", "--max-time", "200",
                 "--out", str(out), "--workers", "2"]) == 0
    report = (out / "report.md").read_text()
    assert "quick" in report and "vision-1d" in report
    assert "| vision1d-rises: The share of forward moves rises with P_s at 1 and 4 Hz |" in report
    assert any(v in report for v in ("**agrees**", "**differs**"))
    assert "## What reproduces and what does not" in report
    # a report of one experiment says which experiments' claims it leaves out, with their counts
    from swarmforage.experiments.claims import claims_of

    left_out = next(line for line in report.splitlines() if "not in this report under paper" in line)
    assert f"gains ({len(claims_of('gains'))} claims)" in left_out and "vision-1d" not in left_out
    # how long it took: this run's row, and the recorded full-study timings shipped with the package
    import re

    from swarmforage.experiments.reproduce import STUDY_TIME_RECORD

    row = re.search(r"^\| vision-1d \| paper \| (\d+) \| \d+\.\d min \| (\d+\.\d\d) \|$", report, re.M)
    assert row and int(row.group(1)) > 0 and float(row.group(2)) > 0, report
    assert STUDY_TIME_RECORD.exists()
    recorded = json.loads(STUDY_TIME_RECORD.read_text())
    assert "The whole study at full size" in report
    assert all(f"| {r['experiment']} | {r['runs']} |" in report for r in recorded["rows"])
    assert (out / "figures" / "fig9_vision-1d.png").stat().st_size > 0
    assert json.loads((out / "tables" / "vision-1d.json").read_text())["parts"]["per_point"]["rows"]
    # --stored-only runs nothing: the complete experiment gets the same verdicts, the missing one is listed
    # as incomplete with its stored count, and its claims are 'not measured'
    ledger = out / "results.sqlite"
    before = _count(ledger)
    again = tmp_path / "stored"
    assert main(["reproduce", "--stored-only", "--quick", "--experiments", "vision-1d,queue", "--reps", "1",
                 "--max-time", "200", "--store", str(ledger), "--out", str(again)]) == 0
    assert _count(ledger) == before
    stored = (again / "report.md").read_text()

    def verdicts(text):
        return [re.findall(r"\*\*(agrees|differs|undecided|not measured|not testable)\*\*", line)
                for line in text.splitlines() if line.startswith("| vision1d-")]

    assert verdicts(report) and verdicts(stored) == verdicts(report)
    incomplete = next(line for line in stored.splitlines() if "incomplete in the ledger under paper" in line)
    assert f"queue ({len(claims_of('queue'))} claims; 0 of " in incomplete and "vision-1d" not in incomplete
    assert all("**not measured**" in line for line in stored.splitlines() if line.startswith("| queue-"))
    assert not (again / "tables" / "queue.json").exists()


def test_commands_are_registered():
    parser = build_parser()
    for argv in (["experiment", "foraging"], ["table", "foraging"], ["plot", "foraging", "--out", "f.png"],
                 ["export", "--out", "r.csv"], ["reproduce", "--out", "d"], ["demo"]):
        assert callable(parser.parse_args(argv).handler)


def test_profile_applies_to_study_experiments_only(swept, capsys):
    d = swept["dir"]
    assert main(["table", str(d / "sweep.toml"), "--store", str(d / "ref.sqlite"), "--profile", "original"]) == 2
    assert "--profile" in capsys.readouterr().err


def test_table_picks_one_profile_of_a_ledger_that_holds_both(tmp_path, capsys):
    # docs/reproduction.md runs both profiles into one ledger. `--profile paper` (the default's
    # value) used to count as no selection, so the table mixed the two profiles' runs of the same
    # labels and refused ("several configurations"). Scalability's labels (world, algorithm,
    # n_robots) do not name the profile; one world, RW, one repetition keeps it small.
    store = str(tmp_path / "both.sqlite")
    for prof in ("paper", "original"):
        assert main(["experiment", "scalability", "--reps", "1", "--worlds", "One50m", "--algorithms", "rw",
                     "--profile", prof, "--store", store]) == 0
    capsys.readouterr()
    tables = {}
    for prof in ("paper", "original"):
        assert main(["table", "scalability", "--profile", prof, "--store", store, "--json"]) == 0
        tables[prof] = capsys.readouterr().out
    assert tables["paper"] != tables["original"]  # each its own profile's runs
    assert main(["table", "scalability", "--store", store]) == 2  # no selection: both profiles, refused in one line
    err = capsys.readouterr().err
    assert "several configurations" in err and len(err.strip().splitlines()) == 1
