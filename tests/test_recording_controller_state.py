"""A controller's own state in recordings (issue 22 item 2): ``Recording.controller``, filled by
``simulate(..., record_every=...)`` from ``Simulation.controller_views``, saved as ``controller/<field>``
arrays, checked on load, read-only; old files without it still load."""

from __future__ import annotations

import dataclasses
import zipfile
from pathlib import Path

import numpy as np
import pytest

from swarmforage import SimConfig, Simulation, simulate
from swarmforage.config import ConfigError
from swarmforage.controllers import load_controller
from swarmforage.recording import CONTROLLER_PREFIX, Recording, controller_frame, load, save

from .browser import browser, console_errors  # noqa: F401  (fixture)

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "controllers"
EVERY = 0.5  # s between frames: 20 steps of 25 ms
#: RepAtt (the default controller), 6 robots, 40 s: 81 frames, the run ends on its time limit.
SHORT = {"swarm": {"n_robots": 6}, "run": {"max_time": 40.0}}


@pytest.fixture(scope="module")
def repatt():
    cfg = SimConfig.from_dict(SHORT)
    return cfg, simulate(cfg, 4, record_every=EVERY)


@pytest.fixture(scope="module")
def saved(repatt, tmp_path_factory):
    path = tmp_path_factory.mktemp("rec") / "run.npz"
    save(repatt[1].recording, path)
    return path


def _arrays(path) -> dict:
    with np.load(path, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


def _rewrite(tmp_path, z: dict) -> Path:
    p = tmp_path / "bad.npz"
    np.savez_compressed(p, **z)
    return p


# --------------------------------------------------------------------------- filled by simulate
def test_repatt_records_p_t_at_each_frame_as_the_step_api_shows_it(repatt):
    cfg, result = repatt
    rec = result.recording
    F, n = rec.n_frames, cfg.swarm.n_robots
    assert set(rec.controller) == {"p_t"}
    p_t = rec.controller["p_t"]
    assert p_t.shape == (F, n) and p_t.dtype == np.float64 and F == 81
    # the same run driven by hand, sampled at the same steps (0, 20, 40, ... as simulate's chunks)
    sim = Simulation(cfg, 4)
    every = int(round(EVERY / cfg.run.dt))
    hand = [np.array(sim.controller_views["p_t"])]
    steps = [sim.step_count]
    while not sim.done:
        sim.advance(every)
        hand.append(np.array(sim.controller_views["p_t"]))
        steps.append(sim.step_count)
    np.testing.assert_array_equal(rec.times, np.array(steps) * cfg.run.dt)
    np.testing.assert_array_equal(p_t, np.stack(hand))
    # a real signal, not a constant: the tumble probability moves with the sound it hears
    assert len(np.unique(p_t)) > 2


def test_recording_the_controller_state_changes_no_result(repatt):
    cfg, result = repatt
    plain = simulate(cfg, 4)
    assert plain.recording is None and plain.to_json() == result.to_json()


def test_controller_arrays_are_read_only_copies(repatt):
    rec = repatt[1].recording
    p_t = rec.controller["p_t"]
    assert not p_t.flags.writeable
    with pytest.raises(ValueError):
        p_t[0, 0] = 1.0
    assert not np.shares_memory(p_t[0], p_t[-1])  # frames are copies, not the live view stacked F times


def test_controller_frame_keeps_only_numeric_fields():
    views = {"a": np.arange(3), "b": np.array(1.5), "c": np.zeros(2, bool), "z": np.zeros(2, complex),
             "s": np.array(["x", "y"])}
    frame = controller_frame(views)
    assert set(frame) == {"a", "b", "c"}
    assert frame["b"].shape == () and frame["a"].dtype == np.arange(3).dtype
    views["a"][0] = 99  # a copy: the live view changing later does not change the frame
    assert frame["a"][0] == 0


# --------------------------------------------------------------------------- file round trip
def test_save_load_round_trip_keeps_the_controller_arrays(repatt, saved):
    rec = repatt[1].recording
    z = _arrays(saved)
    assert z[CONTROLLER_PREFIX + "p_t"].shape == rec.controller["p_t"].shape
    back = load(saved)
    assert set(back.controller) == set(rec.controller)
    for name, a in rec.controller.items():
        np.testing.assert_array_equal(back.controller[name], a)
        assert back.controller[name].dtype == a.dtype and not back.controller[name].flags.writeable
    np.testing.assert_array_equal(back.pos, rec.pos)  # the other arrays as before
    np.testing.assert_array_equal(back.state, rec.state)


def test_number_fields_nested_names_and_dtypes_round_trip(tmp_path):
    """A number field is (F,), a nested record's field keeps its dotted name, each dtype is kept."""
    from tests.test_recording import make_recording

    rec = make_recording()  # 21 frames, 4 robots
    fields = {"count": np.arange(21, dtype=np.int32), "base.p_t": np.linspace(0, 1, 84).reshape(21, 4),
              "flag": np.arange(84).reshape(21, 4) % 2 == 0, "grid": np.ones((21, 4, 3), np.float32)}
    back = load(save(dataclasses.replace(rec, controller=fields), tmp_path / "nested.npz"))
    assert list(back.controller) == list(fields)
    for name, a in fields.items():
        assert back.controller[name].dtype == a.dtype and back.controller[name].shape == a.shape
        np.testing.assert_array_equal(back.controller[name], a)


def test_an_old_file_without_controller_arrays_loads_with_an_empty_dict(saved, tmp_path):
    """A file as ``save`` wrote it before (the same arrays, no ``controller/``) still loads."""
    z = {k: v for k, v in _arrays(saved).items() if not k.startswith(CONTROLLER_PREFIX)}
    back = load(_rewrite(tmp_path, z))
    assert back.controller == {} and back.n_frames == 81


def test_a_recording_built_without_controller_state_has_none():
    from tests.test_recording import make_recording

    rec = make_recording()
    assert rec.controller == {}
    with pytest.raises(ConfigError, match=r"recording: controller p_t.*\(21, \.\.\.\)"):
        Recording(**{k: getattr(rec, k) for k in rec.__dataclass_fields__ if k != "controller"},
                  controller={"p_t": np.zeros((20, 4))})


F = 81


@pytest.mark.parametrize("value, match", [
    (np.zeros((F - 1, 6)), r"controller/p_t = 'shape \(80, 6\)'.*must have shape \(81, \.\.\.\).*truncated"),
    (np.zeros((F + 3, 6)), r"controller/p_t = 'shape \(84, 6\)'.*must have shape \(81, \.\.\.\)"),
    (np.array(0.25), r"controller/p_t = 'shape \(\)'.*must have shape \(81, \.\.\.\)"),
    (np.zeros((F, 6), complex), r"controller/p_t = 'dtype complex128'.*must hold numbers"),
    (np.full((F, 6), "x"), r"controller/p_t = 'dtype <U1'.*must hold numbers"),
    (np.array([None] * F, dtype=object), r"controller/p_t = 'unreadable'.*plain numeric"),
])
def test_a_wrong_controller_array_is_refused_in_one_line(saved, tmp_path, value, match):
    z = _arrays(saved)
    z[CONTROLLER_PREFIX + "p_t"] = value
    p = tmp_path / "bad.npz"
    np.savez_compressed(p, **z)  # allow_pickle is on for writing: the object array is pickled
    with pytest.raises(ConfigError, match="bad.npz: " + match) as info:
        load(p)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("name", ["controller/", "controller/a b", "controller/1x", "controller/base..p_t"])
def test_a_controller_array_with_a_bad_name_is_refused(saved, tmp_path, name):
    z = _arrays(saved)
    z[name] = np.zeros((F, 6))
    with pytest.raises(ConfigError, match=r"bad.npz: controller/field name.*identifiers joined by dots"):
        load(_rewrite(tmp_path, z))


def test_a_damaged_controller_member_is_refused(saved, tmp_path):
    p = tmp_path / "damaged.npz"
    p.write_bytes(saved.read_bytes())
    with zipfile.ZipFile(p) as z:
        info = z.getinfo(CONTROLLER_PREFIX + "p_t.npy")
    data = bytearray(p.read_bytes())
    start = info.header_offset + 30 + len(info.filename) + 10  # inside the compressed body
    data[start:start + 40] = bytes(40)
    p.write_bytes(bytes(data))
    with pytest.raises(ConfigError, match="damaged.npz.*not a readable npz") as exc:
        load(p)
    assert "\n" not in str(exc.value)


def test_an_oversized_controller_array_is_refused_before_it_is_inflated(saved, tmp_path, monkeypatch):
    """The size limit counts the controller arrays too: a file under it, plus a large controller array, is over it."""
    import swarmforage.recording as recording

    z = _arrays(saved)
    with zipfile.ZipFile(saved) as zf:
        base = sum(i.file_size for i in zf.infolist())
    monkeypatch.setattr(recording, "MAX_RECORDING_BYTES", base + 1_000_000)
    assert load(saved).n_frames == F  # the file as saved is under the limit
    z[CONTROLLER_PREFIX + "big"] = np.zeros((F, 2000))  # 81 · 2000 · 8 B = 1.3 MB unpacked, packs small
    with pytest.raises(ConfigError, match=r"bad.npz.*unpacks to [0-9,]+ bytes, over the limit"):
        load(_rewrite(tmp_path, z))


# --------------------------------------------------------------------------- a plug-in's own fields
def test_the_site_fidelity_example_records_its_own_fields(tmp_path):
    load_controller(str(EXAMPLES / "sitefid.py:SITEFID"))
    cfg = SimConfig.from_dict({"controller": {"kind": "sitefid"}, "swarm": {"n_robots": 12},
                               "run": {"max_time": 150.0}})
    rec = simulate(cfg, 5, record_every=1.0).recording
    c = rec.controller
    assert set(c) == {"site_x", "site_y", "going"}
    assert c["site_x"].shape == c["going"].shape == (rec.n_frames, 12) and c["going"].dtype == np.int64
    assert np.isnan(c["site_x"][0]).all()  # no site before the first pick
    assert np.isfinite(c["site_x"][-1]).any() and (c["going"] != 0).any()  # robots picked, delivered, set out
    has_site = np.isfinite(c["site_x"])
    np.testing.assert_array_equal(has_site, np.isfinite(c["site_y"]))
    back = load(save(rec, tmp_path / "sitefid.npz"))  # NaN (no site) is a value the file keeps
    for name in c:
        np.testing.assert_array_equal(back.controller[name], c[name])


# --------------------------------------------------------------------------- the player
def test_the_player_page_holds_the_per_robot_fields(repatt):
    import base64

    from swarmforage.viz.player import MAX_PLAYER_FIELDS, player_data

    rec = repatt[1].recording
    fields = player_data(rec)["controller"]
    assert [c["name"] for c in fields] == ["p_t"] and fields[0]["whole"] is False
    values = np.frombuffer(base64.b64decode(fields[0]["values"]), "<f4").reshape(rec.n_frames, rec.n_robots)
    np.testing.assert_array_equal(values, rec.controller["p_t"].astype(np.float32))
    # only (F, n) fields, at most MAX_PLAYER_FIELDS of them; integers flagged whole
    F, n = rec.n_frames, rec.n_robots
    extra = {"count": np.zeros(F, np.int64), "pair": np.zeros((F, n, 2)),
             **{f"f{k}": np.full((F, n), k, np.int64) for k in range(MAX_PLAYER_FIELDS)}}
    many = dataclasses.replace(rec, controller={**rec.controller, **extra})
    names = [c["name"] for c in player_data(many)["controller"]]
    assert names == ["p_t", *(f"f{k}" for k in range(MAX_PLAYER_FIELDS - 1))]
    assert all(c["whole"] for c in player_data(many)["controller"][1:])


def test_hovering_a_robot_in_the_player_shows_its_controller_fields(browser, repatt, tmp_path):
    import re

    from selenium.webdriver.common.action_chains import ActionChains

    from swarmforage.viz.player import write_player

    rec = repatt[1].recording
    path = tmp_path / "run.html"
    write_player(rec, path)
    browser.get(path.as_uri())
    player = "document.querySelector('.sfp').sfpPlayer"
    f = 60
    browser.execute_script(f"{player}.seek(arguments[0]);", f)
    pos = rec.pos[f]
    gaps = np.hypot(*(pos[:, None] - pos[None]).transpose(2, 0, 1)) + np.eye(len(pos)) * 1e9
    i = int(np.argmax(gaps.min(axis=1)))  # the robot farthest from the others: nobody else under the pointer
    x, y = browser.execute_script(f"return {player}.robotClient(arguments[0]);", i)
    canvas = browser.find_element("css selector", "[data-role=arena]")
    w, h = canvas.size["width"], canvas.size["height"]
    ActionChains(browser).move_to_element_with_offset(canvas, int(round(x - w / 2)), int(round(y - h / 2))).perform()
    info = browser.find_element("css selector", "[data-role=info]")
    assert info.get_attribute("data-robot") == str(i)
    shown = re.search(r"p_t (\S+)", info.text)
    assert shown is not None, info.text
    # 4 significant digits of the float32 value: within 5e-4 relative of the recorded one
    assert float(shown.group(1)) == pytest.approx(rec.controller["p_t"][f, i], rel=5e-4)
    assert console_errors(browser) == []
