"""Recording files: save/load round trip, refusal of broken files, and record() on real runs."""

from __future__ import annotations

import zipfile

import numpy as np
import pytest

from swarmforage.config import ConfigError, SimConfig
from swarmforage.recording import FORMAT_VERSION, Recording, load, save
from swarmforage.viz import record

FRAME_ARRAYS = ("times", "pos", "heading", "state", "carried", "broadcast", "picked")


def make_recording(frames: int = 21, n: int = 4, n_targets: int = 6, every: float = 0.5) -> Recording:
    """Synthetic motion: robots drive outward from rings, targets get picked one per 3 frames."""
    cfg = SimConfig.from_dict({"swarm": {"n_robots": n}, "run": {"max_time": 60}})
    f = np.arange(frames)
    a = np.arange(n) * 2 * np.pi / n
    r = 0.8 + 0.6 * every * f[:, None]  # 0.6 m/s outward
    pos = np.stack([r * np.cos(a), r * np.sin(a)], axis=-1)
    rng = np.random.default_rng(5)
    return Recording(
        times=f * every,
        pos=pos,
        heading=np.broadcast_to(a, (frames, n)).copy(),
        state=((f[:, None] // 4 + np.arange(n)) % 5).astype(np.int8),
        carried=(f[:, None] // 6 % 3 + 0 * np.arange(n)).astype(np.int16),
        broadcast=((f[:, None] // 3 + np.arange(n)) % 3).astype(np.int8),
        picked=f[:, None] >= 3 * (np.arange(n_targets) + 1),
        targets=rng.uniform(-20, 20, (n_targets, 2)),
        arena_side=50.0, nest_radius=0.45, robot_radius=0.25, config=cfg, seed=11,
    )


def _arrays(path) -> dict:
    with np.load(path, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


def test_round_trip_keeps_every_array_config_and_seed(tmp_path):
    rec = make_recording()
    path = save(rec, tmp_path / "run.npz")
    back = load(path)
    for name in (*FRAME_ARRAYS, "targets"):
        np.testing.assert_array_equal(getattr(back, name), getattr(rec, name), err_msg=name)
    assert back.state.dtype == np.int8 and back.broadcast.dtype == np.int8
    assert back.carried.dtype == np.int16 and back.picked.dtype == np.bool_
    assert (back.arena_side, back.nest_radius, back.robot_radius, back.seed) == (50.0, 0.45, 0.25, 11)
    assert back.config.key() == rec.config.key()
    assert (back.n_frames, back.n_robots, back.n_targets, back.duration) == (21, 4, 6, 10.0)


def test_file_records_format_version_and_config_text(tmp_path):
    path = save(make_recording(), tmp_path / "run.npz")
    z = _arrays(path)
    assert int(z["format_version"]) == FORMAT_VERSION
    assert str(z["config_json"]) == make_recording().config.to_json()
    assert int(z["seed"]) == 11


def test_save_uses_the_path_as_given(tmp_path):
    path = save(make_recording(), tmp_path / "run.rec")
    assert path.exists() and not (tmp_path / "run.rec.npz").exists()
    assert load(path).n_frames == 21
    assert [p.name for p in tmp_path.iterdir()] == ["run.rec"]  # no temporary file left behind


@pytest.mark.parametrize("where", ["missing_dir/run.npz", "."])
def test_save_to_a_bad_path_is_a_config_error(tmp_path, where):
    with pytest.raises(ConfigError, match="recording file"):
        save(make_recording(), tmp_path / where)


def test_save_refuses_a_non_recording(tmp_path):
    with pytest.raises(ConfigError, match="Recording"):
        save({"times": [0.0]}, tmp_path / "x.npz")


def test_missing_file(tmp_path):
    with pytest.raises(ConfigError, match="nope.npz.*must be an existing"):
        load(tmp_path / "nope.npz")


def test_text_file_is_not_an_npz(tmp_path):
    p = tmp_path / "run.npz"
    p.write_text("x,y\n1,2\n")
    with pytest.raises(ConfigError, match="not a readable npz"):
        load(p)


def test_npy_file_is_not_an_npz(tmp_path):
    p = tmp_path / "run.npz"
    with p.open("wb") as fh:
        np.save(fh, np.zeros(3))
    with pytest.raises(ConfigError, match="not a readable npz"):
        load(p)


@pytest.mark.parametrize("keep", [0.2, 0.5, 0.9, 0.99])
def test_file_cut_short_is_refused(tmp_path, keep):
    p = save(make_recording(), tmp_path / "run.npz")
    data = p.read_bytes()
    p.write_bytes(data[: int(len(data) * keep)])
    with pytest.raises(ConfigError, match="run.npz"):
        load(p)


def test_corrupted_member_is_refused(tmp_path):
    p = save(make_recording(), tmp_path / "run.npz")
    with zipfile.ZipFile(p) as z:
        info = z.getinfo("pos.npy")
    data = bytearray(p.read_bytes())
    start = info.header_offset + 30 + len(info.filename) + 10  # inside the compressed body
    data[start:start + 40] = bytes(40)
    p.write_bytes(bytes(data))
    with pytest.raises(ConfigError, match="not a readable npz"):
        load(p)


def test_missing_array_is_named(tmp_path):
    z = _arrays(save(make_recording(), tmp_path / "run.npz"))
    del z["heading"]
    np.savez_compressed(tmp_path / "bad.npz", **z)
    with pytest.raises(ConfigError, match=r"bad.npz: heading.*missing"):
        load(tmp_path / "bad.npz")


@pytest.mark.parametrize("name, cut", [("pos", 1), ("state", 5), ("picked", 1), ("times", 2)])
def test_frame_arrays_of_different_lengths_are_refused(tmp_path, name, cut):
    """A recording whose frame arrays were truncated to different lengths names the array and the shape expected."""
    z = _arrays(save(make_recording(), tmp_path / "run.npz"))
    z[name] = z[name][:-cut]
    np.savez_compressed(tmp_path / "bad.npz", **z)
    with pytest.raises(ConfigError, match=r"bad.npz: (pos|state|picked|heading).*must have shape") as info:
        load(tmp_path / "bad.npz")
    assert "truncated" in str(info.value)


def test_targets_mismatch_is_refused(tmp_path):
    z = _arrays(save(make_recording(), tmp_path / "run.npz"))
    z["targets"] = z["targets"][:-1]
    np.savez_compressed(tmp_path / "bad.npz", **z)
    with pytest.raises(ConfigError, match=r"bad.npz: picked.*\(21, 5\)"):
        load(tmp_path / "bad.npz")


@pytest.mark.parametrize("name, value, match", [
    ("format_version", np.array(99), "format_version.*version 1"),
    ("format", np.array("something-else"), "format"),
    ("config_json", np.array("{not json"), "config_json"),
    ("config_json", np.array('{"swarm": {"n_robots": -3}}'), "config_json swarm.n_robots"),
    ("state", np.full((21, 4), 9, np.int8), "state.*codes"),
    ("times", np.arange(21.0)[::-1].copy(), "times.*non-decreasing"),
])
def test_bad_contents_are_refused(tmp_path, name, value, match):
    z = _arrays(save(make_recording(), tmp_path / "run.npz"))
    z[name] = value
    np.savez_compressed(tmp_path / "bad.npz", **z)
    with pytest.raises(ConfigError, match=match):
        load(tmp_path / "bad.npz")


def test_recording_checks_its_shapes_on_construction():
    rec = make_recording()
    fields = {k: getattr(rec, k) for k in (*FRAME_ARRAYS, "targets", "arena_side", "nest_radius", "robot_radius",
                                           "config", "seed")}
    fields["heading"] = fields["heading"][:, :3]
    with pytest.raises(ConfigError, match=r"recording: heading.*\(21, 4\)"):
        Recording(**fields)


def test_record_checks_the_path_before_running(tmp_path):
    with pytest.raises(ConfigError, match="missing_dir"):
        record(SimConfig(), 1, tmp_path / "missing_dir" / "run.npz")


# --------------------------------------------------------------------------- real runs
def _simulate():
    try:
        from swarmforage import simulate
    except ImportError:  # pragma: no cover - before the kernel landed
        pytest.skip("swarmforage.simulate not available")
    return simulate


SHORT = {"run": {"max_time": 60}, "swarm": {"n_robots": 9}}


def test_record_saves_the_runs_recording(tmp_path):
    _simulate()
    cfg = SimConfig.from_dict(SHORT)
    result = record(cfg, 3, tmp_path / "run.npz", every=0.5)
    back = load(tmp_path / "run.npz")
    rec = result.recording
    for name in (*FRAME_ARRAYS, "targets"):
        np.testing.assert_array_equal(getattr(back, name), getattr(rec, name), err_msg=name)
    assert back.seed == 3 and back.config.key() == cfg.key()
    # snapshots every 0.5 s from 0 to the 60 s limit
    np.testing.assert_allclose(back.times, np.arange(121) * 0.5)
    assert back.n_robots == 9 and back.n_targets == len(result.pick_times)
    # the last snapshot agrees with the result: picked targets, positions inside the arena
    assert int(back.picked[-1].sum()) == result.picked
    assert np.all(np.abs(back.pos) <= back.arena_side / 2)


def test_recording_does_not_change_the_result():
    """Same seed => same run with or without snapshots (the kernel runs in chunks when recording)."""
    simulate = _simulate()
    cfg = SimConfig.from_dict({"run": {"max_time": 300}, "swarm": {"n_robots": 9}, "world": {"name": "Uniform50m"}})
    plain = simulate(cfg, 21)
    recorded = simulate(cfg, 21, record_every=0.5)
    assert recorded.recording is not None and plain.recording is None
    assert plain.t_90 == recorded.t_90
    assert plain.picked == recorded.picked and plain.picked > 0
    np.testing.assert_array_equal(plain.pick_times, recorded.pick_times)
    np.testing.assert_array_equal(plain.robot_distance, recorded.robot_distance)


def test_same_seed_same_t90_on_a_finished_run():
    """A run that reaches 90 %: t_90 is identical with and without recording."""
    simulate = _simulate()
    targets = [(x, y) for x in (-3.0, -2.0, 2.0, 3.0) for y in (-3.0, 3.0)]  # 8 targets close to the nest
    cfg = SimConfig.from_dict({"world": {"name": "custom", "arena_side": 10.0, "targets": targets},
                               "swarm": {"n_robots": 4}, "run": {"max_time": 600}})
    plain = simulate(cfg, 4)
    recorded = simulate(cfg, 4, record_every=0.5)
    assert plain.t_90 is not None and not plain.censored
    assert plain.t_90 == recorded.t_90
    assert recorded.recording.times[-1] == pytest.approx(recorded.t_end)
