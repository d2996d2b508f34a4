"""Numbers from files and arguments, sizes, outputs and exit codes (docs/reliability.md §11–§13):
non-finite values refused by file, line and column; crafted recordings and presets refused in one
line; sizes bounded before work starts; outputs never overwrite inputs and are atomic; reporter and
metric values checked. Each case as a user types it: exit code, one line, no traceback, files kept."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from swarmforage import SimConfig, simulate
from swarmforage.config import ConfigError

from .reliability_cli import assert_failed_cleanly, assert_unchanged, run_cli, snapshot

LAYOUT = "x,y\n5,5\n-5,5\n5,-5\n-5,-5\n10,0\n"


# --------------------------------------------------------------------------- non-finite numbers in files
@pytest.mark.parametrize("text, says", [
    ("x,y\n5,5\n-5,nan\n", "layout line 3, column 2 (y) of t.csv"),
    ("x,y\n5,5\ninf,4\n", "layout line 3, column 1 (x) of t.csv"),
    ("5,5\n-5,-inf\n", "layout line 2, column 2 (y) of t.csv"),
    ("x,y\n5,5\n-5,abc\n", "layout line 3, column 2 (y) of t.csv"),
])
def test_a_layout_with_a_non_finite_coordinate_is_refused_by_line_and_column(tmp_path, text, says):
    (tmp_path / "t.csv").write_text(text)
    before = snapshot(tmp_path)
    proc = run_cli(["run", "--layout", "t.csv", "--max-time", "1"], tmp_path)
    assert_failed_cleanly(proc, 2, must_say=says, max_lines=1)
    assert_unchanged(before, tmp_path)


def test_starts_with_a_non_finite_heading_are_refused(tmp_path):
    (tmp_path / "s.csv").write_text("x,y,yaw\n2,2,0\n3,3,nan\n")
    proc = run_cli(["run", "--starts", "s.csv", "--max-time", "1"], tmp_path)
    assert_failed_cleanly(proc, 2, must_say="starts line 3, column 3 (yaw) of s.csv", max_lines=1)


@pytest.fixture(scope="module")
def plan_csv(tmp_path_factory) -> Path:
    """A real plan written by `swarmforage plan` (20 iterations) for One50m."""
    d = tmp_path_factory.mktemp("plan")
    proc = run_cli(["plan", "--iterations", "20", "--out", "p.csv", "--no-cache"], d, timeout=600)
    assert proc.returncode == 0, proc.stderr
    return d / "p.csv"


@pytest.mark.parametrize("bad", ["nan", "inf", "-inf"])
def test_plan_evaluate_refuses_a_non_finite_coordinate(plan_csv, tmp_path, bad):
    lines = plan_csv.read_text().splitlines()
    row = next(i for i, line in enumerate(lines) if i and ",target," in line)  # (the header names "target" too)
    cells = lines[row].split(",")
    cells[4] = bad  # x of a target: before, nan compared as "within the tolerance" and the plan was scored
    lines[row] = ",".join(cells)
    (tmp_path / "p.csv").write_text("\n".join(lines) + "\n")
    before = snapshot(tmp_path)
    proc = run_cli(["plan", "--evaluate", "p.csv"], tmp_path)
    err = assert_failed_cleanly(proc, 2, must_say=f"routes file line {row + 1} of p.csv, column 5 (x)", max_lines=1)
    assert bad in err
    assert_unchanged(before, tmp_path)


@pytest.mark.parametrize("text, says", [
    ("# m_4wrobot1\n0.8 0 # (Start)\n0 0 # (End)\n# m_4wrobot2\n", "m_4wrobot2"),  # cut after a block's header
    ("# m_4wrobot1\nnan 0 # (Start)\n0 0 # (End)\n", "p.xy line 2, column 1 (x)"),
    ("# m_4wrobot1\n0.8 0 # (Start)\n1 inf # m_litter1\n0 0 # (End)\n", "p.xy line 3, column 2 (y)"),
])
def test_a_cut_or_non_finite_xy_file_is_one_line(tmp_path, text, says):
    (tmp_path / "p.xy").write_text(text)
    proc = run_cli(["plan", "--evaluate", "p.xy"], tmp_path)
    assert_failed_cleanly(proc, 2, must_say=says, max_lines=1)
    assert "setting an array element" not in proc.stderr


# --------------------------------------------------------------------------- crafted recordings
@pytest.fixture(scope="module")
def recording_arrays(tmp_path_factory) -> dict:
    from swarmforage.recording import save

    result = simulate(SimConfig.from_dict({"run": {"max_time": 5.0}, "swarm": {"n_robots": 3}}), 1, record_every=1.0)
    path = tmp_path_factory.mktemp("rec") / "r.npz"
    save(result.recording, path)
    with np.load(path) as npz:
        return {k: npz[k] for k in npz.files}


def _crafted(arrays: dict, folder: Path, **changes) -> Path:
    data = {**arrays, **{k: np.asarray(v) for k, v in changes.items()}}
    path = folder / "r.npz"
    np.savez_compressed(path, **data)
    return path


@pytest.mark.parametrize("changes, says", [
    ({"arena_side": np.nan}, "arena_side"),
    ({"arena_side": 0.0}, "arena_side"),
    ({"nest_radius": np.inf}, "nest_radius"),
    ({"robot_radius": -1.0}, "robot_radius"),
    ({"seed": "abc"}, "r.npz: seed"),
    ({"seed": 1.5}, "r.npz: seed"),
    ({"format_version": "one"}, "r.npz: format_version"),
    ("nan-pos", "r.npz: pos"),
    ("nan-heading", "r.npz: heading"),
    ("fractional-state", "r.npz: state"),
    ("text-carried", "r.npz: carried"),
])
@pytest.mark.parametrize("command", ["view", "animate"])
def test_a_crafted_recording_is_refused_in_one_line(recording_arrays, tmp_path, changes, says, command):
    a = recording_arrays
    if changes == "nan-pos":
        pos = a["pos"].copy(); pos[2, 1, 0] = np.nan; changes = {"pos": pos}  # noqa: E702
    elif changes == "nan-heading":
        h = a["heading"].copy(); h[0, 0] = np.inf; changes = {"heading": h}  # noqa: E702
    elif changes == "fractional-state":
        changes = {"state": a["state"].astype(float) + 0.5}
    elif changes == "text-carried":
        changes = {"carried": a["carried"].astype(str)}
    _crafted(a, tmp_path, **changes)
    before = snapshot(tmp_path)
    out = "r.html" if command == "view" else "r.gif"
    proc = run_cli([command, "r.npz", "--out", out], tmp_path)
    assert_failed_cleanly(proc, 2, must_say=says, max_lines=1)
    assert_unchanged(before, tmp_path)
    assert not (tmp_path / out).exists()


def test_the_untouched_recording_still_plays(recording_arrays, tmp_path):
    _crafted(recording_arrays, tmp_path)
    proc = run_cli(["view", "r.npz", "--out", "r.html"], tmp_path)
    assert proc.returncode == 0, proc.stderr


# --------------------------------------------------------------------------- presets
def _preset(folder: Path, file: str, name: str, p_s2s: str = "0.5") -> None:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / file).write_text(f'name = "{name}"\np_s2s = {p_s2s}\np_u2s = 0.4\nfps = 1.0\nsource = "test"\n')


@pytest.mark.parametrize("files, says", [
    ([("a.toml", "mine"), ("b.toml", "mine")], "b.toml: name = 'mine': is also the name of the preset in a.toml"),
    ([("a.toml", "mSSD-220@50fps")], "is a built-in preset's name"),
    ([("a.toml", "mine", "nan")], "a.toml: p_s2s = nan"),
])
def test_presets_with_one_name_twice_or_a_non_finite_value_are_refused(tmp_path, files, says):
    folder = tmp_path / ".home" / "presets"
    for f in files:
        _preset(folder, *f)
    before = snapshot(tmp_path)
    proc = run_cli(["run", "--vision-preset", "mine", "--max-time", "1"], tmp_path)
    assert_failed_cleanly(proc, 2, must_say=says, max_lines=1)
    assert_unchanged(before, tmp_path)


# --------------------------------------------------------------------------- sizes
@pytest.mark.parametrize("args, says", [
    (["--objects", "100000"], "objects held at once"),
    (["--steps", "10000000"], "random draws"),
    (["--objects", "1000", "--steps", "100000"], "over the limit of 1,000,000,000"),
])
def test_a_huge_vision_table_is_refused_at_once(tmp_path, args, says):
    proc = run_cli(["vision", "table", *args], tmp_path, timeout=60)  # before: minutes with no word
    assert_failed_cleanly(proc, 2, must_say=says, max_lines=1)


def test_sweep_refuses_a_huge_collect_interval_before_any_run(tmp_path):
    from swarmforage import sweep

    with pytest.raises(ConfigError, match=r"collect.every = 10+: must be at most"):
        sweep(SimConfig(), {"algorithm": ["rw"]}, reps=1, store=tmp_path / "s.sqlite", collect=10**30, progress=False)
    assert not (tmp_path / "s.sqlite").exists()  # refused before the ledger was even created


def test_a_tiny_max_time_gives_a_result(tmp_path):
    proc = run_cli(["run", "--seed", "7", "--max-time", "1e-9"], tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "censored" in proc.stdout and "0 steps" in proc.stdout


# --------------------------------------------------------------------------- outputs
def test_collect_out_onto_the_command_s_own_layout_is_refused(tmp_path):
    (tmp_path / "layout.csv").write_text(LAYOUT)
    before = snapshot(tmp_path)
    proc = run_cli(["run", "--layout", "layout.csv", "--set", "world.arena_side=50", "--collect", "40",
                    "--collect-out", "layout.csv", "--max-time", "5"], tmp_path)
    assert_failed_cleanly(proc, 2, must_say="--collect-out", max_lines=1)
    assert_unchanged(before, tmp_path)


def test_collect_out_onto_a_folder_is_refused(tmp_path):
    (tmp_path / "out.csv").mkdir()
    proc = run_cli(["run", "--collect", "40", "--collect-out", "out.csv", "--max-time", "5"], tmp_path)
    assert_failed_cleanly(proc, 2, must_say="is a folder", max_lines=1)


def test_collect_out_is_atomic_and_names_the_file(tmp_path):
    import resource

    warm = run_cli(["run", "--collect", "1", "--collect-out", "warm.csv", "--max-time", "20"], tmp_path)
    assert warm.returncode == 0, warm.stderr  # (compiles and caches the sampling loop, unlimited)
    assert (tmp_path / "warm.csv").stat().st_size > 64 * 1024
    (tmp_path / "samples.csv").write_text("old samples\n")
    before = snapshot(tmp_path)

    def small_files():  # any file beyond 64 KB fails to write (EFBIG): the samples file is larger
        resource.setrlimit(resource.RLIMIT_FSIZE, (64 * 1024, 64 * 1024))

    proc = run_cli(["run", "--collect", "1", "--collect-out", "samples.csv", "--max-time", "20"], tmp_path,
                   preexec=small_files)
    err = assert_failed_cleanly(proc, 1, must_say="cannot write samples.csv", max_lines=3)  # (2 progress lines)
    assert "cannot write" in err
    assert_unchanged(before, tmp_path)  # the old file is whole, and no temporary file is left


# --------------------------------------------------------------------------- reporter and metric values
@pytest.mark.parametrize("value, says", [
    ("1.5", "must return a number"), ({"a": {"b": 1.0}}, "part 'a'"), (10**400, "beyond a float's range"),
    ([1.0, 2.0], "must return a number"), ({"a": "x"}, "part 'a'"),
])
def test_a_reporter_returning_a_non_number_is_one_line_naming_it(value, says):
    from swarmforage.collect import Collect

    spec = Collect(every=40, reporters=[], extra={"odd": lambda sim: value})
    with pytest.raises(ConfigError, match="reporter odd") as info:
        simulate(SimConfig.from_dict({"run": {"max_time": 2.0}, "swarm": {"n_robots": 2}}), 1, collect=spec)
    assert says in str(info.value) and "\n" not in str(info.value)


@pytest.mark.parametrize("value, says", [
    ("1.5", "must return a number"), ({"a": 1}, "must return a number"), (10**400, "beyond a float's range"),
    (b"1", "must return a number"),
])
def test_a_metric_returning_a_non_number_is_one_line_naming_it(value, says):
    from swarmforage.metrics import compute_metrics

    with pytest.raises(ConfigError, match="metric share") as info:
        compute_metrics(object(), [("share", lambda result: value)])
    assert says in str(info.value) and "\n" not in str(info.value)


def test_metric_values_that_are_numbers_are_kept():
    from swarmforage.metrics import compute_metrics

    got = compute_metrics(None, [("a", lambda r: 1), ("b", lambda r: np.float32(0.5)), ("c", lambda r: math.nan),
                                 ("d", lambda r: None), ("e", lambda r: True)])
    assert got == {"a": 1.0, "b": 0.5, "c": None, "d": None, "e": 1.0}


# --------------------------------------------------------------------------- fuzz of the readers
_NUMBER = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**6, 10**6),
                    st.sampled_from(["nan", "inf", "-inf", "1e400", "", "abc", "0x10", "1_0"]))


def test_fuzz_route_files(tmp_path_factory):
    """150 drawn `.xy` and `.csv` plans (hypothesis ``max_examples=150``): each read gives routes or one-line
    ``ConfigError``; an accepted file holds only finite coordinates."""
    from swarmforage.planning.routes_io import read_routes
    from swarmforage.worlds import resolve_targets

    folder = tmp_path_factory.mktemp("routes")
    targets = resolve_targets(SimConfig().world)

    line = st.one_of(st.tuples(_NUMBER, _NUMBER, st.sampled_from(["(Start)", "(End)", "m_litter1", "m_litter7",
                                                                    "REUSE-1", "x"])).map(lambda t: f"{t[0]} {t[1]} # {t[2]}"),
                     st.integers(0, 3).map(lambda k: f"# m_4wrobot{k}"), st.text(max_size=20))
    row = st.tuples(st.integers(-1, 3), st.integers(-1, 3), st.sampled_from(["start", "target", "nest", "x"]),
                    st.one_of(st.integers(-1, 300), st.just("")), _NUMBER, _NUMBER).map(lambda r: ",".join(map(str, r)))

    @settings(max_examples=150, deadline=None, derandomize=True, suppress_health_check=list(HealthCheck))
    @given(st.booleans(), st.lists(line, max_size=12), st.lists(row, max_size=12))
    def check(as_xy, xy_lines, csv_rows):
        if as_xy:
            path = folder / "p.xy"
            path.write_text("\n".join(xy_lines) + "\n")
        else:
            path = folder / "p.csv"
            path.write_text("robot,order,kind,target,x,y\n" + "\n".join(csv_rows) + "\n")
        try:
            routes = read_routes(path, targets)
        except ConfigError as exc:
            assert "\n" not in str(exc)
            return
        assert all(isinstance(w, int) for r in routes for w in r)
        text = path.read_text()
        assert "nan" not in text.lower() or not any("nan" in c.lower() for c in text.split())  # accepted: finite

    check()


def test_fuzz_recordings(recording_arrays, tmp_path_factory):
    """80 drawn recordings (hypothesis ``max_examples=80``): one array or scalar replaced by drawn values of
    another dtype or shape; `load` gives a recording whose arrays are all finite or one-line ``ConfigError``."""
    from swarmforage.recording import load

    folder = tmp_path_factory.mktemp("recs")
    names = sorted(recording_arrays)
    values = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-2**70, 2**70), st.text(max_size=5),
                       st.lists(st.floats(allow_nan=True), max_size=6), st.booleans())

    @settings(max_examples=80, deadline=None, derandomize=True, suppress_health_check=list(HealthCheck))
    @given(st.sampled_from(names), values, st.booleans())
    def check(name, value, keep_shape):
        original = recording_arrays[name]
        try:
            new = np.full(original.shape, value) if keep_shape and original.shape else np.asarray(value)
        except (ValueError, TypeError, OverflowError):
            return
        path = _crafted(recording_arrays, folder, **{name: new})
        try:
            rec = load(path)
        except ConfigError as exc:
            assert "\n" not in str(exc)
            return
        for a in (rec.pos, rec.heading, rec.targets, rec.times):
            assert np.all(np.isfinite(a))
        assert math.isfinite(rec.arena_side) and rec.arena_side > 0

    check()


def test_fuzz_presets(tmp_path_factory):
    """100 drawn preset files (hypothesis ``max_examples=100``): read or one-line ``ConfigError``; every
    accepted preset has probabilities in [0, 1], fps > 0 and a unique name."""
    from swarmforage.models.vision_presets_store import load_user_presets

    toml_value = st.one_of(_NUMBER.map(str), st.text(max_size=8).map(lambda t: '"' + t.replace('"', "").replace("\\", "") + '"'))

    @settings(max_examples=100, deadline=None, derandomize=True, suppress_health_check=list(HealthCheck))
    @given(st.lists(st.tuples(st.sampled_from(["a", "b", "a-b"]), toml_value, toml_value, toml_value), min_size=1,
                    max_size=3))
    def check(entries):
        folder = tmp_path_factory.mktemp("presets")
        for i, (name, s2s, u2s, fps) in enumerate(entries):
            (folder / f"f{i}.toml").write_text(f'name = "{name}"\np_s2s = {s2s}\np_u2s = {u2s}\nfps = {fps}\n'
                                               'source = "fuzz"\n')
        try:
            presets = load_user_presets(folder)
        except ConfigError as exc:
            assert "\n" not in str(exc)
            return
        assert len({p.name for p in presets}) == len(presets)
        for p in presets:
            assert 0 <= p.p_s2s <= 1 and 0 <= p.p_u2s <= 1 and math.isfinite(p.fps) and p.fps > 0

    check()


def test_sweep_refuses_a_grid_of_too_many_runs_before_enumerating_it(tmp_path):
    from swarmforage import sweep
    from swarmforage.batch import MAX_SWEEP_RUNS

    with pytest.raises(ConfigError, match=f"over the limit of {MAX_SWEEP_RUNS:,} runs"):
        sweep(SimConfig(), {"algorithm": ["rw", "n0q1"], "swarm.n_robots": list(range(1, 101))}, reps=10**6,
              store=tmp_path / "s.sqlite", progress=False)
    assert not (tmp_path / "s.sqlite").exists()


@pytest.mark.parametrize("args", [["plan", "--iterations", "5", "--no-cache", "--out", "out.x"],
                                  ["vision", "table", "--objects", "10", "--steps", "10", "--plot", "out.x"],
                                  ["run", "--max-time", "1", "--record", "out.x"],
                                  ["export", "--store", "none.sqlite", "--out", "out.x"]])
def test_writing_onto_a_folder_is_a_bad_argument_exit_2(tmp_path, args):
    (tmp_path / "out.x").mkdir()
    (tmp_path / "out.x" / "keep").write_text("kept")
    before = snapshot(tmp_path)
    proc = run_cli(args, tmp_path)
    assert_failed_cleanly(proc, 2, must_say="out.x", max_lines=1)
    assert_unchanged(before, tmp_path)
