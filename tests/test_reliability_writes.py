"""Promise 1 (docs/reliability.md): no command ever destroys data.

Each case builds its inputs in a temporary folder, runs the real command in a subprocess and
checks the exit code, that no traceback is printed, that the error is one short line, and that
every file that was there before is byte-identical afterwards (no temporary file left).
"""

from __future__ import annotations

import os
import resource
from pathlib import Path

import numpy as np
import pytest

from swarmforage.atomic import OutputError, atomic_path, atomic_write
from swarmforage.worlds import generate_targets, ring_formation

from .reliability_cli import assert_failed_cleanly, assert_unchanged, run_cli, snapshot

TINY_EXPERIMENT = """
[experiment]
name = "tiny"
reps = 1
[base]
swarm = { n_robots = 4 }
run = { max_time = 10.0 }
[axes]
algorithm = ["rw"]
"""


@pytest.fixture(scope="module")
def ledger(tmp_path_factory) -> Path:
    """A real ledger with one stored run (RW, 4 robots, 10 simulated s)."""
    folder = tmp_path_factory.mktemp("ledger")
    (folder / "tiny.toml").write_text(TINY_EXPERIMENT)
    proc = run_cli(["experiment", "tiny.toml", "--store", "runs.sqlite", "--workers", "1"], folder)
    assert proc.returncode == 0, proc.stderr
    return folder / "runs.sqlite"


def _layout_csv(path: Path) -> None:
    pts = generate_targets("One", 2018)
    path.write_text("x,y\n" + "".join(f"{float(x)!r},{float(y)!r}\n" for x, y in pts))


def _copy_ledger(ledger: Path, folder: Path) -> Path:
    dest = folder / "runs.sqlite"
    dest.write_bytes(ledger.read_bytes())
    return dest


# --------------------------------------------------------------------------- output = input
def test_export_onto_its_own_ledger_is_refused(tmp_path, ledger):
    _copy_ledger(ledger, tmp_path)
    before = snapshot(tmp_path)
    for out in ("runs.sqlite", "./sub/../runs.sqlite", str(tmp_path / "runs.sqlite")):
        proc = run_cli(["export", "--store", "runs.sqlite", "--out", out], tmp_path)
        assert_failed_cleanly(proc, 2, must_say="is the input --store")
    assert_unchanged(before, tmp_path)


@pytest.mark.parametrize("flag", ["--layout", "--starts"])
def test_plan_out_onto_an_input_is_refused(tmp_path, flag):
    _layout_csv(tmp_path / "layout.csv")
    starts = ring_formation(36)
    (tmp_path / "starts.csv").write_text("x,y,yaw\n" + "".join(f"{float(x)!r},{float(y)!r},{float(h)!r}\n" for x, y, h in starts))
    before = snapshot(tmp_path)
    target = "layout.csv" if flag == "--layout" else "starts.csv"
    proc = run_cli(["plan", "--layout", "layout.csv", "--starts", "starts.csv", "--iterations", "5", "--no-cache",
                    "--out", target], tmp_path)
    assert_failed_cleanly(proc, 2, must_say=f"is the input {flag}")
    assert_unchanged(before, tmp_path)


def test_plan_evaluate_out_onto_the_evaluated_file_is_refused(tmp_path):
    proc = run_cli(["plan", "--robots", "2", "--targets", "4", "--iterations", "5", "--no-cache", "--quiet",
                    "--out", "routes.csv"], tmp_path)
    assert proc.returncode == 0, proc.stderr
    before = snapshot(tmp_path)
    proc = run_cli(["plan", "--evaluate", "routes.csv", "--targets", "4", "--out", "routes.csv"], tmp_path)
    assert_failed_cleanly(proc, 2, must_say="is the input --evaluate")
    assert_unchanged(before, tmp_path)


def test_comm_fit_plot_onto_its_samples_is_refused(tmp_path):
    d = np.linspace(0.5, 10, 40)
    (tmp_path / "s.png").write_text("distance,intensity\n" + "".join(f"{x},{300 * np.exp(-0.12 * x) + 48}\n" for x in d))
    before = snapshot(tmp_path)
    assert_failed_cleanly(run_cli(["comm", "fit", "s.png", "--plot", "s.png"], tmp_path), 2, must_say="is the input FILE")
    assert_unchanged(before, tmp_path)


def test_demo_out_onto_a_file_is_refused(tmp_path):
    (tmp_path / "demo").write_text("precious")
    before = snapshot(tmp_path)
    assert_failed_cleanly(run_cli(["demo", "--out", "demo"], tmp_path), 2, must_say="must be a folder")
    assert_unchanged(before, tmp_path)


# --------------------------------------------------------------------------- failed writes
def test_export_to_a_folder_path_fails_in_one_line(tmp_path, ledger):
    _copy_ledger(ledger, tmp_path)
    (tmp_path / "out.csv").mkdir()
    (tmp_path / "out.csv" / "keep").write_text("x")
    before = snapshot(tmp_path)
    proc = run_cli(["export", "--store", "runs.sqlite", "--format", "csv", "--out", "out.csv"], tmp_path)
    assert_failed_cleanly(proc, 2, must_say="--out = 'out.csv': is a folder", max_lines=1)  # a bad argument: exit 2
    assert_unchanged(before, tmp_path)


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_export_into_a_read_only_folder_fails_in_one_line(tmp_path, ledger):
    _copy_ledger(ledger, tmp_path)
    ro = tmp_path / "ro"
    ro.mkdir()
    (ro / "old.csv").write_text("old")
    ro.chmod(0o555)
    try:
        before = snapshot(tmp_path)
        proc = run_cli(["export", "--store", "runs.sqlite", "--format", "csv", "--out", "ro/old.csv"], tmp_path)
        assert_failed_cleanly(proc, 1)
        assert_unchanged(before, tmp_path)
    finally:
        ro.chmod(0o755)


def test_export_replaces_an_old_file_only_when_complete(tmp_path, ledger):
    _copy_ledger(ledger, tmp_path)
    (tmp_path / "out.csv").write_text("old export")
    proc = run_cli(["export", "--store", "runs.sqlite", "--format", "csv", "--out", "out.csv"], tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "out.csv").read_text().startswith('"run_key"')
    assert not [p for p in tmp_path.iterdir() if ".tmp" in p.name]


def _limit_file_size(limit_bytes: int):
    def set_limit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit_bytes, limit_bytes))
    return set_limit


def test_plan_csv_over_the_file_size_limit_keeps_the_old_file(tmp_path):
    """``ulimit -f``: the write fails (EFBIG, SIGXFSZ ignored), the old routes file stays."""
    plan = ["plan", "--robots", "36", "--targets", "180", "--iterations", "5", "--no-cache", "--quiet", "--out"]
    # first without the limit: on a fresh checkout numba writes its cache of the planner's compiled
    # code then, and under the limit that write (not routes.csv's) would be the one to fail
    assert run_cli(plan + ["warm.csv"], tmp_path).returncode == 0
    (tmp_path / "warm.csv").unlink()
    (tmp_path / "routes.csv").write_text("old routes\n")
    before = snapshot(tmp_path)
    proc = run_cli(plan + ["routes.csv"], tmp_path, preexec=_limit_file_size(2048))
    assert_failed_cleanly(proc, (1, 2), must_say="routes.csv")
    assert_unchanged(before, tmp_path)


def test_atomic_write_failure_leaves_the_old_file_and_no_temporary(tmp_path):
    target = tmp_path / "out.bin"
    target.write_bytes(b"old")

    def broken(fh):
        fh.write(b"half")
        raise OSError(28, "No space left on device")

    with pytest.raises(OutputError, match="No space left on device"):
        atomic_write(target, broken)
    assert target.read_bytes() == b"old" and sorted(p.name for p in tmp_path.iterdir()) == ["out.bin"]
    with pytest.raises(RuntimeError):
        with atomic_path(target) as tmp:
            tmp.write_bytes(b"new")
            raise RuntimeError("writer crashed")
    assert target.read_bytes() == b"old" and sorted(p.name for p in tmp_path.iterdir()) == ["out.bin"]
    with atomic_path(target) as tmp:
        assert tmp.suffix == ".bin" and tmp.parent == tmp_path  # same folder, same suffix
        tmp.write_bytes(b"new")
    assert target.read_bytes() == b"new"


def test_unwritable_presets_folder_is_one_line(tmp_path):
    rows = "\n".join(",".join("1" if (i + j) % 3 else "0" for j in range(60)) for i in range(6))
    (tmp_path / "det.csv").write_text(rows + "\n")
    (tmp_path / ".home").write_text("a file where the presets folder's parent should be")
    before = snapshot(tmp_path)
    proc = run_cli(["vision", "fit", "det.csv", "--save-preset", "mine"], tmp_path)
    assert_failed_cleanly(proc, 2, must_say="presets folder")
    assert_unchanged(before, tmp_path)
    assert (tmp_path / ".home").read_text().startswith("a file")


# --------------------------------------------------------------------------- run --layout
def test_run_layout_refuses_a_routes_csv(tmp_path):
    proc = run_cli(["plan", "--robots", "2", "--targets", "4", "--iterations", "5", "--no-cache", "--quiet",
                    "--out", "routes.csv"], tmp_path)
    assert proc.returncode == 0, proc.stderr
    proc = run_cli(["run", "--layout", "routes.csv", "--max-time", "5"], tmp_path)
    assert_failed_cleanly(proc, 2, must_say="another kind of file")


def test_run_record_onto_its_config_is_refused(tmp_path):
    (tmp_path / "c.npz").write_text('profile = "paper"\n')
    before = snapshot(tmp_path)
    proc = run_cli(["run", "--config", "c.npz", "--record", "c.npz", "--max-time", "5"], tmp_path)
    assert_failed_cleanly(proc, 2, must_say="is the input --config")
    assert_unchanged(before, tmp_path)
